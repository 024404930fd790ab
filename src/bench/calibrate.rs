//! Calibration: scale the bond strengths until the simulated Brazilian test gives the target
//! tensile strength (and, if asked, the UCS test the target compressive strength). Both bond
//! strengths are scaled together by target BTS / simulated BTS (the disc fails by a mix of
//! tension across the diameter and shear under the platens, so σ̄ alone barely moves it); a UCS
//! target then also moves the shear-to-tensile ratio by target UCS / simulated UCS over the
//! same BTS factor. The fixed-point rounds converge in a few steps for these near-proportional
//! responses; the BTS exponent is re-estimated each round from the last two (a secant step in
//! log space).

use super::brazilian::run_brazilian;
use super::platens::PlatenOptions;
use super::ucs::run_ucs;
use crate::dem::Material;
use serde::Serialize;

/// Relative tolerance on the targets.
pub const TOLERANCE: f64 = 0.02;
/// Most rounds before giving up with an error.
pub const MAX_ROUNDS: usize = 8;

/// One calibration round.
#[derive(Clone, Debug, Serialize)]
pub struct Round {
    /// Bond tensile strength tried, Pa.
    pub tensile_strength_pa: f64,
    /// Bond shear strength tried, Pa.
    pub shear_strength_pa: f64,
    /// Simulated BTS, Pa.
    pub bts_pa: f64,
    /// Simulated UCS, Pa (when a UCS target is given).
    pub ucs_pa: Option<f64>,
}

/// The outcome.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationReport {
    /// The calibrated material.
    pub material: Material,
    /// Every round, first to last.
    pub rounds: Vec<Round>,
    /// Final BTS, Pa.
    pub bts_pa: f64,
    /// Final UCS, Pa (when asked).
    pub ucs_pa: Option<f64>,
    /// UCS / BTS of the final material (when a UCS target is given).
    pub ucs_over_bts: Option<f64>,
}

/// Calibrate `o.material` to `target_bts` (Pa) and optionally `target_ucs` (Pa).
pub fn calibrate(
    o: &PlatenOptions,
    target_bts: f64,
    target_ucs: Option<f64>,
) -> Result<CalibrationReport, String> {
    if !(target_bts.is_finite() && target_bts > 0.0) {
        return Err(format!("target BTS must be positive, got {target_bts} Pa"));
    }
    if let Some(u) = target_ucs {
        if !(u.is_finite() && u > target_bts) {
            return Err(format!("target UCS must exceed the target BTS, got {u} Pa"));
        }
    }
    let mut m = o.material.clone();
    let mut rounds = Vec::new();
    for _ in 0..MAX_ROUNDS {
        let opts = PlatenOptions {
            material: m.clone(),
            ..o.clone()
        };
        let bts = run_brazilian(&opts, None)?.tensile_strength_pa;
        let ucs = match target_ucs {
            Some(_) => Some(run_ucs(&opts, None)?.ucs_pa),
            None => None,
        };
        rounds.push(Round {
            tensile_strength_pa: m.tensile_strength,
            shear_strength_pa: m.shear_strength,
            bts_pa: bts,
            ucs_pa: ucs,
        });
        let bts_ok = (bts - target_bts).abs() <= TOLERANCE * target_bts;
        let ucs_ok = match (ucs, target_ucs) {
            (Some(u), Some(t)) => (u - t).abs() <= TOLERANCE * t,
            _ => true,
        };
        if bts_ok && ucs_ok {
            return Ok(CalibrationReport {
                material: m,
                rounds,
                bts_pa: bts,
                ucs_pa: ucs,
                ucs_over_bts: ucs.map(|u| u / bts),
            });
        }
        if bts <= 0.0 {
            return Err("the simulated Brazilian test carried no load".into());
        }
        // BTS ∝ σ̄^p: p from the last two rounds (secant in log space), 1 to start.
        let p = match rounds.len() {
            n if n >= 2 => {
                let (a, b) = (&rounds[n - 2], &rounds[n - 1]);
                ((b.bts_pa / a.bts_pa).ln() / (b.tensile_strength_pa / a.tensile_strength_pa).ln())
                    .clamp(0.2, 2.0)
            }
            _ => 1.0,
        };
        let k = (target_bts / bts).powf(1.0 / p);
        m.tensile_strength *= k;
        m.shear_strength *= k;
        if let (Some(u), Some(t)) = (ucs, target_ucs) {
            if u <= 0.0 {
                return Err("the simulated UCS test carried no load".into());
            }
            m.shear_strength *= (t / u) / k;
        }
    }
    let trail: Vec<String> = rounds
        .iter()
        .map(|r| format!("σ̄ {:.3e} → BTS {:.3e}", r.tensile_strength_pa, r.bts_pa))
        .collect();
    Err(format!(
        "calibration did not reach the targets within {MAX_ROUNDS} rounds: {}",
        trail.join("; ")
    ))
}
