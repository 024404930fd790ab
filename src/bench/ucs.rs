//! Uniaxial compression: a core of diameter D and length 2D between platens. UCS is the peak
//! force over the cross-section; the Young's modulus is the least-squares slope of stress
//! against platen strain between 10% and 50% of the peak (platen contact compliance included,
//! as in a lab test without strain gauges).

use super::platens::{squeeze, PlatenOptions};
use crate::rock::HullSpec;
use nalgebra::UnitQuaternion;
use serde::Serialize;
use std::path::Path;

/// Core diameter, m.
pub const DIAMETER: f64 = 0.02;
/// Core length, m.
pub const LENGTH: f64 = 0.04;

/// What the UCS bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct UcsReport {
    /// Cells in the core.
    pub cells: usize,
    /// Bond law.
    pub law: String,
    /// Peak stress, Pa.
    pub ucs_pa: f64,
    /// Apparent Young's modulus from the platen curve, Pa.
    pub youngs_modulus_pa: f64,
    /// Peak platen force, N.
    pub peak_force_n: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// Run the UCS bench; writes the force–approach curve to `csv` if given.
pub fn run_ucs(o: &PlatenOptions, csv: Option<&Path>) -> Result<UcsReport, String> {
    let spec = HullSpec::Cylinder {
        diameter: DIAMETER,
        length: LENGTH,
        segments: 24,
    };
    let r = squeeze(&spec, UnitQuaternion::identity(), o)?;
    if let Some(p) = csv {
        crate::io::csv::write_csv(p, &["time_s", "approach_m", "force_n"], &r.curve)?;
    }
    let area = std::f64::consts::PI * DIAMETER * DIAMETER / 4.0;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for c in &r.curve {
        if c[1] <= r.approach_at_peak && c[2] >= 0.1 * r.peak_force && c[2] <= 0.5 * r.peak_force {
            let eps = c[1] / r.height;
            sxx += eps * eps;
            sxy += eps * c[2] / area;
        }
    }
    Ok(UcsReport {
        cells: r.cells,
        law: r.law,
        ucs_pa: r.peak_force / area,
        youngs_modulus_pa: if sxx > 0.0 { sxy / sxx } else { f64::NAN },
        peak_force_n: r.peak_force,
        steps: r.steps,
        dt_s: r.dt,
        wall_s: r.wall_s,
    })
}
