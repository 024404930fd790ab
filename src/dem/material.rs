//! Rock material: elastic, strength, fracture and contact parameters, read from JSON.
//! Every field is SI (Pa, kg/m³, J/m²).

use serde::{Deserialize, Serialize};
use std::path::Path;

/// A rock material. Bond strengths are micro-parameters of the bonded model (they set, but are
/// not equal to, the macroscopic BTS and UCS); see the laboratory benches.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name shown in outputs.
    pub name: String,
    /// Density, kg/m³.
    pub density: f64,
    /// Young's modulus of the intact rock, Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio (the nodal-bond lattice represents 0 ≤ ν ≤ 0.25).
    pub poisson_ratio: f64,
    /// Bond tensile strength σ̄, Pa.
    pub tensile_strength: f64,
    /// Bond shear strength τ̄, Pa; with `bond_friction_angle_deg` it is the cohesion c of
    /// the Mohr–Coulomb strength c + tan φ ⟨−σ⟩ (the JSON may call it `cohesion`).
    #[serde(alias = "cohesion")]
    pub shear_strength: f64,
    /// Internal friction angle φ of the bonds, degrees (default 0: the shear strength does not
    /// depend on the normal traction). A compressed node needs τ̄ = c + tan φ |σ| to fail.
    #[serde(default)]
    pub bond_friction_angle_deg: f64,
    /// Mode I fracture energy G_I, J/m².
    pub fracture_energy_i: f64,
    /// Mode II fracture energy G_II, J/m² (defaults to 5 G_I when absent).
    #[serde(default)]
    pub fracture_energy_ii: Option<f64>,
    /// Normal coefficient of restitution of cell contacts (0 < e ≤ 1).
    pub restitution: f64,
    /// Coulomb friction coefficient of cell contacts.
    pub friction: f64,
    /// Contact Young's modulus as a fraction of `youngs_modulus` (1 = full stiffness; smaller
    /// values allow longer time steps at the price of larger overlaps).
    #[serde(default = "one")]
    pub contact_stiffness_scale: f64,
    /// Damping ratio of the viscous dashpot in parallel with every intact bond node (relative
    /// to the node's own spring and the pair's effective mass). It stands for the rock's
    /// internal damping and lets a bonded rock come to rest; 0 turns it off.
    #[serde(default = "default_bond_damping")]
    pub bond_damping_ratio: f64,
    /// Crack viscosity s_d of the viscoplastic law (eq. 25), Pa·s/m (0: rate-independent).
    #[serde(default)]
    pub viscosity: f64,
    /// Fracture viscosity s_d* of the viscoplastic law, Pa·s/m (default 0): the fracture
    /// energy rises with the crack's opening rate β̇ as G (1 + s_d* β̇ / σ̄)² (σ̄ → σ̄ + s_d* β̇
    /// in eq. 22).
    #[serde(default)]
    pub fracture_viscosity: f64,
    /// Cells per mineral grain (absent or 1: every cell is a grain). Bonds inside a grain keep
    /// the nominal strengths; bonds between grains get `grain_boundary_strength_factor`.
    #[serde(default)]
    pub cells_per_grain: Option<usize>,
    /// Strength of grain-boundary bonds relative to intra-grain bonds (default 1).
    #[serde(default = "one")]
    pub grain_boundary_strength_factor: f64,
    /// Weibull modulus of bond strengths (absent: every bond has the nominal strength).
    #[serde(default)]
    pub weibull_modulus: Option<f64>,
}

fn one() -> f64 {
    1.0
}

fn default_bond_damping() -> f64 {
    0.05
}

impl Material {
    /// The default granite shipped in `resources/granite.json` (embedded at compile time).
    pub fn granite() -> Self {
        // The embedded file is part of the build and is tested; a parse failure is a bug.
        serde_json::from_str(include_str!("../../resources/granite.json"))
            .expect("embedded granite.json is valid")
    }

    /// Read and validate a material file.
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let m: Material =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        m.validate()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(m)
    }

    /// Mode II fracture energy, J/m².
    pub fn g_ii(&self) -> f64 {
        self.fracture_energy_ii
            .unwrap_or(5.0 * self.fracture_energy_i)
    }

    /// tan φ of the bonds' internal friction angle.
    pub fn bond_friction_tan(&self) -> f64 {
        self.bond_friction_angle_deg.to_radians().tan()
    }

    /// Check every field's range, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| -> Result<(), String> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "material field '{name}' must be a positive number, got {v}"
                ))
            }
        };
        pos("density", self.density)?;
        pos("youngs_modulus", self.youngs_modulus)?;
        pos("tensile_strength", self.tensile_strength)?;
        pos("shear_strength", self.shear_strength)?;
        pos("fracture_energy_i", self.fracture_energy_i)?;
        pos("fracture_energy_ii", self.g_ii())?;
        pos("contact_stiffness_scale", self.contact_stiffness_scale)?;
        if !(self.poisson_ratio.is_finite() && (0.0..0.5).contains(&self.poisson_ratio)) {
            return Err(format!(
                "material field 'poisson_ratio' must be in [0, 0.5), got {}",
                self.poisson_ratio
            ));
        }
        if !(self.restitution.is_finite() && self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(format!(
                "material field 'restitution' must be in (0, 1], got {}",
                self.restitution
            ));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(format!(
                "material field 'friction' must be ≥ 0, got {}",
                self.friction
            ));
        }
        if !(self.bond_friction_angle_deg.is_finite()
            && (0.0..=60.0).contains(&self.bond_friction_angle_deg))
        {
            return Err(format!(
                "material field 'bond_friction_angle_deg' must be in [0, 60] degrees, got {}",
                self.bond_friction_angle_deg
            ));
        }
        if !(self.bond_damping_ratio.is_finite() && (0.0..=1.0).contains(&self.bond_damping_ratio))
        {
            return Err(format!(
                "material field 'bond_damping_ratio' must be in [0, 1], got {}",
                self.bond_damping_ratio
            ));
        }
        if !(self.fracture_viscosity.is_finite() && self.fracture_viscosity >= 0.0) {
            return Err(format!(
                "material field 'fracture_viscosity' must be ≥ 0, got {}",
                self.fracture_viscosity
            ));
        }
        if !(self.viscosity.is_finite() && self.viscosity >= 0.0) {
            return Err(format!(
                "material field 'viscosity' must be ≥ 0, got {}",
                self.viscosity
            ));
        }
        pos(
            "grain_boundary_strength_factor",
            self.grain_boundary_strength_factor,
        )?;
        if self.cells_per_grain == Some(0) {
            return Err("material field 'cells_per_grain' must be at least 1".into());
        }
        if let Some(m) = self.weibull_modulus {
            pos("weibull_modulus", m)?;
        }
        Ok(())
    }

    /// Bond stiffnesses (k_n, k_t), Pa, from E and ν for a random nodal-bond lattice under the
    /// affine (uniform strain) assumption: with r = k_t/k_n, E = k_n (2 + 3r)/(4 + r) and
    /// ν = (1 − r)/(4 + r). The lattice cannot represent ν > 0.25; those are clamped to r = 0.
    /// The affine estimate is an upper bound; the tension bench measures the apparent modulus
    /// (within 3% of E at 200 and 800 cells, +15% at 50: VALIDATION.md).
    pub fn bond_stiffness(&self) -> (f64, f64) {
        let nu = self.poisson_ratio.min(0.25);
        let r = (1.0 - 4.0 * nu) / (1.0 + nu);
        let kn = self.youngs_modulus * (4.0 + r) / (2.0 + 3.0 * r);
        (kn, r * kn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_granite_is_valid_and_bad_fields_are_named() {
        let g = Material::granite();
        g.validate().unwrap();
        let mut bad = g.clone();
        bad.restitution = 1.5;
        assert!(bad.validate().unwrap_err().contains("restitution"));
        let mut bad = g;
        bad.density = f64::NAN;
        assert!(bad.validate().unwrap_err().contains("density"));
    }

    #[test]
    fn cohesion_and_friction_angle_are_read_and_checked() {
        let text = include_str!("../../resources/granite.json").replace(
            "\"shear_strength\"",
            "\"bond_friction_angle_deg\": 30.0, \"cohesion\"",
        );
        let m: Material = serde_json::from_str(&text).unwrap();
        m.validate().unwrap();
        assert_eq!(m.shear_strength, Material::granite().shear_strength);
        assert!((m.bond_friction_tan() - 30f64.to_radians().tan()).abs() < 1e-15);
        assert_eq!(Material::granite().bond_friction_tan(), 0.0);
        let bad = Material {
            bond_friction_angle_deg: 75.0,
            ..m
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .contains("bond_friction_angle_deg"));
    }
}
