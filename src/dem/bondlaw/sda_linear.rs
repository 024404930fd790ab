//! Strong discontinuity with linear softening (eqs 13–22): the crack's traction falls from T_0
//! as T_0 + k_s β with k_s = −T_0²/(2G_c), so the area under the traction–jump curve is G_c
//! (eq. 22) at any cell size, and irreversibility lives in the jump α.

use super::sda::{respond_with, Linear};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// Strong discontinuity, linear softening, return mapping.
pub struct SdaLinear;

impl BondLaw for SdaLinear {
    fn name(&self) -> &'static str {
        "sda-linear"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        respond_with(m, input, st, 0.0, 0.0, |t0, g| Linear { t0, g })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn sda_linear_area_is_g_and_unloading_keeps_the_jump() {
        let m = material();
        let sn = 10e6;
        for l in [0.02, 0.005, 0.001] {
            let kn = m.k_n / l;
            let u0 = sn / kn;
            let alpha_max = 2.0 * m.g_i / sn;
            let (path, st) = mode_i_cycle(&SdaLinear, &m, l, sn, 1.05 * (u0 + alpha_max), 20000);
            assert!(st.broken, "l={l}");
            let a = area(&path[..=20000]);
            assert!((a - m.g_i).abs() / m.g_i < 0.01, "l={l}: area {a}");
            assert!(
                (st.dissipated - m.g_i).abs() / m.g_i < 0.01,
                "l={l}: dissipated {}",
                st.dissipated
            );
        }
        // Half-way: unload and check σ = K(u − α), zero once u ≤ α.
        let l = 0.005;
        let kn = m.k_n / l;
        let umax = sn / kn + 0.5 * 2.0 * m.g_i / sn;
        let (path, st) = mode_i_cycle(&SdaLinear, &m, l, sn, umax, 4000);
        let alpha = st.aux[0];
        assert!(alpha > 0.0);
        for &(u, s) in &path[4001..] {
            let want = (kn * (u - alpha)).max(0.0);
            assert!((s - want).abs() <= 1e-6 * sn, "u={u}: {s} vs {want}");
        }
    }
}
