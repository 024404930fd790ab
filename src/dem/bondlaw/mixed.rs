//! Mixed-mode effective quantities shared by the bond laws (section 3.1.2).

use super::{BondInput, BondMaterial, BondOutput};

/// Shear strength τ̄ = c + tan φ ⟨−σ⟩ (Pa) of a node with cohesion `cohesion` (Pa) and friction
/// `friction_tan` (tan φ) under the normal traction `sigma` (Pa, positive = tension):
/// Mohr–Coulomb, so a compressed node needs more shear to fail and tension leaves it at c.
/// Both backends form every node's shear strength through this rule before its law runs.
pub fn mohr_coulomb(cohesion: f64, friction_tan: f64, sigma: f64) -> f64 {
    cohesion + friction_tan * (-sigma).max(0.0)
}

/// Effective opening, onset and fracture energy of one node's current loading direction.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Effective {
    /// Normal penalty K_n = k_n / l, Pa/m.
    pub kn: f64,
    /// Tangential penalty K_t = k_t / l, Pa/m.
    pub kt: f64,
    /// Effective opening δ = √(⟨u_n⟩² + (K_t/K_n) u_t²), m.
    pub delta: f64,
    /// Effective opening at damage onset, m (∞ when the node is unloaded).
    pub delta_0: f64,
    /// Mixed-mode fracture energy, J/m².
    pub g_c: f64,
    /// Shear share β of the elastic energy, K_t u_t² / (K_n ⟨u_n⟩² + K_t u_t²) (0 unloaded).
    pub share: f64,
}

/// The effective quantities for `input`. Onset: the scale λ at which the elastic tractions of
/// this loading direction meet (σ/σ̄)² + (τ/τ̄)² = 1. Energy: 1/G_c = (1−β)/G_I + β/G_II with
/// β the shear share of the elastic energy.
pub fn effective(m: &BondMaterial, input: &BondInput) -> Effective {
    let (kn, kt) = (input.kn, input.kt);
    let un = input.u_n.max(0.0);
    let ut = input.u_t;
    let delta = (un * un + (kt / kn) * ut * ut).sqrt();
    let sig = kn * un;
    let tau = kt * ut;
    let ratio = ((sig / input.strength_n).powi(2) + (tau / input.strength_t).powi(2)).sqrt();
    let delta_0 = if ratio > 0.0 {
        delta / ratio
    } else {
        f64::INFINITY
    };
    let en = kn * un * un;
    let et = kt * ut * ut;
    let beta = if en + et > 0.0 { et / (en + et) } else { 0.0 };
    let g_c = g_c_of_share(m, beta);
    Effective {
        kn,
        kt,
        delta,
        delta_0,
        g_c,
        share: beta,
    }
}

/// Peak traction T_0 (Pa) and fracture energy G_c (J/m²) of a loading direction with shear
/// share `share` (β, see [`Effective::share`]), at this step's strengths: the direction's
/// onset under (σ/σ̄)² + (τ/τ̄)² = 1 gives T_0 = 1/√((1−β)/σ̄² + (K_t/K_n) β/τ̄²), and
/// 1/G_c = (1−β)/G_I + β/G_II. For β of this step's own openings these are K_n δ_0 and the
/// `g_c` of [`effective`].
pub fn envelope_of_share(m: &BondMaterial, input: &BondInput, share: f64) -> (f64, f64) {
    let (sn, st) = (input.strength_n, input.strength_t);
    let t0 = 1.0 / ((1.0 - share) / (sn * sn) + (input.kt / input.kn) * share / (st * st)).sqrt();
    (t0, g_c_of_share(m, share))
}

/// Mixed-mode fracture energy G_c (J/m²) of a loading direction with shear share `share`
/// (β): 1/G_c = (1−β)/G_I + β/G_II.
pub fn g_c_of_share(m: &BondMaterial, share: f64) -> f64 {
    1.0 / ((1.0 - share) / m.g_i + share / m.g_ii)
}

/// Elastic energy per area of the undamaged spring at these openings, J/m².
pub fn elastic_energy(e: &Effective, input: &BondInput) -> f64 {
    0.5 * e.kn * input.u_n * input.u_n + 0.5 * e.kt * input.u_t * input.u_t
}

/// The elastic answer when the node is below the onset criterion, `None` when the law must
/// run in full. A fast path for the great majority of nodes in an intact rock; it gives the
/// same tractions as the full laws there.
pub fn elastic_below_onset(input: &BondInput) -> Option<BondOutput> {
    let sigma = input.kn * input.u_n;
    let tau = input.kt * input.u_t;
    // (σ/σ̄)² + (τ/τ̄)² < 1, multiplied out.
    let (sn, st) = (input.strength_n, input.strength_t);
    let sp = sigma.max(0.0);
    (sp * sp * st * st + tau * tau * sn * sn < sn * sn * st * st).then_some(BondOutput {
        sigma,
        tau,
        energy: 0.5 * (sigma * input.u_n + tau * input.u_t),
    })
}
