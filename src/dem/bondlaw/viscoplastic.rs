//! Consistent viscoplastic strong discontinuity (eqs 24–26): the crack's resistance is
//! T_0 + k_s β + s_d β̇, with β̇ ≈ Δβ/Δt, so the stress stays on the (rate-dependent) yield
//! surface and the return mapping of the rate-independent law still applies. Faster loading
//! raises the peak (the dynamic increase factor) and the energy spent.
//!
//! Rate-dependent fracture energy (the option after eq. 26): σ̄ → σ̄ + s_d* β̇ in eq. 22 with
//! the softening modulus k_s of the quasi-static law, so G_c → G_c (1 + s_d* β̇ / T_0)²
//! (`fracture_viscosity` s_d*, Pa·s/m; 0 turns it off). β̇ is the fastest crack opening the
//! node has reached, this step's solved implicitly with the jump ([`super::sda::Toughness`]).

use super::sda::{onset_fracture_energy, respond_with, Linear};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// Consistent viscoplastic strong discontinuity, linear softening.
pub struct Viscoplastic;

impl BondLaw for Viscoplastic {
    fn name(&self) -> &'static str {
        "viscoplastic"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        respond_with(m, input, st, m.viscosity, m.fracture_viscosity, |t0, g| {
            Linear { t0, g }
        })
    }

    fn fracture_energy(&self, m: &BondMaterial, st: &NodeState) -> Option<f64> {
        onset_fracture_energy(m, st)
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

    /// The rate-dependent fracture energy alone (s_d = 0, s_d* > 0), pure mode I at a constant
    /// opening rate u̇: while the crack softens at slope k_s, T = K(u − β) = T_0 + k_s β gives a
    /// constant β̇ = K u̇ / (K + k_s), and with k_s = −T_0² / (2G) and G = G_I (1 + s_d* β̇ /
    /// T_0)² (solved together by fixed point) the dissipated energy must be that G. Slow
    /// loading gives back G_I; faster loading spends more, monotonically; a crack opened fast
    /// and then held does not fail.
    #[test]
    fn fracture_energy_rises_with_the_crack_opening_rate_as_eq22_with_the_rate_term() {
        let s_star = 1e6;
        let m = BondMaterial {
            fracture_viscosity: s_star,
            ..material()
        };
        let (l, t0) = (0.005, 10e6);
        let k = m.k_n / l;
        let mut last = 0.0;
        for rate in [1e-4, 0.3, 1.0, 3.0, 10.0] {
            let (_, g) = peak(&m, rate);
            let mut want = m.g_i;
            for _ in 0..50 {
                let ks = -t0 * t0 / (2.0 * want);
                let beta_dot = k * rate / (k + ks);
                want = m.g_i * (1.0 + s_star * beta_dot / t0).powi(2);
            }
            assert!((g - want).abs() < 1e-4 * want, "u̇ {rate}: G {g} vs {want}");
            assert!(g > last, "u̇ {rate}: {g} after {last}");
            last = g;
        }
        assert!((peak(&m, 1e-4).1 - m.g_i).abs() < 1e-3 * m.g_i);
        // A crack opened fast and then held does not fail: its toughness stays raised.
        let mut st = NodeState::default();
        let (dt, mut u) = (1e-8, 0.0);
        while st.aux[1] < 2.0 * m.g_i / t0 * 1.2 {
            u += 10.0 * dt;
            Viscoplastic.respond(&m, &mode_i(&m, l, t0, u, dt), &mut st);
        }
        for _ in 0..1000 {
            Viscoplastic.respond(&m, &mode_i(&m, l, t0, u, dt), &mut st);
        }
        assert!(!st.broken, "held past the quasi-static β_end");
    }
}
