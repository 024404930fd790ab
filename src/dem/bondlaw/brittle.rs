//! The brittle law (eq. 10): linear elastic up to the strength, then removed at once. Kept as
//! the documented bad example: the energy it dissipates, G = σ̄² l / (2 k_n) per unit area,
//! shrinks with the cell size l, so results are not mesh-objective.

use super::mixed::{effective, elastic_below_onset};
use super::{BondInput, BondLaw, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// Removal at strength (quadratic mixed-mode onset).
pub struct Brittle;

impl BondLaw for Brittle {
    fn name(&self) -> &'static str {
        "brittle"
    }

    fn respond(&self, m: &BondMaterial, input: &BondInput, st: &mut NodeState) -> BondOutput {
        if st.broken {
            return BondOutput::default();
        }
        if let Some(r) = elastic_below_onset(input) {
            return r;
        }
        // At or past the strength: the tensile and shear energy is released at once, which is
        // all this law ever dissipates. A closing part stays in the crack-closure spring.
        let e = effective(m, input);
        st.dissipated +=
            0.5 * e.kn * input.u_n.max(0.0).powi(2) + 0.5 * e.kt * input.u_t * input.u_t;
        st.damage = 1.0;
        st.broken = true;
        BondOutput::default()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::*;

    #[test]
    fn brittle_bond_dissipates_eq10_energy_that_shrinks_with_length() {
        let m = material();
        let sn = 10e6;
        for l in [0.01, 0.001] {
            let u0 = sn * l / m.k_n;
            let (path, st) = mode_i_cycle(&Brittle, &m, l, sn, 1.5 * u0, 3000);
            assert!(st.broken);
            // Eq. (10) per unit area: G = σ̄² l / (2 k_n).
            let g_eq10 = sn * sn * l / (2.0 * m.k_n);
            assert!(
                (st.dissipated - g_eq10).abs() / g_eq10 < 2e-3,
                "{} vs {}",
                st.dissipated,
                g_eq10
            );
            let peak = path.iter().map(|p| p.1).fold(0.0, f64::max);
            assert!((peak - sn).abs() / sn < 2e-3);
        }
    }
}
