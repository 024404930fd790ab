//! Bond laws behind one trait. A law maps a node's openings (normal u_n and tangential u_t,
//! metres) to tractions (σ, τ, Pa) and updates the node's history. Adding a law is one file
//! here plus one entry in [`LAWS`], the one list of laws: the CLI's usage, the device's law ids
//! and the shader's `LAW_*` constants are made from it.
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

/// One registered law.
pub struct LawEntry {
    /// The name used on the CLI and in scene files.
    pub name: &'static str,
    /// The law (laws keep no state of their own: a node's history is in its [`NodeState`]).
    pub law: &'static dyn BondLaw,
    /// Whether the device step has a version of it (`shaders/laws.wgsl`, under the constant
    /// [`LawEntry::wgsl_constant`], with its index in [`LAWS`] as the id).
    pub on_device: bool,
}

impl LawEntry {
    /// The WGSL constant naming the law's device id: `LAW_` and the name in capitals, dashes
    /// as underscores (`linear-softening` → `LAW_LINEAR_SOFTENING`).
    pub fn wgsl_constant(&self) -> String {
        format!("LAW_{}", self.name.to_uppercase().replace('-', "_"))
    }
}

/// The registered laws. A law's index here is its id on the device.
pub const LAWS: &[LawEntry] = &[
    LawEntry {
        name: "brittle",
        law: &brittle::Brittle,
        on_device: true,
    },
    LawEntry {
        name: "linear-softening",
        law: &linear_softening::LinearSoftening,
        on_device: true,
    },
    LawEntry {
        name: "sda-linear",
        law: &sda_linear::SdaLinear,
        on_device: true,
    },
    LawEntry {
        name: "sda-exponential",
        law: &sda_exponential::SdaExponential,
        on_device: true,
    },
    LawEntry {
        name: "viscoplastic",
        law: &viscoplastic::Viscoplastic,
        on_device: true,
    },
];

/// The registered laws' names, comma-separated (for usage texts and messages).
pub fn law_names() -> String {
    LAWS.iter().map(|l| l.name).collect::<Vec<_>>().join(", ")
}

/// The law registered under `name`, or an error listing the known names.
pub fn law_by_name(name: &str) -> Result<&'static dyn BondLaw, String> {
    law_entry(name).map(|e| e.law)
}

/// The registry's entry of the law called `name`, or an error listing the known names.
pub fn law_entry(name: &str) -> Result<&'static LawEntry, String> {
    LAWS.iter()
        .find(|l| l.name == name)
        .ok_or_else(|| format!("unknown bond law '{name}' (known: {})", law_names()))
}

/// The device's id of the law called `name`: refused, by name, for a law that is not
/// registered or has no device version.
pub fn device_law_id(name: &str) -> Result<u32, String> {
    let i = LAWS.iter().position(|l| l.name == name);
    match i.map(|i| (i, &LAWS[i])) {
        Some((i, l)) if l.on_device => Ok(i as u32),
        _ => {
            let device: Vec<&str> = LAWS
                .iter()
                .filter(|l| l.on_device)
                .map(|l| l.name)
                .collect();
            Err(format!(
                "bond law '{name}' has no device version (device laws: {})",
                device.join(", ")
            ))
        }
    }
}

/// The shader's law constants, one `const LAW_…: u32 = id;` line per law with a device
/// version, prepended to `shaders/laws.wgsl` wherever it is compiled.
pub fn wgsl_law_constants() -> String {
    LAWS.iter()
        .enumerate()
        .filter(|(_, l)| l.on_device)
        .map(|(i, l)| format!("const {}: u32 = {i}u;\n", l.wgsl_constant()))
        .collect()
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
        for l in LAWS {
            assert_eq!(l.law.name(), l.name);
        }
        assert!(law_by_name("linear-softening").is_ok());
        let err = law_by_name("glue").err().unwrap();
        assert!(err.contains("brittle") && err.contains("glue"));
    }

    #[test]
    fn the_device_ids_and_wgsl_constants_come_from_the_registry() {
        assert_eq!(device_law_id("brittle"), Ok(0));
        assert_eq!(device_law_id("viscoplastic"), Ok(4));
        let err = device_law_id("glue").err().unwrap_or_default();
        assert!(err.contains("'glue' has no device version"), "{err}");
        let consts = wgsl_law_constants();
        assert!(
            consts.contains("const LAW_LINEAR_SOFTENING: u32 = 1u;"),
            "{consts}"
        );
        assert_eq!(
            consts.lines().count(),
            LAWS.iter().filter(|l| l.on_device).count()
        );
    }
}
