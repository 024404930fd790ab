//! Crack closure: what a broken bond node still does. A crack that is pressed shut carries
//! compression (σ = K_n u_n for u_n < 0) and Coulomb friction, |τ| ≤ μ|σ|, through a
//! tangential spring whose anchor slides (elastoplastic friction; the slip is kept in body i's
//! frame so that it turns with the cell). An open crack carries nothing. The nodes of a failed
//! face do this until the face has opened or slid by a quarter of its size; then ordinary
//! contact takes over, so load is never dropped or carried twice.

use crate::geom::{M3, V3};

/// A closure node's answer: tractions on body i per unit area and energies per unit area.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Closure {
    /// Normal traction σ ≤ 0, Pa (along n).
    pub sigma: f64,
    /// Tangential traction vector on body i, Pa.
    pub tau: V3,
    /// Elastic energy stored, J/m².
    pub energy: f64,
    /// Energy dissipated by sliding this step, J/m².
    pub dissipated: f64,
}

/// Penalties and friction of a closure node.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ClosureParams {
    /// Normal penalty K_n = k_n / l, Pa/m.
    pub kn: f64,
    /// Tangential penalty K_t = k_t / l, Pa/m.
    pub kt: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
}

/// The slip anchor to store when a node breaks with tangential opening `d_t` (world frame):
/// the tangential spring starts empty, since the law has just released the shear energy.
pub fn slip_at_break(d_t: &V3, rot_i: &M3) -> [f64; 3] {
    let s = rot_i.transpose() * d_t;
    [s.x, s.y, s.z]
}

/// Closure response for normal opening `u_n` (m) and tangential opening `d_t` (world, m),
/// updating the slip anchor `slip` (body-i frame, m).
pub fn respond(p: &ClosureParams, u_n: f64, d_t: &V3, rot_i: &M3, slip: &mut [f64; 3]) -> Closure {
    if u_n >= 0.0 {
        // Open: nothing is carried, and the faces will meet again wherever they are.
        *slip = slip_at_break(d_t, rot_i);
        return Closure::default();
    }
    let s = rot_i * V3::new(slip[0], slip[1], slip[2]);
    let mut e = d_t - s;
    let sigma = p.kn * u_n;
    let limit = p.friction * sigma.abs();
    let mut dissipated = 0.0;
    if p.kt * e.norm() > limit {
        let scale = if e.norm() > 0.0 {
            limit / (p.kt * e.norm())
        } else {
            0.0
        };
        let trial = e;
        e *= scale;
        // The friction's work on this step's slip, τ·Δs with τ the returned traction
        // (backward Euler, as the step's force is). The drop of the trial spring's energy,
        // ½K_t(|e_trial|² − |e|²), would add ½K_t|Δs|² a step: an O(Δt) excess that makes a
        // steadily sliding crack seem to gain energy.
        dissipated = (e * p.kt).dot(&(trial - e));
        *slip = slip_at_break(&(d_t - e), rot_i);
    }
    Closure {
        sigma,
        tau: e * p.kt,
        energy: 0.5 * p.kn * u_n * u_n + 0.5 * p.kt * e.norm_squared(),
        dissipated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_crack_sticks_then_slides_at_the_coulomb_limit() {
        let p = ClosureParams {
            kn: 1e13,
            kt: 2e12,
            friction: 0.6,
        };
        let r = M3::identity();
        let mut slip = [0.0; 3];
        let u_n = -1e-6;
        // Stick: small slide, elastic.
        let a = respond(&p, u_n, &V3::new(1e-7, 0.0, 0.0), &r, &mut slip);
        assert!((a.tau.x - 2e5).abs() < 1e-6 && a.dissipated == 0.0);
        // Slide: the traction saturates at μ|σ| and the rest is dissipated.
        let b = respond(&p, u_n, &V3::new(1e-5, 0.0, 0.0), &r, &mut slip);
        assert!((b.tau.norm() - 0.6 * 1e7).abs() < 1e-3);
        // What friction dissipates is its traction times the slip: the anchor moved from 0
        // to 1e-5 − μ|σ|/K_t = 7e-6 m, so 0.6e7 × 7e-6 = 42 J/m² (the drop of the trial
        // spring's energy, ½K_t(1e-10 − 9e-12) = 91 J/m², would count the slip twice over).
        assert!((b.dissipated - 42.0).abs() < 1e-9, "{}", b.dissipated);
        // Unloading back a little is elastic from the new anchor.
        let c = respond(&p, u_n, &V3::new(1e-5 - 1e-7, 0.0, 0.0), &r, &mut slip);
        assert!((c.tau.x - (0.6e7 - 2e5)).abs() < 1e-3);
        // Open: no traction.
        assert_eq!(
            respond(&p, 1e-9, &V3::zeros(), &r, &mut slip),
            Closure::default()
        );
    }
}
