//! Voronoi tessellation restricted to a convex hull: cell i is the hull clipped by the bisector
//! planes between seed i and every other seed. Seeds are visited nearest first, and the loop
//! stops once a seed is farther than twice the cell's radius (no farther bisector can cut it),
//! which keeps the cost near O(N·k) instead of O(N²).

use crate::geom::{Plane, Polyhedron, V3};
use rayon::prelude::*;

/// Cells of the Voronoi diagram of `seeds` inside `hull`. A cell face made by the bisector with
/// seed j is tagged j; faces from the hull keep the hull's tag (negative).
pub fn tessellate(hull: &Polyhedron, seeds: &[V3]) -> Result<Vec<Polyhedron>, String> {
    if seeds.is_empty() {
        return Err("tessellation needs at least one seed".into());
    }
    for (i, s) in seeds.iter().enumerate() {
        if !hull.contains(s, 1e-9 * hull.scale()) {
            return Err(format!("seed {i} lies outside the hull"));
        }
    }
    (0..seeds.len())
        .into_par_iter()
        .map(|i| cell(hull, seeds, i))
        .collect()
}

fn cell(hull: &Polyhedron, seeds: &[V3], i: usize) -> Result<Polyhedron, String> {
    let si = seeds[i];
    let mut c = hull.clone();
    let mut radius = c
        .vertices
        .iter()
        .map(|v| (v - si).norm())
        .fold(0.0, f64::max);
    for j in nearest_first(seeds, i) {
        let d = seeds[j] - si;
        let dist = d.norm();
        if dist > 2.0 * radius {
            break;
        }
        if dist == 0.0 {
            return Err(format!("seeds {i} and {j} coincide"));
        }
        let n = d / dist;
        let mid = si + 0.5 * d;
        let plane = Plane {
            normal: n,
            offset: n.dot(&mid),
            tag: j as i64,
        };
        c = c
            .clip(&plane)
            .ok_or_else(|| format!("Voronoi cell {i} vanished at neighbour {j}"))?;
        radius = c
            .vertices
            .iter()
            .map(|v| (v - si).norm())
            .fold(0.0, f64::max);
    }
    Ok(c)
}

/// The other seeds' indices, nearest to seed `i` first (ties by index, so the order is fixed).
fn nearest_first(seeds: &[V3], i: usize) -> Vec<usize> {
    let si = seeds[i];
    let mut order: Vec<(f64, usize)> = seeds
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != i)
        .map(|(j, s)| ((s - si).norm_squared(), j))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    order.into_iter().map(|(_, j)| j).collect()
}
