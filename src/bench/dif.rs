//! Dynamic increase factor: the tension bench at a series of strain rates, each peak divided by
//! the peak at the slowest rate. With the `viscoplastic` law the peak rises with rate through
//! the crack viscosity (eqs 24–26); rate-independent laws give a factor near 1 (only inertia).

use super::tension::{run_tension, TensionOptions};
use serde::Serialize;
use std::path::Path;

/// One rate of the series.
#[derive(Clone, Debug, Serialize)]
pub struct DifPoint {
    /// Strain rate, 1/s.
    pub rate_per_s: f64,
    /// Peak nominal stress, Pa.
    pub peak_stress_pa: f64,
    /// Peak over the slowest rate's peak.
    pub dif: f64,
    /// Energy dissipated by the bonds per cross-section, J/m² (rises with rate where the
    /// material has a fracture viscosity s_d*).
    pub fracture_energy_j_per_m2: f64,
}

/// The series.
#[derive(Clone, Debug, Serialize)]
pub struct DifReport {
    /// Bond law.
    pub law: String,
    /// Cells in the specimen.
    pub cells: usize,
    /// One point per rate, slowest first.
    pub points: Vec<DifPoint>,
    /// Wall-clock seconds of all runs.
    pub wall_s: f64,
}

/// Run the tension bench at every rate in `rates` (1/s); writes rate, peak, DIF and the
/// dissipated energy per cross-section to `csv`.
pub fn run_dif(
    base: &TensionOptions,
    rates: &[f64],
    csv: Option<&Path>,
) -> Result<DifReport, String> {
    if rates.is_empty() {
        return Err("give at least one strain rate".into());
    }
    let mut sorted = rates.to_vec();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let mut points = Vec::new();
    let mut wall = 0.0;
    let mut cells = 0;
    for &rate in &sorted {
        let r = run_tension(&TensionOptions {
            rate,
            csv: None,
            ..base.clone()
        })?;
        wall += r.wall_s;
        cells = r.cells;
        points.push(DifPoint {
            rate_per_s: rate,
            peak_stress_pa: r.peak_stress_pa,
            dif: 0.0,
            fracture_energy_j_per_m2: r.fracture_energy_j_per_m2,
        });
    }
    let reference = points[0].peak_stress_pa;
    for p in &mut points {
        p.dif = p.peak_stress_pa / reference;
    }
    if let Some(path) = csv {
        let rows: Vec<Vec<f64>> = points
            .iter()
            .map(|p| {
                vec![
                    p.rate_per_s,
                    p.peak_stress_pa,
                    p.dif,
                    p.fracture_energy_j_per_m2,
                ]
            })
            .collect();
        crate::io::csv::write_csv(
            path,
            &[
                "rate_per_s",
                "peak_stress_pa",
                "dif",
                "fracture_energy_j_per_m2",
            ],
            &rows,
        )?;
    }
    Ok(DifReport {
        law: base.law.clone(),
        cells,
        points,
        wall_s: wall,
    })
}
