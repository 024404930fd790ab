//! Bond laws behind one trait. A law maps a node's openings (normal u_n and tangential u_t,
//! metres) to tractions (σ, τ, Pa) and updates the node's history. Adding a law is one file
//! here plus one line in [`LAWS`].
//!
//! Mixed mode (section 3.1.2) works through effective quantities, see [`mixed`]: the effective
//! opening δ = √(⟨u_n⟩² + (K_t/K_n) u_t²) makes ½K_n δ² the elastic energy, onset follows the
//! quadratic criterion (σ/σ̄)² + (τ/τ̄)² = 1, and the fracture energy interpolates between G_I
//! and G_II by the energy mode mixity of the node's onset, kept for the rest of its life.
//! Closing (u_n < 0) is always elastic and
//! undamaged, and after a node breaks the engine keeps it as a frictional crack-closure spring
//! ([`crate::dem::closure`]) until the whole face has failed and opened, or has torn; then
//! contact takes over.

pub mod brittle;
pub mod linear_softening;
pub mod mixed;
pub mod sda;
pub mod sda_exponential;
pub mod sda_linear;
pub mod viscoplastic;

use super::bonds::NodeState;

/// Elastic and fracture parameters shared by all nodes of a material.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct BondMaterial {
    /// Normal material stiffness k_n (σ = k_n ε), Pa.
    pub k_n: f64,
    /// Tangential material stiffness k_t (τ = k_t γ), Pa.
    pub k_t: f64,
    /// Mode I fracture energy, J/m².
    pub g_i: f64,
    /// Mode II fracture energy, J/m².
    pub g_ii: f64,
    /// Crack viscosity s_d of the viscoplastic law (eq. 25), Pa·s/m.
    pub viscosity: f64,
    /// tan φ of the bonds' internal friction angle: a node's shear strength is
    /// τ̄ = c + tan φ ⟨−σ⟩ ([`mixed::mohr_coulomb`]); 0 makes it the cohesion c alone.
    #[serde(default)]
    pub friction_tan: f64,
    /// Fracture viscosity s_d* of the viscoplastic law's rate-dependent fracture energy,
    /// Pa·s/m (0: G_c does not depend on the rate).
    #[serde(default)]
    pub fracture_viscosity: f64,
}

/// One node's kinematics for this step.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct BondInput {
    /// Normal opening u_n = d·n, m (positive opens).
    pub u_n: f64,
    /// Tangential opening |d − (d·n)n|, m.
    pub u_t: f64,
    /// Reference length l, m.
    pub length: f64,
    /// Normal penalty K_n = k_n / l, Pa/m (given, so that no law divides per node).
    pub kn: f64,
    /// Tangential penalty K_t = k_t / l, Pa/m.
    pub kt: f64,
    /// Tensile strength σ̄, Pa.
    pub strength_n: f64,
    /// Shear strength τ̄ at this step's normal traction, Pa (the cohesion raised by the
    /// compression, [`mixed::mohr_coulomb`]).
    pub strength_t: f64,
    /// Time step, s (for rate-dependent laws).
    pub dt: f64,
}

/// A law's answer for one node.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondOutput {
    /// Normal traction σ, Pa (positive = tension).
    pub sigma: f64,
    /// Shear traction τ ≥ 0 along the tangential opening, Pa.
    pub tau: f64,
    /// Elastic energy stored per unit bond area, J/m².
    pub energy: f64,
}

/// A bond law: tractions from openings, with irreversible history in [`NodeState`]. The law
/// adds what it dissipates to `state.dissipated` (J/m²) and sets `state.broken` when the node
/// can carry no traction again.
///
/// Every law must be linear elastic (σ = K_n u_n, τ = K_t u_t, no history change) for a node
/// with default state that lies below the quadratic onset criterion; the engine relies on this
/// to skip the law for intact nodes ([`mixed::elastic_below_onset`]).
pub trait BondLaw: Send + Sync {
    /// The name used on the CLI and in scene files.
    fn name(&self) -> &'static str;
    /// Tractions for this step's openings; updates the history.
    fn respond(&self, m: &BondMaterial, input: &BondInput, state: &mut NodeState) -> BondOutput;
    /// The fracture energy (J/m²) the node's history commits the law to dissipate between
    /// onset and rupture: the G_c of its mode mix at onset. The engine reads it in the step
    /// the law breaks the node, before the crack closure takes over the history slots (see
    /// [`crate::dem::energy::FractureAccount`]). `None` for a law that owes none (brittle) and
    /// for a node never loaded past onset.
    fn fracture_energy(&self, _m: &BondMaterial, _state: &NodeState) -> Option<f64> {
        None
    }
}

/// Makes a law.
pub type LawMaker = fn() -> Box<dyn BondLaw>;

/// The registered laws, by CLI name.
pub const LAWS: &[(&str, LawMaker)] = &[
    ("brittle", || Box::new(brittle::Brittle)),
    ("linear-softening", || {
        Box::new(linear_softening::LinearSoftening)
    }),
    ("sda-linear", || Box::new(sda_linear::SdaLinear)),
    ("sda-exponential", || {
        Box::new(sda_exponential::SdaExponential)
    }),
    ("viscoplastic", || Box::new(viscoplastic::Viscoplastic)),
];

/// The law registered under `name`, or an error listing the known names.
pub fn law_by_name(name: &str) -> Result<Box<dyn BondLaw>, String> {
    law_maker(name).map(|make| make())
}

/// The registry's maker of the law called `name`.
pub fn law_maker(name: &str) -> Result<LawMaker, String> {
    LAWS.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, make)| *make)
        .ok_or_else(|| {
            let names: Vec<&str> = LAWS.iter().map(|(n, _)| *n).collect();
            format!("unknown bond law '{name}' (known: {})", names.join(", "))
        })
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;

    /// Drive one node in pure mode I from zero to `u_max` and back to zero in `steps` steps
    /// each way; returns (opening, traction) pairs and the final state.
    pub fn mode_i_cycle(
        law: &dyn BondLaw,
        m: &BondMaterial,
        l: f64,
        sn: f64,
        u_max: f64,
        steps: usize,
    ) -> (Vec<(f64, f64)>, NodeState) {
        let mut st = NodeState::default();
        let mut out = Vec::new();
        for k in (0..=steps).chain((0..steps).rev()) {
            let u = u_max * k as f64 / steps as f64;
            let r = law.respond(m, &mode_i(m, l, sn, u, 1e-7), &mut st);
            out.push((u, r.sigma));
        }
        (out, st)
    }

    /// Open one node in mode I from zero to `u_n` (m) in 20,000 steps, then slide it at that
    /// opening in steps of 10 nm until it breaks; returns the final state.
    pub fn open_then_slide(
        law: &dyn BondLaw,
        m: &BondMaterial,
        l: f64,
        sn: f64,
        u_n: f64,
    ) -> NodeState {
        let mut st = NodeState::default();
        let n = 20000;
        for k in 0..=n {
            law.respond(
                m,
                &mode_i(m, l, sn, u_n * k as f64 / n as f64, 1e-7),
                &mut st,
            );
        }
        let mut k = 0;
        while !st.broken {
            k += 1;
            let inp = BondInput {
                u_t: 1e-8 * k as f64,
                ..mode_i(m, l, sn, u_n, 1e-7)
            };
            law.respond(m, &inp, &mut st);
            assert!(k < 10_000_000, "{} never broke", law.name());
        }
        st
    }

    /// A pure mode I opening `u` (m) of a node of length `l` (m), tensile strength `sn` (Pa,
    /// shear strength 3 sn) and time step `dt` (s).
    pub fn mode_i(m: &BondMaterial, l: f64, sn: f64, u: f64, dt: f64) -> BondInput {
        BondInput {
            u_n: u,
            u_t: 0.0,
            length: l,
            kn: m.k_n / l,
            kt: m.k_t / l,
            strength_n: sn,
            strength_t: 3.0 * sn,
            dt,
        }
    }

    /// Trapezoid area under a loading path, J/m².
    pub fn area(path: &[(f64, f64)]) -> f64 {
        path.windows(2)
            .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
            .sum()
    }

    /// A granite-like bond material.
    pub fn material() -> BondMaterial {
        BondMaterial {
            k_n: 1.0e11,
            k_t: 1.5e10,
            g_i: 50.0,
            g_ii: 250.0,
            viscosity: 0.0,
            friction_tan: 0.0,
            fracture_viscosity: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_knows_the_engine_laws_and_rejects_others() {
        for (name, make) in LAWS {
            assert_eq!(make().name(), *name);
        }
        assert!(law_by_name("linear-softening").is_ok());
        let err = law_by_name("glue").err().unwrap();
        assert!(err.contains("brittle") && err.contains("glue"));
    }
}
