//! Speed against accuracy: each run's responses as relative differences from a reference run,
//! with error bars from both runs' standard errors, and the Pareto front of error against cost.
//! The sweep's chart ([`super::sweep_chart`]) draws them; the functions here are its arithmetic.

use super::report::Summary;

/// A response of a run with its standard error, in the summary's unit.
pub type Response = fn(&Summary) -> (f64, Option<f64>);

/// The responses compared: name, unit, and how to read them from a summary.
pub const RESPONSES: [(&str, &str, Response); 5] = [
    ("power draw", "kW", |r| (r.power_kw, r.power_kw_se)),
    ("hydrostatic pressure", "MPa", |r| {
        (r.pressure_mpa, r.pressure_mpa_se)
    }),
    ("crushing force", "kN", |r| {
        (r.crushing_force_kn, r.crushing_force_kn_se)
    }),
    ("throughput", "t/h", |r| {
        (r.throughput_tph, r.throughput_tph_se)
    }),
    ("P80", "mm", |r| (r.p80_mm, r.p80_mm_se)),
];

/// A relative difference from the reference, with its standard error (both fractions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Difference {
    /// (x − x_ref) / x_ref.
    pub rel: f64,
    /// √(se² + se_ref²) / |x_ref|: the two runs independent, to first order in the errors;
    /// `None` where either run has no error.
    pub se: Option<f64>,
}

/// `x` relative to `reference` (value and standard error each); `None` where the reference's
/// value is zero or either value is not finite, so that there is nothing to divide by.
pub fn relative(x: (f64, Option<f64>), reference: (f64, Option<f64>)) -> Option<Difference> {
    let (v, e) = x;
    let (r, er) = reference;
    if r == 0.0 || !r.is_finite() || !v.is_finite() {
        return None;
    }
    Some(Difference {
        rel: (v - r) / r,
        se: e.zip(er).map(|(a, b)| a.hypot(b) / r.abs()),
    })
}

/// The sweep's finest run, the default reference: the most cells per rock, then the material
/// scale nearest 1 (real rock; compared in log), then the smallest time step.
pub fn finest(runs: &[Summary]) -> Option<&Summary> {
    let softening = |r: &Summary| r.material_scale.ln().abs();
    let dem = |r: &&Summary| r.law != crate::surrogate::summary::SURROGATE;
    runs.iter().filter(dem).min_by(|a, b| {
        b.cells_per_rock
            .cmp(&a.cells_per_rock)
            .then(softening(a).total_cmp(&softening(b)))
            .then(a.dt_s.total_cmp(&b.dt_s))
    })
}

/// Which of `points` (cost, error) are on the Pareto front: no other point costs no more and
/// errs no more, and one of them less. A point with a value that is not finite is never on it.
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .map(|p| {
            ok(p)
                && !points
                    .iter()
                    .any(|q| ok(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
        })
        .collect()
}

/// What a chart's cost axis measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    /// Wall seconds per simulated second: what the run took on its machine, under whatever
    /// else the machine ran meanwhile.
    Wall,
    /// Cell-steps per simulated second: the engine's work, the same on any machine and under
    /// any load (the reduced-order crusher steps no cells and has none).
    Work,
}

impl Cost {
    /// `wall` or `work`; anything else is refused with the names.
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "wall" => Ok(Cost::Wall),
            "work" => Ok(Cost::Work),
            other => Err(format!("cost '{other}': use wall or work")),
        }
    }

    /// Run `r`'s cost; not finite or not positive where there is none to chart.
    pub fn of(self, r: &Summary) -> f64 {
        let wall = r.wall_s / r.sim_s.max(1e-12);
        match self {
            Cost::Wall => wall,
            Cost::Work => r.cell_steps_per_s * wall,
        }
    }

    /// The axis's label.
    pub fn axis(self) -> &'static str {
        match self {
            Cost::Wall => "wall s per simulated s",
            Cost::Work => "cell-steps per simulated s",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_relative_difference_carries_both_errors() {
        // 11 ± 0.3 against 10 ± 0.4: +10 %, error 0.5 / 10.
        let d = relative((11.0, Some(0.3)), (10.0, Some(0.4))).unwrap();
        assert!((d.rel - 0.1).abs() < 1e-15);
        assert!((d.se.unwrap() - 0.05).abs() < 1e-15);
        // A negative reference: the error stays positive.
        let d = relative((-9.0, Some(0.3)), (-10.0, Some(0.4))).unwrap();
        assert!((d.rel + 0.1).abs() < 1e-15 && d.se.unwrap() > 0.0);
        // No error on either side: no bar.
        assert_eq!(relative((11.0, None), (10.0, Some(0.4))).unwrap().se, None);
        // Nothing to divide by.
        assert!(relative((1.0, None), (0.0, None)).is_none());
        assert!(relative((f64::NAN, None), (1.0, None)).is_none());
    }

    /// A summary with the given fidelity and cost (the rest zeros).
    fn run(cells: usize, scale: f64, dt: f64) -> Summary {
        let mut v = serde_json::json!({
            "scene": "t", "power_kw": 0.0, "motor_power_kw": 0.0, "pressure_mpa": 0.0,
            "throughput_tph": 0.0, "p80_mm": 0.0, "psd": {"sieves_mm": [], "passing": []},
            "fed_kg": 0.0, "product_kg": 0.0, "holdup_kg": 0.0, "lost_kg": 0.0,
            "fines_kg": 0.0, "bypass_kg": 0.0, "mass_balance_error_kg": 0.0,
            "revolutions": 0, "revolutions_averaged": 0, "choked": false,
            "relief_events": 0, "sim_s": 1.0, "wall_s": 1.0, "cells_max": 0,
            "cell_steps_per_s": 0.0, "dt_s": 0.0, "css_mm": 0.0, "oss_mm": 0.0,
            "speed_rpm": 0.0, "feed_tph": 0.0, "law": "l", "cells_per_rock": 0,
            "material_scale": 1.0, "rocks_fed": 0, "product_particles": 0
        });
        v["cells_per_rock"] = cells.into();
        v["material_scale"] = scale.into();
        v["dt_s"] = dt.into();
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn the_finest_run_has_the_most_cells_then_the_realest_rock_then_the_smallest_step() {
        let runs = [
            run(8, 1.0, 1e-6),
            run(16, 0.001, 1e-6),
            run(16, 0.1, 2e-6),
            run(16, 0.1, 1e-6),
            run(16, 0.01, 1e-7),
        ];
        let f = finest(&runs).unwrap();
        assert_eq!(
            (f.cells_per_rock, f.material_scale, f.dt_s),
            (16, 0.1, 1e-6)
        );
        assert!(finest(&[]).is_none());
    }

    #[test]
    fn the_pareto_front_keeps_the_points_nothing_beats() {
        // (cost, error): (1, 5) and (4, 1) and (9, 0) are on it; (5, 3) is beaten by (4, 1),
        // (2, 5) by (1, 5), and the point without a cost is never on it.
        let pts = [
            (1.0, 5.0),
            (4.0, 1.0),
            (5.0, 3.0),
            (9.0, 0.0),
            (2.0, 5.0),
            (f64::NAN, 0.0),
        ];
        assert_eq!(pareto(&pts), vec![true, true, false, true, false, false]);
        // Two equal points: neither beats the other.
        assert_eq!(pareto(&[(1.0, 1.0), (1.0, 1.0)]), vec![true, true]);
    }

    #[test]
    fn the_work_is_the_cell_steps_a_simulated_second_took() {
        // 2e5 cell-steps per wall second for 30 wall s over 3 simulated s: 2e6 per simulated s.
        let mut r = run(8, 1.0, 1e-6);
        (r.cell_steps_per_s, r.wall_s, r.sim_s) = (2e5, 30.0, 3.0);
        assert_eq!(Cost::Wall.of(&r), 10.0);
        assert_eq!(Cost::Work.of(&r), 2e6);
        assert_eq!(Cost::parse("work"), Ok(Cost::Work));
        assert!(Cost::parse("cpu").unwrap_err().contains("wall or work"));
    }
}
