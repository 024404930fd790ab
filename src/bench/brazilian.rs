//! Brazilian (indirect tension) test: a disc of diameter D and thickness t loaded across a
//! diameter between platens; the tensile strength is 2F/(πDt) at the peak force F.

use super::platens::{squeeze, PlatenOptions};
use crate::rock::HullSpec;
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use std::path::Path;

/// Disc diameter, m.
pub const DIAMETER: f64 = 0.04;
/// Disc thickness, m.
pub const THICKNESS: f64 = 0.02;

/// What the Brazilian bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct BrazilianReport {
    /// Cells in the disc.
    pub cells: usize,
    /// Bond law.
    pub law: String,
    /// 2F/(πDt) at the peak, Pa.
    pub tensile_strength_pa: f64,
    /// Peak platen force, N.
    pub peak_force_n: f64,
    /// Disc diameter, m.
    pub diameter_m: f64,
    /// Disc thickness, m.
    pub thickness_m: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// Run the Brazilian bench; writes the force–approach curve to `csv` if given.
pub fn run_brazilian(o: &PlatenOptions, csv: Option<&Path>) -> Result<BrazilianReport, String> {
    let spec = HullSpec::Cylinder {
        diameter: DIAMETER,
        length: THICKNESS,
        segments: 32,
    };
    // The disc's axis along x, so the platens (along z) load it across a diameter.
    let turn = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::x())
        .unwrap_or_else(UnitQuaternion::identity);
    let r = squeeze(&spec, turn, o)?;
    if let Some(p) = csv {
        crate::io::csv::write_csv(p, &["time_s", "approach_m", "force_n"], &r.curve)?;
    }
    Ok(BrazilianReport {
        cells: r.cells,
        law: r.law,
        tensile_strength_pa: 2.0 * r.peak_force / (std::f64::consts::PI * DIAMETER * THICKNESS),
        peak_force_n: r.peak_force,
        diameter_m: DIAMETER,
        thickness_m: THICKNESS,
        steps: r.steps,
        dt_s: r.dt,
        wall_s: r.wall_s,
    })
}
