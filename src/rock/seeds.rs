//! Seed points for the Voronoi tessellation of a hull: uniform random placement, Poisson-disk
//! (dart throwing with a shrinking radius) and Lloyd relaxation towards a centroidal
//! tessellation.

use crate::geom::{mass_properties, Polyhedron, V3};
use crate::rng::Rng;

fn bounds(h: &Polyhedron) -> (V3, V3) {
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for v in &h.vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (lo, hi)
}

fn sample_inside(h: &Polyhedron, rng: &mut Rng, lo: &V3, hi: &V3) -> V3 {
    loop {
        let p = V3::new(
            rng.range(lo.x, hi.x),
            rng.range(lo.y, hi.y),
            rng.range(lo.z, hi.z),
        );
        if h.contains(&p, 0.0) {
            return p;
        }
    }
}

/// `n` points uniformly distributed inside the hull.
pub fn random_inside(h: &Polyhedron, n: usize, rng: &mut Rng) -> Vec<V3> {
    let (lo, hi) = bounds(h);
    (0..n).map(|_| sample_inside(h, rng, &lo, &hi)).collect()
}

/// `n` points inside the hull, no two closer than a radius that starts at 0.8 (V/n)^(1/3) and
/// shrinks by 5% whenever 200·n darts in a row fail.
pub fn poisson_disk(h: &Polyhedron, n: usize, rng: &mut Rng) -> Vec<V3> {
    let (lo, hi) = bounds(h);
    let vol = mass_properties(h).volume;
    let mut r = 0.8 * (vol / n.max(1) as f64).cbrt();
    let mut pts: Vec<V3> = Vec::with_capacity(n);
    let mut fails = 0usize;
    while pts.len() < n {
        let p = sample_inside(h, rng, &lo, &hi);
        if pts.iter().all(|q| (q - p).norm() >= r) {
            pts.push(p);
            fails = 0;
        } else {
            fails += 1;
            if fails > 200 * n.max(1) {
                r *= 0.95;
                fails = 0;
            }
        }
    }
    pts
}

/// Lloyd relaxation: move every seed to the centroid of its cell, `iterations` times.
pub fn lloyd(h: &Polyhedron, seeds: &mut [V3], iterations: usize) -> Result<(), String> {
    for _ in 0..iterations {
        let cells = super::voronoi::tessellate(h, seeds)?;
        for (s, c) in seeds.iter_mut().zip(&cells) {
            *s = mass_properties(c).centroid;
        }
    }
    Ok(())
}
