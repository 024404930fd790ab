//! Strong discontinuity with linear softening (eqs 13–22): the crack's traction falls from T_0
//! as T_0 + k_s β with k_s = −T_0²/(2G_c), so the area under the traction–jump curve is G_c
//! (eq. 22) at any cell size, and irreversibility lives in the jump α.

use super::sda::{onset_fracture_energy, respond_with, Linear};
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

    fn fracture_energy(&self, m: &BondMaterial, st: &NodeState) -> Option<f64> {
        onset_fracture_energy(m, st)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn a_crack_nearly_spent_then_pulled_far_past_its_end_fails() {
        // Opened slowly until β is within 0.1% of β_end = 2G/T_0, then pulled in one step to
        // four times the opening: the crack is spent, so the node must fail and carry nothing.
        // (With the softening's slope kept beyond β_end the Newton iteration cycled across
        // β_end: here the node failed still holding its bulk's strain and booked 949 J/m²; in
        // a guided crack such nodes stayed intact at ten times T_0 for thousands of steps.)
        let m = material();
        let (sn, l) = (10e6, 0.05);
        let kn = m.k_n / l;
        let beta_end = 2.0 * m.g_i / sn;
        // On the softening branch T_0 + k_s β = K(u − β), so β = 0.999 β_end at this u.
        let k_s = -sn * sn / (2.0 * m.g_i);
        let u = sn / kn + 0.999 * beta_end * (1.0 + k_s / kn);
        let mut st = NodeState::default();
        let n = 20000;
        for k in 0..=n {
            SdaLinear.respond(
                &m,
                &mode_i(&m, l, sn, u * k as f64 / n as f64, 1e-7),
                &mut st,
            );
        }
        assert!(!st.broken && st.aux[1] > 0.99 * beta_end, "β {}", st.aux[1]);
        let r = SdaLinear.respond(&m, &mode_i(&m, l, sn, 4.0 * u, 1e-7), &mut st);
        assert!(
            st.broken,
            "β {} of β_end {beta_end}, σ {}",
            st.aux[1], r.sigma
        );
        assert_eq!(r.sigma, 0.0);
        assert!(
            (st.dissipated - m.g_i).abs() < 0.01 * m.g_i,
            "{}",
            st.dissipated
        );
    }

    #[test]
    fn a_jump_opened_then_slid_to_rupture_dissipates_the_energy_of_its_onset_mix() {
        // Opened in mode I until the jump is half-way to its end, then slid at that opening
        // until the crack is spent: the envelope stays the onset's (mode I: T_0 = σ̄, G_I),
        // so the crack's work is G_I. (With T_0 and G_c from each step's direction the same
        // path dissipated 67.9 J/m² for G_I = 50.)
        let m = material();
        let (sn, l) = (10e6, 0.005);
        let un = sn / (m.k_n / l) + 0.5 * 2.0 * m.g_i / sn;
        let st = open_then_slide(&SdaLinear, &m, l, sn, un);
        assert!(
            (st.dissipated - m.g_i).abs() < 0.01 * m.g_i,
            "dissipated {} J/m² for G_I {}",
            st.dissipated,
            m.g_i
        );
    }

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
