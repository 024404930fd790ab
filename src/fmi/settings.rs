//! What the importer has set on an FMU instance: the parameters and inputs of
//! modelDescription.xml, in its units, before the crusher is built from them.

use super::variables as var;

/// What the importer has set, in the units of modelDescription.xml. `None` and 0 / empty mean
/// "the scene's value".
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// CSS, mm.
    pub css_mm: Option<f64>,
    /// Eccentric speed, rpm.
    pub speed_rpm: Option<f64>,
    /// Feed rate, t/h.
    pub feed_tph: Option<f64>,
    /// Sieves of the `psd` output and of `feedPsd`, mm.
    pub sieves_mm: Vec<f64>,
    /// Cumulative passing of the feed at the sieves (all zeros: the scene's feed).
    #[serde(default)]
    pub feed_psd: Vec<f64>,
    /// Scene file as given (absolute or relative to the resources folder).
    pub scene: String,
    /// Seed (0: the scene's).
    pub seed: u64,
    /// Fidelity preset of the scene (empty: the scene's fidelity).
    #[serde(default)]
    pub fidelity_preset: String,
    /// Cells per rock (0: the scene's).
    pub cells_per_rock: i32,
    /// Time-step safety (0: the scene's).
    pub time_step_safety: f64,
    /// Bond law name (empty: the scene's).
    pub bond_law: String,
    /// Backend name.
    pub backend: String,
    /// `dem` or `surrogate`.
    #[serde(default = "dem")]
    pub fidelity: String,
    /// Calibration file of the surrogate (empty: the scene's, `NAME.calibration.json`).
    #[serde(default)]
    pub calibration: String,
}

/// The default fidelity.
fn dem() -> String {
    "dem".into()
}

/// The fidelities `fidelity` takes.
pub const FIDELITIES: [&str; 2] = ["dem", "surrogate"];

impl Settings {
    /// The start values of modelDescription.xml.
    pub fn start() -> Self {
        let f = |n: &str| var::float_start(n).first().copied();
        Settings {
            css_mm: None,
            speed_rpm: None,
            feed_tph: None,
            sieves_mm: var::float_start("sieveSizes").to_vec(),
            feed_psd: var::float_start("feedPsd").to_vec(),
            scene: var::string_start("scene").to_string(),
            seed: 0,
            fidelity_preset: var::string_start("fidelityPreset").to_string(),
            cells_per_rock: 0,
            time_step_safety: f("timeStepSafety").unwrap_or(0.0),
            bond_law: var::string_start("bondLaw").to_string(),
            backend: var::string_start("backend").to_string(),
            fidelity: var::string_start("fidelity").to_string(),
            calibration: var::string_start("calibration").to_string(),
        }
    }
}
