//! The contact law: a linear volumetric normal spring (force k_v V along the contact normal,
//! V the overlap volume; for a flat face overlap of area A this is a linear spring of
//! stiffness k_v A on the penetration V/A), a dashpot whose ratio gives the material's
//! restitution with the force clamped at zero, and Coulomb friction with a tangential spring
//! history.

use super::narrow::ContactGeometry;
use crate::geom::V3;

/// Parameters of one contacting pair.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ContactParams {
    /// Volumetric stiffness k_v, Pa/m (N per m³ of overlap).
    pub k_v: f64,
    /// Damping ratio ζ of the normal dashpot.
    pub zeta: f64,
    /// Tangential spring stiffness, N/m. Constant for a pair (Mindlin's ratio times the normal
    /// stiffness over the pair's reference area), so that stored tangential energy |f_t|²/2k_t
    /// never changes without work; a small contact patch is no softer in shear (approximation).
    pub k_t: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Effective mass m_a m_b / (m_a + m_b), kg (the body's mass against a wall).
    pub m_eff: f64,
}

/// Force and energy flows of one contact over one step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactOutput {
    /// Force on body b (equal and opposite on a), N, acting at the contact point.
    pub force: V3,
    /// The part of `force` that is not the conservative normal spring (dashpots, friction and
    /// the tangential spring), N.
    pub force_dissipative: V3,
    /// Elastic energy now stored (normal + tangential springs), J.
    pub elastic: f64,
    /// Change of the tangential spring's stored energy this step, J.
    pub tangential_storage_change: f64,
}

impl ContactOutput {
    /// Energy dissipated over a step of `dt` seconds, J, given the relative velocity `v_rel`
    /// of b to a at the contact point at the end of the step. With velocity Verlet the force
    /// of step n changes the kinetic energy by exactly dt F_n·v_n (v_n the full-step velocity),
    /// so evaluating the work with v_n makes the ledger close whatever the step size.
    pub fn dissipated(&self, v_rel: &V3, dt: f64) -> f64 {
        -self.force_dissipative.dot(v_rel) * dt - self.tangential_storage_change
    }
}

/// Evaluate the law. `v_rel` is the velocity of b relative to a at the contact point (m/s);
/// `f_t` is the tangential spring force on b carried from the last step (N), updated in place.
/// The tangential spring is incremental in force (Cundall's form): when the contact area and so
/// k_t change, the force stays continuous and no energy is released by slip that was never put
/// in. Its stored energy is |f_t|²/(2k_t).
pub fn contact_force(
    g: &ContactGeometry,
    p: &ContactParams,
    v_rel: &V3,
    f_t: &mut V3,
    dt: f64,
) -> ContactOutput {
    // Dissipation is settled after the step's second half kick: see ContactOutput::dissipated.
    let n = g.normal;
    let k_n = p.k_v * g.area.max(f64::MIN_POSITIVE);
    let f_el = p.k_v * g.volume;
    let c_n = 2.0 * p.zeta * (p.m_eff * k_n).sqrt();
    let vn = v_rel.dot(&n);
    // Clamped at zero: no attraction (the dashpot then absorbs exactly the spring force).
    let f_n = (f_el - c_n * vn).max(0.0);
    // Tangential spring force: turn it into the present tangent plane, add this step's slip.
    let vt = v_rel - n * vn;
    let old = *f_t;
    let mut fs = old - n * old.dot(&n);
    let fsn = fs.norm();
    if fsn > 0.0 {
        fs *= old.norm() / fsn;
    }
    let k_t = p.k_t;
    let stored_before = fs.norm_squared() / (2.0 * k_t);
    fs -= vt * (k_t * dt);
    let c_t = 2.0 * p.zeta * (p.m_eff * k_t).sqrt();
    let damp = -vt * c_t;
    let trial = fs + damp;
    let limit = p.friction * f_n;
    let total_t = if trial.norm() > limit {
        // Sliding: the force sits on the Coulomb limit and the spring holds just that.
        let tn = trial.norm();
        fs = if tn > 0.0 {
            trial * (limit / tn)
        } else {
            V3::zeros()
        };
        fs
    } else {
        trial
    };
    *f_t = fs;
    let stored_after = fs.norm_squared() / (2.0 * k_t);
    ContactOutput {
        force: n * f_n + total_t,
        force_dissipative: n * (f_n - f_el) + total_t,
        elastic: g.elastic_factor * f_el + stored_after,
        tangential_storage_change: stored_after - stored_before,
    }
}
