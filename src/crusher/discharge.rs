//! Discharge: fragments (union-find over intact bonds) whose centroid has fallen below the
//! outlet plane leave the simulation and are recorded as product. A body that leaves the
//! machine any other way (thrown above the hopper, or through a wall) is removed and counted
//! as lost, never dropped silently. SI units.

use crate::dem::{Engine, Motion};
use crate::rock::fragments::{describe, labels};

/// One product particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Product {
    /// Time it crossed the outlet, s.
    pub time: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Sieve size (second-largest principal extent), m.
    pub sieve: f64,
    /// Volume-equivalent diameter, m.
    pub d_eq: f64,
    /// Cells in it.
    pub cells: usize,
}

/// Bounds outside which a body is lost.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// Outlet plane, m.
    pub outlet_z: f64,
    /// Highest allowed z, m.
    pub top_z: f64,
    /// Largest allowed radius from the machine axis, m.
    pub max_r: f64,
}

/// What one discharge pass removed.
#[derive(Clone, Debug, Default)]
pub struct Removed {
    /// Product particles.
    pub products: Vec<Product>,
    /// Mass lost out of bounds, kg.
    pub lost_mass: f64,
    /// Bodies lost out of bounds.
    pub lost_bodies: usize,
}

/// Remove every fragment below the outlet and every body out of bounds at time `t`.
pub fn discharge(engine: &mut Engine, bounds: &Bounds, t: f64) -> Removed {
    let b = &engine.bodies;
    let n = b.len();
    let mut out = Removed::default();
    if n == 0 {
        return out;
    }
    let label = labels(n, &engine.bonds);
    let count = label.iter().copied().max().map_or(0, |m| m + 1);
    let mut mass = vec![0.0; count];
    let mut mz = vec![0.0; count];
    let mut lost = vec![false; count];
    for (i, &l) in label.iter().enumerate() {
        if b.motion[i] != Motion::Dynamic {
            continue;
        }
        mass[l] += b.mass[i];
        mz[l] += b.mass[i] * b.pos[i].z;
        let p = b.pos[i];
        let r = (p.x * p.x + p.y * p.y).sqrt();
        if !(p.z <= bounds.top_z && r <= bounds.max_r) {
            lost[l] = true;
        }
    }
    let mut remove = vec![false; n];
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); count];
    for i in 0..n {
        if b.motion[i] == Motion::Dynamic {
            groups[label[i]].push(i);
        }
    }
    for (l, cells) in groups.into_iter().enumerate() {
        if cells.is_empty() {
            continue;
        }
        if lost[l] {
            out.lost_mass += mass[l];
            out.lost_bodies += cells.len();
        } else if mz[l] / mass[l] < bounds.outlet_z {
            let f = describe(&engine.bodies, &engine.shapes, cells.clone());
            out.products.push(Product {
                time: t,
                mass: f.mass,
                sieve: f.sieve_size,
                d_eq: f.d_eq,
                cells: cells.len(),
            });
        } else {
            continue;
        }
        for i in cells {
            remove[i] = true;
        }
    }
    if remove.iter().any(|&r| r) {
        engine.remove_bodies(&remove);
    }
    out
}
