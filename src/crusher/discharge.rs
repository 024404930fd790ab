//! Discharge: fragments (union-find over intact bonds) whose centroid has fallen below the
//! outlet plane leave the simulation and are recorded as product. A body that leaves the
//! machine any other way (thrown above the hopper, or through a wall) is removed and counted
//! as lost, never dropped silently. SI units.

use crate::dem::{Engine, Motion};
use crate::rock::fragments::{describe, labels};

/// One product particle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// Fines of a crumbled cell (see [`crumble`]), not a fragment that left by the outlet.
    pub fines: bool,
    /// Feed finer than the smallest simulated rock, passed to the product without entering
    /// the chamber (see `crusher::feed_psd`).
    #[serde(default)]
    pub bypass: bool,
}

/// Bounds outside which a body is lost.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Bounds {
    /// Outlet plane, m.
    pub outlet_z: f64,
    /// Highest allowed z, m.
    pub top_z: f64,
    /// Largest allowed radius from the machine axis, m.
    pub max_r: f64,
}

/// What one discharge pass removed.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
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
                fines: false,
                bypass: false,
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

/// When a cell crumbles (see [`crumble`]), as fractions of the cell's volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crumbling {
    /// A cell overlapped by its contacts and compressed bond faces by more than this
    /// fraction of its volume crumbles (the scene's `crumble_overlap`).
    pub overlap: f64,
    /// With a crushing strength: a cell whose through-squeeze (see [`through_squeeze`])
    /// exceeds this fraction of its volume crumbles; `None` without one.
    pub stress: Option<f64>,
}

pub use crate::dem::swap::through_squeeze;

/// Crumbling (approximation): a Voronoi cell is rigid and cannot break, so a cell pinched
/// between the mantle and the concave or in a force chain would be squeezed without limit.
/// A real grain crumbles there. A cell whose contacts and compressed bond faces overlap it by
/// more than `rule.overlap` of its volume, or (with a crushing strength) whose
/// [`through_squeeze`] exceeds `rule.stress` of it, is taken out as fines: product at once,
/// with a sieve size of a quarter of its volume-equivalent diameter (an assumed fines size),
/// flagged `fines`. Mass is kept exactly; the energy stored in its contacts counts as spent
/// crushing it.
pub fn crumble(engine: &mut Engine, rule: Crumbling, t: f64) -> Vec<Product> {
    let flags = crumbling(engine, rule);
    take_as_fines(engine, &flags, t)
}

/// Which cells meet the crumbling criterion of [`crumble`] now: one flag per body (none when
/// the overlaps are not evaluated yet).
pub fn crumbling(engine: &Engine, rule: Crumbling) -> Vec<bool> {
    let b = &engine.bodies;
    if engine.overlap.len() != b.len() || engine.cell_overlap.len() != b.len() {
        return vec![false; b.len()];
    }
    // Squeeze through bond faces too (a pinched rock may not have broken yet): a face whose
    // cells have come closer than its reference length l by δ overlaps each by about A δ / 2.
    let mut face = vec![0.0; b.len()];
    let bo = &engine.bonds;
    for f in 0..bo.face_count() {
        if bo.face_contact[f] {
            continue;
        }
        let (i, j) = (bo.face_bodies[f].0 as usize, bo.face_bodies[f].1 as usize);
        let delta = bo.face_length[f] - (b.pos[j] - b.pos[i]).norm();
        if delta > 0.0 {
            let v = 0.5 * bo.face_area[f] * delta;
            face[i] += v;
            face[j] += v;
        }
    }
    (0..b.len())
        .map(|i| {
            if b.motion[i] != Motion::Dynamic {
                return false;
            }
            let s = &engine.shapes.shapes[b.shape[i] as usize];
            let v = s.volume * b.scale[i].powi(3);
            let squeezed = engine.overlap[i] + face[i] > rule.overlap * v;
            // The fraction is for a cell whose lever is its own radius; a sub-cell with its
            // parent's longer lever carries less force for the same squeeze.
            let lever = s.lever_radius() / s.r_eq;
            let stressed = rule.stress.is_some_and(|f| {
                through_squeeze(engine.overlap[i], engine.cell_overlap[i], face[i]) > f * v * lever
            });
            squeezed || stressed
        })
        .collect()
}

/// Take the flagged cells out as fines (see [`crumble`]) at time `t`.
pub fn take_as_fines(engine: &mut Engine, flags: &[bool], t: f64) -> Vec<Product> {
    let b = &engine.bodies;
    let mut out = Vec::new();
    for (i, _) in flags.iter().enumerate().filter(|(_, &f)| f) {
        let s = &engine.shapes.shapes[b.shape[i] as usize];
        let v = s.volume * b.scale[i].powi(3);
        let d_eq = (6.0 * v / std::f64::consts::PI).cbrt();
        out.push(Product {
            time: t,
            mass: b.mass[i],
            sieve: 0.25 * d_eq,
            d_eq: 0.25 * d_eq,
            cells: 1,
            fines: true,
            bypass: false,
        });
    }
    if !out.is_empty() {
        engine.remove_bodies(flags);
    }
    out
}
