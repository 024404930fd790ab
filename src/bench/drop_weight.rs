//! JK drop-weight test (eqs 27–28): the breakage index t10 (% of the product passing one tenth
//! of the parent size) against the specific energy Ecs (kWh/t), fitted to
//! t10 = A (1 − exp(−b Ecs)).
//!
//! Approximations, named:
//! - The energy is delivered as the rock's own kinetic energy against a rigid anvil (the impact
//!   bench at v = √(2 Ecs), Ecs in J/kg), as in single-particle impact testers, not by a falling
//!   weight that also confines the fragments.
//! - t10 itself needs cells far below a tenth of the parent size (thousands per rock). The
//!   bench measures t4 (% passing a quarter of the parent size, which a few hundred cells
//!   resolve) and reads t10 off the JK tn family of the data sheet (t10 = 10, 30, 50 ↔
//!   t4 = 23.3, 61.6, 82.9), linear between the tabulated points and through the origin.

use super::impact::{run_impact_with_fragments, ImpactOptions};
use serde::Serialize;

/// J/kg in one kWh/t.
pub const J_PER_KG_PER_KWH_T: f64 = 3600.0;

/// One energy level.
#[derive(Clone, Debug, Serialize)]
pub struct DropPoint {
    /// Specific energy, kWh/t.
    pub ecs_kwh_t: f64,
    /// Breakage index t10, % (from t4 through the tn family).
    pub t10: f64,
    /// % passing a quarter of the parent size (measured).
    pub t4: f64,
    /// % passing half the parent size (measured).
    pub t2: f64,
    /// Fragments at the end.
    pub fragments: usize,
}

/// The test and its fit.
#[derive(Clone, Debug, Serialize)]
pub struct DropWeightReport {
    /// Cells per rock.
    pub cells: usize,
    /// Bond law.
    pub law: String,
    /// One point per energy, lowest first.
    pub points: Vec<DropPoint>,
    /// Fitted A, %.
    #[serde(rename = "A")]
    pub a: f64,
    /// Fitted b, t/kWh.
    pub b: f64,
    /// A × b.
    pub a_times_b: f64,
    /// Wall-clock seconds of all runs.
    pub wall_s: f64,
}

/// t10 from t4 by the JK tn family (data sheet), linear between the tabulated points.
pub fn t10_from_t4(t4: f64) -> f64 {
    const T4: [f64; 4] = [0.0, 23.3, 61.6, 82.9];
    const T10: [f64; 4] = [0.0, 10.0, 30.0, 50.0];
    let t4 = t4.clamp(0.0, 100.0);
    for k in 1..T4.len() {
        if t4 <= T4[k] || k == T4.len() - 1 {
            let f = (t4 - T4[k - 1]) / (T4[k] - T4[k - 1]);
            return (T10[k - 1] + f * (T10[k] - T10[k - 1])).min(100.0);
        }
    }
    0.0
}

/// Least-squares fit of t10 = A (1 − e^{−b E}): for each b on a log grid A is linear, and the
/// best pair wins (then refined on a finer grid around it).
pub fn fit_a_b(points: &[(f64, f64)]) -> (f64, f64) {
    let best_for = |b: f64| {
        let (mut sff, mut stf) = (0.0, 0.0);
        for &(e, t) in points {
            let f = 1.0 - (-b * e).exp();
            sff += f * f;
            stf += t * f;
        }
        let a = if sff > 0.0 { stf / sff } else { 0.0 };
        let sse: f64 = points
            .iter()
            .map(|&(e, t)| (t - a * (1.0 - (-b * e).exp())).powi(2))
            .sum();
        (sse, a)
    };
    let mut best = (f64::INFINITY, 0.0, 1.0);
    let mut lo: f64 = 1e-3;
    let mut hi: f64 = 1e2;
    for _ in 0..3 {
        for k in 0..=400 {
            let b = lo * (hi / lo).powf(k as f64 / 400.0);
            let (sse, a) = best_for(b);
            if sse < best.0 {
                best = (sse, a, b);
            }
        }
        lo = best.2 / 1.2;
        hi = best.2 * 1.2;
    }
    (best.1, best.2)
}

/// Run the test at the energies `ecs` (kWh/t) with the impact settings `base` (its speed is
/// replaced).
pub fn run_drop_weight(base: &ImpactOptions, ecs: &[f64]) -> Result<DropWeightReport, String> {
    if ecs.is_empty() || ecs.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
        return Err("drop-weight energies must be positive kWh/t values".into());
    }
    let mut energies = ecs.to_vec();
    energies.sort_by(|a, b| a.total_cmp(b));
    let mut points = Vec::new();
    let mut wall = 0.0;
    let mut cells = 0;
    let mut law = base.law.clone();
    for &e in &energies {
        let speed = (2.0 * e * J_PER_KG_PER_KWH_T).sqrt();
        let (r, frags, d0) = run_impact_with_fragments(&ImpactOptions {
            speed,
            out: None,
            ..base.clone()
        })?;
        wall += r.wall_s;
        cells = r.cells;
        law = r.law.clone();
        let total: f64 = frags.iter().map(|f| f.mass).sum();
        let passing = |x: f64| {
            100.0
                * frags
                    .iter()
                    .filter(|f| f.sieve_size < x)
                    .map(|f| f.mass)
                    .sum::<f64>()
                / total
        };
        let t4 = passing(d0 / 4.0);
        points.push(DropPoint {
            ecs_kwh_t: e,
            t10: t10_from_t4(t4),
            t4,
            t2: passing(d0 / 2.0),
            fragments: frags.len(),
        });
    }
    let data: Vec<(f64, f64)> = points.iter().map(|p| (p.ecs_kwh_t, p.t10)).collect();
    let (a, b) = fit_a_b(&data);
    Ok(DropWeightReport {
        cells,
        law,
        points,
        a,
        b,
        a_times_b: a * b,
        wall_s: wall,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tn_family_and_fit_recover_known_values() {
        assert!((t10_from_t4(61.6) - 30.0).abs() < 1e-12);
        assert!((t10_from_t4(23.3 / 2.0) - 5.0).abs() < 1e-12);
        // Points drawn from A = 60, b = 0.8 come back.
        let pts: Vec<(f64, f64)> = [0.1, 0.25, 0.5, 1.0, 2.5]
            .iter()
            .map(|&e| (e, 60.0 * (1.0 - (-0.8f64 * e).exp())))
            .collect();
        let (a, b) = fit_a_b(&pts);
        assert!(
            (a - 60.0).abs() < 0.1 && (b - 0.8).abs() < 0.005,
            "A {a} b {b}"
        );
    }
}
