//! Consistent viscoplastic strong discontinuity (eqs 24–26): the crack's resistance is
//! T_0 + k_s β + s_d β̇, with β̇ ≈ Δβ/Δt, so the stress stays on the (rate-dependent) yield
//! surface and the return mapping of the rate-independent law still applies. Faster loading
//! raises the peak (the dynamic increase factor) and the energy spent. (The further option of
//! a rate-dependent fracture energy, σ̄ → σ̄ + s_d* β̇ in eq. 22, is not implemented yet: with
//! β̇ from the previous step it oscillates, and it needs the implicit form in the Newton step.)

use super::sda::{respond_with, Linear};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// Consistent viscoplastic strong discontinuity, linear softening.
pub struct Viscoplastic;

impl BondLaw for Viscoplastic {
    fn name(&self) -> &'static str {
        "viscoplastic"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        respond_with(m, input, st, m.viscosity, |t0, g| Linear { t0, g })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::BondMaterial;
    use super::*;

    /// Peak traction of a single node opened at `rate` (m/s) in pure mode I.
    fn peak(m: &BondMaterial, rate: f64) -> (f64, f64) {
        let l = 0.005;
        let sn = 10e6;
        let dt = 1e-8;
        let mut st = NodeState::default();
        let (mut u, mut best) = (0.0f64, 0.0f64);
        while !st.broken && u < 1e-3 {
            u += rate * dt;
            let r = Viscoplastic.respond(m, &mode_i(m, l, sn, u, dt), &mut st);
            best = best.max(r.sigma);
        }
        (best, st.dissipated)
    }

    #[test]
    fn without_viscosity_it_is_the_linear_sda_law() {
        let m = material();
        let (sn, l) = (10e6, 0.005);
        let (path, st) = mode_i_cycle(
            &Viscoplastic,
            &m,
            l,
            sn,
            1.05 * (sn * l / m.k_n + 2.0 * m.g_i / sn),
            20000,
        );
        assert!(st.broken);
        let a = area(&path[..=20000]);
        assert!((a - m.g_i).abs() / m.g_i < 0.01, "area {a}");
    }

    #[test]
    fn peak_strength_rises_monotonically_with_loading_rate() {
        let m = BondMaterial {
            viscosity: 2e6,
            ..material()
        };
        let rates = [1e-4, 1e-2, 1e-1, 1.0, 10.0];
        let peaks: Vec<f64> = rates.iter().map(|&r| peak(&m, r).0).collect();
        for w in peaks.windows(2) {
            assert!(w[1] > w[0], "{peaks:?}");
        }
        // Quasi-static loading gives back the strength.
        assert!((peaks[0] - 10e6).abs() / 10e6 < 0.01, "{peaks:?}");
        // Faster loading also spends more energy (the viscous part of the crack's resistance).
        assert!(peak(&m, 10.0).1 > peak(&m, 1e-4).1);
    }
}
