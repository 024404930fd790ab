//! Linear softening with damage (eqs 11–12). Elastic up to δ_0 (the strength), then the
//! traction falls linearly to zero at full rupture δ_f = 2 G_c / T_0 (eq. 11 per unit area,
//! T_0 = K_n δ_0 the effective peak traction), so the area under the curve is G_c whatever the
//! cell size. Damage D = δ_f (δ_max − δ_0) / (δ_max (δ_f − δ_0)) (eq. 12) is irreversible:
//! unloading goes back to the origin along the secant (1 − D) K. The stored energy is
//! (1 − D) ψ₀ with ψ₀ = ½K_n δ², so damage dissipates ψ₀ dD; ∫ψ₀ dD from δ_0 to δ_f is exactly
//! ½T_0 δ_f = G_c. δ_0 and G_c are those of the mode mix at onset, kept for the rest of the
//! node's life: taken afresh each step, they made D jump when the mix turned during softening
//! (a node opened half-way in mode I and then slid to rupture dissipated 70 J/m² for
//! G_I = 50: the slide's mix moved G_c towards G_II mid-branch).
//! Compression after onset still strengthens the node in shear as Mohr–Coulomb says, through
//! the shear part of the opening that drives D (see `respond`).
//!
//! When the cell is so large that δ_f < δ_0 (snap-back, l > 2 G_c k_n / σ̄²) the law cannot
//! dissipate G_c; it then fails at δ_0 like the brittle law, and the node's `coarse` flag is
//! set so that the engine can report how many bonds were too coarse.

use super::mixed::{effective, elastic_below_onset, elastic_energy};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// The bilinear cohesive law of Fig. 6.
pub struct LinearSoftening;

impl BondLaw for LinearSoftening {
    fn name(&self) -> &'static str {
        "linear-softening"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        if st.broken {
            return BondOutput::default();
        }
        if st.kappa == 0.0 {
            // Never loaded past onset: κ records the largest effective opening beyond it.
            if let Some(r) = elastic_below_onset(input) {
                return r;
            }
        }
        let e = effective(m, input);
        let un = input.u_n.max(0.0);
        let tension_part = 0.5 * e.kn * un * un + 0.5 * e.kt * input.u_t * input.u_t;
        // The envelope (δ_0, G_c) is that of the mode mix of the step the node first reaches
        // onset (κ = 0 until then), kept in aux[0..2] with the shear strength τ̄_0 of that
        // step. D then follows the history of one opening alone, so the area under the path
        // stays G_c when the mix turns during softening. Mohr–Coulomb is kept through the
        // opening that drives D, δ_D = √(⟨u_n⟩² + (K_t/K_n)(w u_t)²) with w = τ̄_0/τ̄(σ): a
        // node compressed after onset must slide further (by τ̄(σ)/τ̄_0) to damage further,
        // and δ_D = δ_0 on the onset surface in pure shear at any σ.
        let (d0, g_c, w) = if st.kappa > 0.0 {
            let w = if input.strength_t > 0.0 {
                st.aux[2] / input.strength_t
            } else {
                1.0
            };
            (st.aux[0], st.aux[1], w)
        } else {
            (e.delta_0, e.g_c, 1.0)
        };
        let delta = if w == 1.0 {
            e.delta
        } else {
            let ut = w * input.u_t;
            (un * un + (e.kt / e.kn) * ut * ut).sqrt()
        };
        // The energy the stiffness loss releases per unit of D, tension_part, over the
        // ½K_n δ_D² the envelope integrates to G_c (1 but for a compressed shearing node,
        // which then dissipates more than G_c: its extra slip is friction's work).
        let psi_ratio = if delta > 0.0 {
            tension_part / (0.5 * e.kn * delta * delta)
        } else {
            1.0
        };
        let mut df = 2.0 * g_c / (e.kn * d0);
        if df <= d0 {
            df = d0;
            if delta >= d0 {
                st.coarse = true;
            }
        }
        if delta > st.kappa {
            let kappa_prev = st.kappa;
            if kappa_prev == 0.0 {
                st.aux = [d0, g_c, input.strength_t];
            }
            st.kappa = delta;
            if st.kappa >= df {
                // Full rupture: what the damaged spring still stores in tension and shear is
                // released. (A closing part stays in the engine's crack-closure spring.)
                st.dissipated += (1.0 - st.damage) * tension_part;
                st.damage = 1.0;
                st.broken = true;
                return BondOutput::default();
            }
            if st.kappa > d0 {
                let d = (df * (st.kappa - d0) / (st.kappa * (df - d0))).clamp(0.0, 1.0);
                if d > st.damage {
                    // With stored energy (1 − D) ψ₀(δ), ψ₀ = ½K_n δ², damage dissipates ψ₀ dD;
                    // ψ₀ is taken at the mean of this step's two openings (κ grows with δ).
                    let psi0 = 0.25
                        * e.kn
                        * (kappa_prev.max(d0).powi(2) + st.kappa * st.kappa)
                        * psi_ratio;
                    st.dissipated += psi0 * (d - st.damage);
                    st.damage = d;
                }
            }
        }
        let keep = 1.0 - st.damage;
        let sigma = if input.u_n > 0.0 {
            keep * e.kn * input.u_n
        } else {
            e.kn * input.u_n
        };
        let tau = keep * e.kt * input.u_t;
        let full = elastic_energy(&e, input);
        BondOutput {
            sigma,
            tau,
            energy: full - st.damage * tension_part,
        }
    }

    fn fracture_energy(&self, _m: &BondMaterial, st: &NodeState) -> Option<f64> {
        // G_c of the onset mix, kept in aux[1] from the step the node reached onset.
        (st.kappa > 0.0).then_some(st.aux[1])
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn linear_softening_area_equals_fracture_energy_at_any_length() {
        let m = material();
        let sn = 10e6;
        for l in [0.02, 0.005, 0.001] {
            let uf = 2.0 * m.g_i / sn;
            let (path, st) = mode_i_cycle(&LinearSoftening, &m, l, sn, 1.01 * uf, 20000);
            assert!(st.broken);
            let loading: Vec<(f64, f64)> = path[..=20000].to_vec();
            let a = area(&loading);
            assert!((a - m.g_i).abs() / m.g_i < 1e-3, "l={l}: area {a}");
            assert!(
                (st.dissipated - m.g_i).abs() / m.g_i < 1e-4,
                "l={l}: dissipated {}",
                st.dissipated
            );
        }
    }

    #[test]
    fn a_node_opened_then_slid_to_rupture_dissipates_the_energy_of_its_onset_mix() {
        // Opened in mode I half-way down the branch, then slid at that opening until it
        // ruptures: the mix turns from mode I to mostly mode II, but the envelope is the
        // one of the onset (G_I), and the area under the path is G_I. (Taken afresh each
        // step, δ_0 and G_c made D jump at the turn: 70.0 J/m² here, for G_I = 50.)
        let m = material();
        let (sn, l) = (10e6, 0.005);
        let u0 = sn / (m.k_n / l);
        let uf = 2.0 * m.g_i / sn;
        let st = open_then_slide(&LinearSoftening, &m, l, sn, u0 + 0.5 * (uf - u0));
        assert!(
            (st.dissipated - m.g_i).abs() < 0.01 * m.g_i,
            "dissipated {} J/m² for G_I {}",
            st.dissipated,
            m.g_i
        );
    }

    #[test]
    fn unloading_returns_along_the_damaged_secant() {
        let m = material();
        let (sn, l) = (10e6, 0.005);
        let u0 = sn * l / m.k_n;
        let uf = 2.0 * m.g_i / sn;
        let umax = u0 + 0.5 * (uf - u0);
        let (path, st) = mode_i_cycle(&LinearSoftening, &m, l, sn, umax, 4000);
        // Eq. (12) at u_max.
        let d = uf * (umax - u0) / (umax * (uf - u0));
        assert!((st.damage - d).abs() < 1e-12);
        for &(u, s) in &path[4001..] {
            let secant = (1.0 - d) * m.k_n / l * u;
            assert!((s - secant).abs() <= 1e-6 * sn, "u={u}: {s} vs {secant}");
        }
        // What was dissipated at half-way equals the loading work minus the secant's stored
        // energy, which the unloading path returns.
        let w = area(&path[..=4000]);
        let stored = 0.5 * (1.0 - d) * m.k_n / l * umax * umax;
        assert!((st.dissipated - (w - stored)).abs() / st.dissipated < 2e-3);
    }
}
