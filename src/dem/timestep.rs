//! Critical time step of the explicit scheme. For a body tied by springs of total stiffness
//! ΣK, Gershgorin's bound on the stiffest mode gives ω² ≤ 2ΣK/m, so dt_crit = 2/ω =
//! √(2m/ΣK); the rotational analogue uses ΣK|a|² and the smallest principal inertia. Bond
//! springs are K = k_n (A/n) / l per node. A contact is bounded by a wall spring over the
//! cell's equivalent cross-section, K = s k_n π r² / (LEVER_RATIO r_lever) (r_lever = r but for a refined cell's
//! sub-cells, which keep their parent's). The engine runs at a safety fraction of the
//! smallest of these.

use super::bondlaw::BondMaterial;
use super::bonds::Bonds;
use super::shapes::ShapeTable;
use super::state::{Bodies, Motion};

/// Which mechanism limits the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Limit {
    /// Bond springs on translation.
    BondTranslation,
    /// Bond springs on rotation.
    BondRotation,
    /// Contact springs.
    Contact,
    /// Nothing (no dynamic bodies).
    None,
}

/// The estimated critical time step (s), the body that sets it and the mechanism.
pub fn critical_time_step(
    b: &Bodies,
    bonds: &Bonds,
    shapes: &ShapeTable,
    bm: &BondMaterial,
    contact_modulus: f64,
) -> (f64, usize, Limit) {
    // contact_modulus: s·k_n, Pa.
    let n = b.len();
    let mut k_sum = vec![0.0; n];
    let mut k_rot = vec![0.0; n];
    for k in 0..bonds.len() {
        let f = bonds.face[k] as usize;
        let kk = bm.k_n * bonds.face_node_area[f] / bonds.face_length[f];
        let (i, j) = bonds.node_bodies(k);
        k_sum[i] += kk;
        k_sum[j] += kk;
        k_rot[i] += kk * bonds.anchor_i[k].norm_squared();
        k_rot[j] += kk * bonds.anchor_j[k].norm_squared();
    }
    let mut best = (f64::INFINITY, 0usize, Limit::None);
    for i in 0..n {
        if b.motion[i] != Motion::Dynamic {
            continue;
        }
        let m = b.mass[i];
        let mut consider = |dt: f64, lim: Limit| {
            if dt < best.0 {
                best = (dt, i, lim);
            }
        };
        if k_sum[i] > 0.0 {
            consider((2.0 * m / k_sum[i]).sqrt(), Limit::BondTranslation);
        }
        if k_rot[i] > 0.0 {
            consider(
                (2.0 * b.inertia[i].min() / k_rot[i]).sqrt(),
                Limit::BondRotation,
            );
        }
        let shape = &shapes.shapes[b.shape[i] as usize];
        let (r, lever) = (shape.r_eq * b.scale[i], shape.lever_radius() * b.scale[i]);
        consider(contact_limit(m, r, lever, contact_modulus), Limit::Contact);
    }
    best
}

/// The critical step of a body of mass `m` (kg) and volume-equivalent radius `r` (m) on a wall
/// spring over its cross-section with the lever of radius `lever` (m), s: 2 √(m / K) with
/// K = `contact_modulus` (s·k_n, Pa) π r² / (LEVER_RATIO lever).
pub fn contact_limit(m: f64, r: f64, lever: f64, contact_modulus: f64) -> f64 {
    let k = contact_modulus * std::f64::consts::PI * r * r / (super::contact::LEVER_RATIO * lever);
    2.0 * (m / k).sqrt()
}
