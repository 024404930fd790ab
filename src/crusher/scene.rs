//! The scene file: a crusher's geometry, operating point, feed and fidelity, in engineering
//! units (mm, rpm, t/h, kg, degrees) as a person writes them. [`Scene::from_json`] reads and
//! checks it; everything past this module is SI.

use super::feed_psd;
use super::preset::Preset;
use crate::dem::Material;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How the mantle spins about its own axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "lowercase")]
pub enum SpinSpec {
    /// Prescribed spin relative to the ground, rpm (negative: against the eccentric).
    Prescribed {
        /// Spin speed, rpm.
        rpm: f64,
    },
    /// Free spin driven by the rock contacts against bearing friction.
    Free {
        /// Moment of inertia of the mantle and shaft about their axis, kg·m².
        inertia_kgm2: f64,
        /// Coulomb friction torque of the bearings, N·m.
        bearing_torque_nm: f64,
    },
}

/// Machine geometry and kinematics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSpec {
    /// Concave (bowl liner and hopper wall) profile (r, z) from top to bottom, machine frame
    /// (z up), mm. Solid at larger r.
    pub concave_profile_mm: Vec<[f64; 2]>,
    /// Mantle profile (r, z) from top to bottom in the mantle frame: origin at the pivot, z
    /// along the mantle axis (negative below the pivot), mm. Solid towards the axis.
    pub mantle_profile_mm: Vec<[f64; 2]>,
    /// Height of the pivot on the machine axis with the mantle at mid travel, mm.
    pub pivot_z_mm: f64,
    /// Horizontal stroke of the mantle's lowest point, mm: the nutation angle is
    /// θ = asin(throw / 2L), L the distance of that point below the pivot.
    pub throw_mm: f64,
    /// Vertical travel of the mantle about mid travel that the hydraulics allow, mm: the CSS
    /// can be set anywhere this travel reaches.
    pub mantle_travel_mm: f64,
    /// Rate at which the hydraulics move the mantle to a new CSS, mm/s.
    pub setting_rate_mm_s: f64,
    /// Relief pressure of the hydraulics (tramp release), MPa: above it the mantle gives way
    /// downwards at the relief rate, and returns to its setting once the pressure drops.
    pub relief_pressure_mpa: f64,
    /// Rate at which the mantle gives way under relief, mm/s.
    pub relief_rate_mm_s: f64,
    /// Mantle spin.
    pub spin: SpinSpec,
    /// Hydraulic piston diameter, mm.
    pub piston_diameter_mm: f64,
    /// Mass of the main shaft and mantle carried by the piston, kg.
    pub shaft_mass_kg: f64,
    /// Open-side gap where the chamber first nips a rock: the largest rock the machine
    /// accepts, mm.
    pub feed_opening_mm: f64,
    /// Motor power of the empty machine turning at the scene's eccentric speed, kW (default
    /// 0); it scales with the eccentric speed.
    #[serde(default)]
    pub no_load_power_kw: f64,
    /// Efficiency of the drive from motor to mantle (default 1).
    #[serde(default = "d_one")]
    pub drive_efficiency: f64,
    /// Outlet plane: a fragment whose centroid falls below it is product, mm.
    pub discharge_z_mm: f64,
}

/// The feed: rate and size distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedSpec {
    /// Feed rate, t/h.
    pub rate_tph: f64,
    /// Class bounds of the feed size distribution (sieve sizes, ascending), mm.
    pub sizes_mm: Vec<f64>,
    /// Mass fraction in each class [sizes_mm[k], sizes_mm[k+1]) (one fewer than sizes; they
    /// are normalised).
    pub mass_fractions: Vec<f64>,
    /// Height at which rocks are released, mm.
    pub release_z_mm: f64,
    /// Radii of the annulus in which rocks are released, mm.
    pub release_r_mm: [f64; 2],
    /// Downward speed at release, m/s.
    pub release_speed_m_s: f64,
    /// Time a rock may wait for room in the hopper before the feed counts as choked, s.
    pub choke_wait_s: f64,
}

/// Speed–accuracy choices. Every one has a documented default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FidelitySpec {
    /// Voronoi cells per feed rock (default 8).
    #[serde(default = "d_cells")]
    pub cells_per_rock: usize,
    /// Rocks with a smaller sieve size are one unbreakable cell, mm (default 0: all rocks are
    /// tessellated).
    #[serde(default)]
    pub min_tessellated_mm: f64,
    /// Smallest feed rock simulated, mm (default: the smallest size of the scene's feed).
    /// Feed finer than this (from the FMU's `feedPsd` or the CLI's `--feed-psd`) bypasses the
    /// chamber into the product at its own sizes; the time step is set for rocks of this size.
    #[serde(default)]
    pub min_rock_mm: Option<f64>,
    /// Distinct tessellated templates per size class (default 4).
    #[serde(default = "d_templates")]
    pub templates: usize,
    /// Contact stiffness relative to the bond stiffness (default: the material's).
    #[serde(default)]
    pub contact_stiffness_scale: Option<f64>,
    /// Softened-rock similitude factor s (default 1): E × s, strengths and crack and fracture
    /// viscosities × √s, fracture energies unchanged. This keeps the impact number
    /// σ / (v √(ρE)) and the brittleness σ² l / (E G) of the real rock; strains at failure
    /// grow by 1/√s, quasi-static forces and power scale by √s (in the crusher only with
    /// `crumble_stress_mpa`: VALIDATION.md) and the time step grows by 1/√s. Gravity is not
    /// scaled.
    #[serde(default = "d_one")]
    pub material_scale: f64,
    /// Fraction of the critical time step (default 0.5).
    #[serde(default = "d_safety")]
    pub time_step_safety: f64,
    /// A cell overlapped by its contacts by more than this fraction of its volume crumbles
    /// to fines (default 0.15; see `crusher::discharge::crumble`).
    #[serde(default = "d_crumble")]
    pub crumble_overlap: f64,
    /// Crushing strength of a cell, MPa of the unsoftened rock (× √s under `material_scale`,
    /// like the bond strengths; default none). When given, a cell also crumbles once the force
    /// through it (half of what presses on it from all sides) puts F / (π r²) above this: a
    /// pinched cell then carries what a lump of rock of its size carries, not what its contact
    /// stiffness makes of the squeeze. See `Crusher::crumbling`.
    #[serde(default)]
    pub crumble_stress_mpa: Option<f64>,
    /// Bond law (default linear-softening).
    #[serde(default = "d_law")]
    pub law: String,
    /// Refinement: a crumbling cell is replaced by its own Voronoi tessellation into this many
    /// loose sub-cells, which can be pinched and refined again (default 0: no refinement,
    /// crumbling cells leave as fines). 2 to 64; needs `min_fragment_mm`. See
    /// `crusher::resolution`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub refine_into: usize,
    /// Smallest fragment refinement makes, mm: a crumbling cell whose sub-cells would be
    /// smaller (volume-equivalent diameter) crumbles to fines. The time step is set for
    /// loose fragments of this size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_fragment_mm: Option<f64>,
    /// Feed rocks travel as one rigid body (their hull) until the force through them reaches
    /// `swap_load_fraction` of their splitting load, and are then swapped for their bonded
    /// cells (default false).
    #[serde(default, skip_serializing_if = "is_false")]
    pub whole_rocks: bool,
    /// Fraction of its splitting load σ_t π r_eq² at which a whole rock is swapped for its
    /// cells (default 0.02, measured by the platen test: see `dem::swap`).
    #[serde(default = "d_swap_fraction", skip_serializing_if = "is_swap_default")]
    pub swap_load_fraction: f64,
}

fn d_cells() -> usize {
    8
}
fn d_templates() -> usize {
    4
}
fn d_one() -> f64 {
    1.0
}
fn d_safety() -> f64 {
    0.5
}
fn d_crumble() -> f64 {
    0.15
}
// The resolution fields are written only when set, so a scene without them serializes (and
// digests) as it did before they existed.
fn is_zero(k: &usize) -> bool {
    *k == 0
}
fn is_false(b: &bool) -> bool {
    !*b
}
fn is_swap_default(f: &f64) -> bool {
    *f == d_swap_fraction()
}
fn d_swap_fraction() -> f64 {
    crate::dem::swap::SWAP_LOAD_FRACTION
}
fn d_law() -> String {
    "linear-softening".into()
}

impl Default for FidelitySpec {
    fn default() -> Self {
        FidelitySpec {
            cells_per_rock: d_cells(),
            min_tessellated_mm: 0.0,
            min_rock_mm: None,
            templates: d_templates(),
            contact_stiffness_scale: None,
            material_scale: 1.0,
            time_step_safety: d_safety(),
            crumble_overlap: d_crumble(),
            crumble_stress_mpa: None,
            law: d_law(),
            refine_into: 0,
            min_fragment_mm: None,
            whole_rocks: false,
            swap_load_fraction: d_swap_fraction(),
        }
    }
}

/// Outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Sieve series for the PSD, mm (default: a √2 series from 1 mm to the feed top size).
    #[serde(default)]
    pub sieves_mm: Option<Vec<f64>>,
    /// Interval between VTK snapshots, s (default 0: none).
    #[serde(default)]
    pub snapshot_interval_s: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            sieves_mm: None,
            snapshot_interval_s: 0.0,
        }
    }
}

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// A name for reports.
    pub name: String,
    /// Rock material: a file name (relative to the scene file; `granite` is the built-in
    /// one) or the material itself.
    pub material: MaterialRef,
    /// Machine.
    pub machine: MachineSpec,
    /// Closed-side setting, mm.
    pub css_mm: f64,
    /// Eccentric speed, rpm.
    pub eccentric_speed_rpm: f64,
    /// Feed.
    pub feed: FeedSpec,
    /// Speed–accuracy choices.
    #[serde(default)]
    pub fidelity: FidelitySpec,
    /// Outputs.
    #[serde(default)]
    pub output: OutputSpec,
    /// Seed of every random choice (feed sizes, templates, orientations, strengths).
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Named fidelity presets (coarse, medium, fine) read off the scene's sweep; none by
    /// default. See [`super::preset`].
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub presets: BTreeMap<String, Preset>,
    /// Directory the scene was read from, for relative paths.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

fn d_seed() -> u64 {
    1
}

/// A material given by file name or inline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MaterialRef {
    /// A file name, relative to the scene file, or `granite` for the built-in granite.
    Name(String),
    /// The material itself.
    Inline(Box<Material>),
}

/// The lab scene shipped in resources/ (embedded at compile time).
pub const LAB_SCENE: &str = include_str!("../../resources/lab-crusher.json");
/// The CH660-class scene shipped in resources/ (embedded at compile time).
pub const CH660_SCENE: &str = include_str!("../../resources/ch660.json");

impl Scene {
    /// Parse and check a scene from JSON text; `base_dir` resolves relative file names.
    pub fn from_json(text: &str, base_dir: Option<&Path>) -> Result<Self, String> {
        let mut s: Scene = serde_json::from_str(text).map_err(|e| format!("scene: {e}"))?;
        s.base_dir = base_dir.map(Path::to_path_buf);
        s.validate()?;
        Ok(s)
    }

    /// Read and check a scene file.
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read scene {}: {e}", path.display()))?;
        Self::from_json(&text, path.parent()).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The embedded lab scene.
    pub fn lab() -> Self {
        // Embedded and tested: a failure here is a bug in the shipped file.
        Self::from_json(LAB_SCENE, None).expect("embedded lab-crusher.json is valid")
    }

    /// The rock material, with the fidelity's similitude and contact scaling applied.
    pub fn material(&self) -> Result<Material, String> {
        let mut m = match &self.material {
            MaterialRef::Inline(m) => (**m).clone(),
            MaterialRef::Name(n) if n == "granite" => Material::granite(),
            MaterialRef::Name(n) => {
                let p = match &self.base_dir {
                    Some(d) => d.join(n),
                    None => PathBuf::from(n),
                };
                Material::from_file(&p)?
            }
        };
        // Softened-rock similitude: E × s and strengths × √s keep the impact number
        // σ / (v √(ρ E)) and, with the fracture energies unchanged, the brittleness
        // σ² l / (E G) of the real rock. Strains at failure grow by 1/√s.
        let s = self.fidelity.material_scale;
        m.youngs_modulus *= s;
        m.tensile_strength *= s.sqrt();
        m.shear_strength *= s.sqrt();
        m.viscosity *= s.sqrt();
        m.fracture_viscosity *= s.sqrt();
        if let Some(c) = self.fidelity.contact_stiffness_scale {
            m.contact_stiffness_scale = c;
        }
        m.validate()?;
        Ok(m)
    }

    /// Check every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let m = &self.machine;
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "scene field '{name}' must be a positive number, got {v}"
                ))
            }
        };
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("scene field '{name}' must be ≥ 0, got {v}"))
            }
        };
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!(
                    "scene field '{name}' must be a finite number, got {v}"
                ))
            }
        };
        finite("machine.pivot_z_mm", m.pivot_z_mm)?;
        finite("machine.discharge_z_mm", m.discharge_z_mm)?;
        pos("machine.throw_mm", m.throw_mm)?;
        nonneg("machine.mantle_travel_mm", m.mantle_travel_mm)?;
        pos("machine.setting_rate_mm_s", m.setting_rate_mm_s)?;
        pos("machine.relief_pressure_mpa", m.relief_pressure_mpa)?;
        pos("machine.relief_rate_mm_s", m.relief_rate_mm_s)?;
        pos("machine.piston_diameter_mm", m.piston_diameter_mm)?;
        nonneg("machine.shaft_mass_kg", m.shaft_mass_kg)?;
        pos("machine.feed_opening_mm", m.feed_opening_mm)?;
        nonneg("machine.no_load_power_kw", m.no_load_power_kw)?;
        if !(m.drive_efficiency > 0.0 && m.drive_efficiency <= 1.0) {
            return Err(format!(
                "scene field 'machine.drive_efficiency' must be in (0, 1], got {}",
                m.drive_efficiency
            ));
        }
        match &m.spin {
            SpinSpec::Prescribed { rpm } => finite("machine.spin.rpm", *rpm)?,
            SpinSpec::Free {
                inertia_kgm2,
                bearing_torque_nm,
            } => {
                pos("machine.spin.inertia_kgm2", *inertia_kgm2)?;
                nonneg("machine.spin.bearing_torque_nm", *bearing_torque_nm)?;
            }
        }
        pos("css_mm", self.css_mm)?;
        nonneg("eccentric_speed_rpm", self.eccentric_speed_rpm)?;
        let f = &self.feed;
        nonneg("feed.rate_tph", f.rate_tph)?;
        if f.rate_tph > 0.0 && self.eccentric_speed_rpm == 0.0 {
            return Err("a crusher fed at a positive rate needs a positive eccentric speed".into());
        }
        if f.sizes_mm.len() < 2 || f.mass_fractions.len() != f.sizes_mm.len() - 1 {
            return Err(format!(
                "scene field 'feed': {} sizes need {} mass fractions, got {}",
                f.sizes_mm.len(),
                f.sizes_mm.len().saturating_sub(1),
                f.mass_fractions.len()
            ));
        }
        for &x in &f.sizes_mm {
            pos("feed.sizes_mm", x)?;
        }
        for w in f.sizes_mm.windows(2) {
            if w[1] <= w[0] {
                return Err(format!(
                    "scene field 'feed.sizes_mm' must ascend, got {} then {}",
                    w[0], w[1]
                ));
            }
        }
        for &x in &f.mass_fractions {
            nonneg("feed.mass_fractions", x)?;
        }
        if f.mass_fractions.iter().sum::<f64>() <= 0.0 {
            return Err("scene field 'feed.mass_fractions' must not all be zero".into());
        }
        let top = *f.sizes_mm.last().unwrap_or(&0.0);
        if top > m.feed_opening_mm {
            return Err(format!(
                "feed top size {top} mm is larger than the feed opening {} mm: such rocks \
                 would never enter the chamber",
                m.feed_opening_mm
            ));
        }
        finite("feed.release_z_mm", f.release_z_mm)?;
        nonneg("feed.release_r_mm[0]", f.release_r_mm[0])?;
        if !f.release_r_mm[1].is_finite() || f.release_r_mm[1] <= f.release_r_mm[0] {
            return Err(
                "scene field 'feed.release_r_mm' must be [inner, outer] with outer > inner".into(),
            );
        }
        nonneg("feed.release_speed_m_s", f.release_speed_m_s)?;
        pos("feed.choke_wait_s", f.choke_wait_s)?;
        let q = &self.fidelity;
        if q.cells_per_rock == 0 || q.cells_per_rock > 10_000 {
            return Err(format!(
                "scene field 'fidelity.cells_per_rock' must be 1 to 10000, got {}",
                q.cells_per_rock
            ));
        }
        if q.templates == 0 || q.templates > 64 {
            return Err(format!(
                "scene field 'fidelity.templates' must be 1 to 64, got {}",
                q.templates
            ));
        }
        nonneg("fidelity.min_tessellated_mm", q.min_tessellated_mm)?;
        if let Some(v) = q.min_rock_mm {
            pos("fidelity.min_rock_mm", v)?;
        }
        pos("fidelity.material_scale", q.material_scale)?;
        if let Some(c) = q.contact_stiffness_scale {
            pos("fidelity.contact_stiffness_scale", c)?;
        }
        if !(q.time_step_safety > 0.0 && q.time_step_safety <= 1.0) {
            return Err(format!(
                "scene field 'fidelity.time_step_safety' must be in (0, 1], got {}",
                q.time_step_safety
            ));
        }
        pos("fidelity.crumble_overlap", q.crumble_overlap)?;
        if let Some(c) = q.crumble_stress_mpa {
            pos("fidelity.crumble_stress_mpa", c)?;
        }
        if q.refine_into != 0 {
            if !(2..=64).contains(&q.refine_into) {
                return Err(format!(
                    "scene field 'fidelity.refine_into' must be 0 (off) or 2 to 64, got {}",
                    q.refine_into
                ));
            }
            match q.min_fragment_mm {
                Some(v) => pos("fidelity.min_fragment_mm", v)?,
                None => {
                    return Err("scene field 'fidelity.refine_into' needs \
                                'fidelity.min_fragment_mm', the smallest fragment, mm"
                        .into())
                }
            }
        }
        if q.swap_load_fraction.is_nan()
            || q.swap_load_fraction <= 0.0
            || q.swap_load_fraction > 1.0
        {
            return Err(format!(
                "scene field 'fidelity.swap_load_fraction' must be in (0, 1], got {}",
                q.swap_load_fraction
            ));
        }
        crate::dem::bondlaw::law_by_name(&q.law).map_err(|e| e.to_string())?;
        if let Some(s) = &self.output.sieves_mm {
            if s.is_empty() {
                return Err("scene field 'output.sieves_mm' must not be empty".into());
            }
            for &x in s {
                pos("output.sieves_mm", x)?;
            }
            for w in s.windows(2) {
                if w[1] <= w[0] {
                    return Err("scene field 'output.sieves_mm' must ascend".into());
                }
            }
        }
        nonneg(
            "output.snapshot_interval_s",
            self.output.snapshot_interval_s,
        )?;
        self.material()?;
        self.check_presets()
    }

    /// Smallest feed rock simulated, mm: `fidelity.min_rock_mm`, or the smallest size of the
    /// feed.
    pub fn min_rock_mm(&self) -> f64 {
        self.fidelity
            .min_rock_mm
            .unwrap_or_else(|| self.feed.sizes_mm.first().copied().unwrap_or(0.0))
    }

    /// Feed the sizes of a cumulative passing curve: `passing` at `sieves_mm` (checked as
    /// [`feed_psd::classes_from_passing`] checks it). The smallest simulated rock stays the
    /// scene's, so finer feed bypasses the chamber.
    pub fn set_feed_passing(&mut self, sieves_mm: &[f64], passing: &[f64]) -> Result<(), String> {
        let (sizes, fractions) =
            feed_psd::classes_from_passing(sieves_mm, passing, self.machine.feed_opening_mm)?;
        self.fidelity.min_rock_mm = Some(self.min_rock_mm());
        self.feed.sizes_mm = sizes;
        self.feed.mass_fractions = fractions;
        Ok(())
    }

    /// The sieve series, mm: the scene's, or a √2 series from 1 mm up to the first sieve
    /// at or above the feed top size.
    pub fn sieves_mm(&self) -> Vec<f64> {
        if let Some(s) = &self.output.sieves_mm {
            return s.clone();
        }
        let top = *self.feed.sizes_mm.last().unwrap_or(&1.0);
        let mut v = vec![1.0];
        while *v.last().unwrap_or(&top) < top {
            let next = v[v.len() - 1] * std::f64::consts::SQRT_2;
            v.push(next);
        }
        v
    }
}
