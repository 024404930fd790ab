//! Strong discontinuity with exponential softening (eq. 23): s(β) = T_0 exp(−T_0 β / G_c),
//! whose area is G_c. The return mapping needs the nested Newton iteration for β. The node is
//! declared broken when the tail still to come is below 1e-4 G_c.

use super::sda::{onset_fracture_energy, respond_with, Exponential};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// Strong discontinuity, exponential softening, nested Newton.
pub struct SdaExponential;

impl BondLaw for SdaExponential {
    fn name(&self) -> &'static str {
        "sda-exponential"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        respond_with(m, input, st, 0.0, 0.0, |t0, g| Exponential { t0, g })
    }

    fn fracture_energy(&self, m: &BondMaterial, st: &NodeState) -> Option<f64> {
        onset_fracture_energy(m, st)
    }
}

#[cfg(test)]
mod tests {
    use super::super::sda::Softening;
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn sda_exponential_area_is_g_and_follows_eq23() {
        let m = material();
        let sn = 10e6;
        for l in [0.01, 0.002] {
            let kn = m.k_n / l;
            let u0 = sn / kn;
            let soft = Exponential { t0: sn, g: m.g_i };
            let u_end = u0 + soft.beta_end();
            let (path, st) = mode_i_cycle(&SdaExponential, &m, l, sn, 1.02 * u_end, 40000);
            assert!(st.broken);
            let a = area(&path[..=40000]);
            assert!((a - m.g_i).abs() / m.g_i < 0.01, "l={l}: area {a}");
            assert!((st.dissipated - m.g_i).abs() / m.g_i < 0.01);
            // On the softening branch, σ equals eq. (23) at the jump α = u − σ/K.
            for &(u, s) in &path[..=40000] {
                if u > 1.5 * u0 && s > 0.05 * sn {
                    let alpha = u - s / kn;
                    let want = soft.traction(alpha);
                    assert!((s - want).abs() < 1e-6 * sn, "u={u}: {s} vs {want}");
                }
            }
        }
    }
}
