//! The stability atlas: where each method fails. A matrix of runs at the edges (time steps up
//! to four times the critical one for every bond law and three resolutions, violent impacts, cells
//! too coarse for their softening law, the CSS at the ends of the mantle's travel, a choked
//! feed), each ending as
//!
//! - **finished**: ran to its end with the energy ledger closed within [`ENERGY_BOUND`] of the
//!   energy brought in, no mass lost, every output finite;
//! - **stopped**: the program refused or stopped it and said why (the energy guard, a
//!   non-finite state, a setting outside its range), the message kept;
//! - **wrong**: it ran to its end but the energy error is above the bound, mass changed or an
//!   output is not finite: the failure the program did not catch;
//! - **panicked**: a panic, caught here so that the atlas can say so (none is expected).
//!
//! A safety above 1 is refused by the engine; each such case is run once as a user gets it
//! (refused) and once in group [`GUARD`] past the refusal, which maps what the runtime
//! energy guard alone would catch.
//!
//! The energy error's order of convergence in the time step is fitted per law and resolution
//! over the finished runs at safety ≤ 0.5, where the error is the integration's own.

use super::impact::{run_impact, run_impact_on, ImpactOptions};
use crate::crusher::BackendChoice;
use crate::crusher::{Crusher, Scene};
use serde::Serialize;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

/// The largest energy error (|in − out| / energy in) a finished run may have: five times the
/// 0.78 % of the violent fragmentation bench at the default safety (VALIDATION.md,
/// "Approximations, named"), so that the default settings pass with room and a step that has
/// lost the integration's accuracy does not.
pub const ENERGY_BOUND: f64 = 0.05;

/// The largest difference between the device's kinetic energy after an impact and the CPU
/// engine's, over the energy in, for the device to count as right: twenty times the
/// 3.4e-5 seen at the origin (50 cells, 5 m/s), where the two differ only by f32 against
/// f64 arithmetic.
pub const DEVICE_BOUND: f64 = 0.01;

/// The group of the cases past the refusal: a safety above 1 run with the engine's
/// `allow_unstable_dt` (no scene, flag or FMU parameter reaches it), to map what the runtime
/// energy guard alone catches.
pub const GUARD: &str = "guard";

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Ran to its end, energy within the bound, mass kept, outputs finite.
    Finished,
    /// Refused or stopped by a check, with its message.
    Stopped,
    /// Ran to its end with an energy error above the bound, changed mass or a non-finite
    /// output.
    Wrong,
    /// Panicked (caught by the atlas).
    Panicked,
}

/// One case of the atlas.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Which part of the matrix: "time step", [`GUARD`], "impact", "f32", "snap-back", "CSS",
    /// "feed".
    pub group: &'static str,
    /// The case in words.
    pub name: String,
    /// Bond law.
    pub law: String,
    /// Cells per rock.
    pub cells: usize,
    /// Time step as a fraction of the critical estimate.
    pub safety: f64,
    /// Impact speed, m/s (0 for the crusher cases).
    pub speed_m_s: f64,
    /// How it ended.
    pub outcome: Outcome,
    /// The check's message (stopped), or what was wrong.
    pub message: Option<String>,
    /// |energy in − energy out| / energy in, where the case keeps a ledger.
    pub energy_error_rel: Option<f64>,
    /// Time step, s, where known.
    pub dt_s: Option<f64>,
    /// Bond nodes that failed as brittle because their cell was too coarse.
    pub coarse_nodes: usize,
    /// |mass change| (impact) or the mass balance's error (crusher), kg.
    pub mass_error_kg: f64,
    /// Wall seconds.
    pub wall_s: f64,
}

/// The energy error's order of convergence for one law and resolution.
#[derive(Clone, Debug, Serialize)]
pub struct Order {
    /// Bond law.
    pub law: String,
    /// Cells per rock.
    pub cells: usize,
    /// Least-squares slope of ln(energy error) against ln(safety): the order p of
    /// error ∝ dt^p; `None` with fewer than two finished runs with a positive error.
    pub order: Option<f64>,
    /// The runs it rests on.
    pub points: usize,
}

/// What the atlas runs.
#[derive(Clone, Debug)]
pub struct AtlasOptions {
    /// Bond laws of the time-step matrix.
    pub laws: Vec<String>,
    /// Cells per rock of the time-step matrix.
    pub cells: Vec<usize>,
    /// Time-step safety fractions of the matrix.
    pub safeties: Vec<f64>,
    /// Impact speed of the time-step matrix, m/s.
    pub matrix_speed: f64,
    /// Impact speeds of the impact cases, m/s.
    pub speeds: Vec<f64>,
    /// Run the snap-back and the crusher cases too.
    pub machine_cases: bool,
    /// Distances from the origin, m, at which the device's impact is compared with the CPU's.
    pub origins: Vec<f64>,
    /// Seed of every rock.
    pub seed: u64,
}

impl AtlasOptions {
    /// The whole matrix: every law, 50, 200 and 800 cells, safety 0.1 to 4, impacts at 5, 20
    /// and 50 m/s, and the machine's cases.
    pub fn full() -> Self {
        AtlasOptions {
            laws: crate::dem::bondlaw::LAWS
                .iter()
                .map(|l| l.name.to_string())
                .collect(),
            cells: vec![50, 200, 800],
            safeties: vec![0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0],
            matrix_speed: 20.0,
            speeds: vec![5.0, 20.0, 50.0],
            machine_cases: true,
            origins: vec![0.0, 1e3, 1e4, 1e5],
            seed: 1,
        }
    }
}

/// The atlas: every case and the fitted orders.
#[derive(Clone, Debug, Serialize)]
pub struct Atlas {
    /// The energy bound of a finished case.
    pub energy_bound: f64,
    /// Every case, in the order run.
    pub cases: Vec<Case>,
    /// The energy error's order in the time step, per law and resolution.
    pub orders: Vec<Order>,
}

/// A panic's message.
fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic without a message".into())
}

impl Case {
    /// A case that has not ended yet (finished until a check says otherwise).
    fn new(
        group: &'static str,
        name: String,
        law: &str,
        cells: usize,
        safety: f64,
        speed: f64,
    ) -> Self {
        Case {
            group,
            name,
            law: law.to_string(),
            cells,
            safety,
            speed_m_s: speed,
            outcome: Outcome::Finished,
            message: None,
            energy_error_rel: None,
            dt_s: None,
            coarse_nodes: 0,
            mass_error_kg: 0.0,
            wall_s: 0.0,
        }
    }

    /// End the case as `outcome`, saying why.
    fn end(&mut self, outcome: Outcome, why: String) {
        self.outcome = outcome;
        self.message = Some(why);
    }

    /// What a run caught by `catch_unwind` gave, or none after ending the case as panicked
    /// or stopped with the message.
    fn outcome_of<T>(&mut self, run: std::thread::Result<Result<T, String>>) -> Option<T> {
        match run {
            Err(p) => {
                self.end(Outcome::Panicked, panic_text(p));
                None
            }
            Ok(Err(m)) => {
                self.end(Outcome::Stopped, m);
                None
            }
            Ok(Ok(v)) => Some(v),
        }
    }
}

/// One impact: a `cells`-cell granite rock of `size_m` onto a plate at `speed` m/s.
/// Group [`GUARD`] runs it with the engine's `allow_unstable_dt`, past the refusal of a
/// safety above 1.
fn impact_case(
    group: &'static str,
    law: &str,
    cells: usize,
    safety: f64,
    speed: f64,
    size_m: f64,
    seed: u64,
) -> Case {
    let o = ImpactOptions {
        cells,
        speed,
        seed,
        law: law.to_string(),
        size: size_m,
        safety,
        probe_guard: group == GUARD,
        ..ImpactOptions::default()
    };
    let name = format!("{law}, {cells} cells, safety {safety}, {speed} m/s, {size_m} m rock");
    let mut case = Case::new(group, name, law, cells, safety, speed);
    let start = Instant::now();
    let run = catch_unwind(AssertUnwindSafe(|| run_impact(&o)));
    case.wall_s = start.elapsed().as_secs_f64();
    let Some(r) = case.outcome_of(run) else {
        return case;
    };
    case.energy_error_rel = Some(r.energy_error_rel);
    case.dt_s = Some(r.dt_s);
    case.coarse_nodes = r.coarse_nodes;
    case.mass_error_kg = r.mass_change_kg;
    let finite = [r.kinetic_out_j, r.elastic_j, r.energy_error_rel, r.dt_s]
        .iter()
        .all(|x| x.is_finite());
    if !finite {
        case.end(Outcome::Wrong, "an output is not finite".into());
    } else if r.mass_change_kg > 1e-12 * r.volume_m3 * o.material.density {
        case.end(
            Outcome::Wrong,
            format!("mass changed by {:.3e} kg", r.mass_change_kg),
        );
    } else if r.energy_error_rel > ENERGY_BOUND {
        case.end(
            Outcome::Wrong,
            format!(
                "energy error {:.1} % above the bound {:.0} %",
                100.0 * r.energy_error_rel,
                100.0 * ENERGY_BOUND
            ),
        );
    }
    case
}

/// A 50-cell rock's impact at 5 m/s, `origin` m from the origin, on the device and on the
/// CPU: the device's kinetic energy after it against the CPU's.
fn device_case(origin: f64, seed: u64) -> Case {
    let o = ImpactOptions {
        cells: 50,
        speed: 5.0,
        seed,
        origin_m: origin,
        ..ImpactOptions::default()
    };
    let name = format!("device against CPU, 50 cells at 5 m/s, {origin} m from the origin");
    let mut case = Case::new("f32", name, &o.law, o.cells, o.safety, o.speed);
    let start = Instant::now();
    let runs = catch_unwind(AssertUnwindSafe(|| -> Result<_, String> {
        let cpu = run_impact(&o).map_err(|m| format!("the CPU run: {m}"))?;
        let device =
            run_impact_on(&o, BackendChoice::Gpu).map_err(|m| format!("the device run: {m}"))?;
        Ok((cpu, device))
    }));
    case.wall_s = start.elapsed().as_secs_f64();
    let Some((cpu, device)) = case.outcome_of(runs) else {
        return case;
    };
    if device["backend"] != "gpu" {
        let why = device["backend_note"].as_str().unwrap_or("none opened");
        case.end(Outcome::Stopped, format!("no device: {why}"));
        return case;
    }
    case.dt_s = Some(cpu.dt_s);
    let out = device["kinetic_out_j"].as_f64().unwrap_or(f64::NAN);
    let diff = (out - cpu.kinetic_out_j).abs() / cpu.kinetic_in_j.max(f64::MIN_POSITIVE);
    case.energy_error_rel = Some(diff);
    if !diff.is_finite() {
        case.end(
            Outcome::Wrong,
            "the device's kinetic energy is not finite".into(),
        );
    } else if diff > DEVICE_BOUND {
        case.end(
            Outcome::Wrong,
            format!(
                "the device's kinetic energy after the impact differs from the CPU's by {:.2} % \
             of the energy in (bound {:.0} %)",
                100.0 * diff,
                100.0 * DEVICE_BOUND
            ),
        );
    } else {
        case.message = Some(format!(
            "kinetic energy after the impact within {:.1e} of the energy in of the CPU's",
            diff
        ));
    }
    case
}

/// `scene` (the lab crusher or a variant) for `time` s after `setup` (which may refuse, with
/// its message): its mass balance and outputs checked as an impact's energy is.
fn crusher_case(
    group: &'static str,
    name: &str,
    scene: Scene,
    time: f64,
    setup: impl FnOnce(&mut Crusher) -> Result<(), String>,
) -> Case {
    let f = &scene.fidelity;
    let mut case = Case::new(
        group,
        name.to_string(),
        &f.law,
        f.cells_per_rock,
        f.time_step_safety,
        0.0,
    );
    let start = Instant::now();
    let run = catch_unwind(AssertUnwindSafe(|| -> Result<Crusher, String> {
        let mut c = Crusher::new(scene)?;
        setup(&mut c)?;
        c.advance_to(time)?;
        Ok(c)
    }));
    case.wall_s = start.elapsed().as_secs_f64();
    let Some(c) = case.outcome_of(run) else {
        return case;
    };
    let s = c.summary(case.wall_s);
    case.dt_s = Some(s.dt_s);
    case.mass_error_kg = s.mass_balance_error_kg.abs();
    let finite = [s.power_kw, s.pressure_mpa, s.throughput_tph, s.p80_mm]
        .iter()
        .all(|x| x.is_finite());
    if !finite {
        case.end(Outcome::Wrong, "an output is not finite".into());
    } else if case.mass_error_kg > 1e-12 || s.lost_kg > 0.0 {
        case.end(
            Outcome::Wrong,
            format!(
                "mass balance error {:.3e} kg, lost {:.3e} kg",
                s.mass_balance_error_kg, s.lost_kg
            ),
        );
    } else if s.choked {
        case.message = Some(format!(
            "finished; the feed choked and the run says so (fed {:.4} kg of the {:.4} kg owed, \
             the rest waits)",
            s.fed_kg,
            s.feed_tph / 3.6 * s.sim_s
        ));
    }
    case
}

/// The crusher's cases: the CSS at both ends of the mantle's travel and just beyond, and a
/// feed the hopper cannot take.
fn machine_cases(cases: &mut Vec<Case>) {
    let lab = Crusher::new(Scene::lab()).map(|c| c.machine.css_range());
    let Ok((lo, hi)) = lab else {
        return;
    };
    let (lo, hi) = (lo * 1e3, hi * 1e3);
    for (name, css) in [
        (
            format!("CSS {lo:.3} mm, the smallest the travel reaches"),
            lo,
        ),
        (format!("CSS {hi:.3} mm, the largest"), hi),
        (
            format!("CSS {:.3} mm, below the travel", 0.9 * lo),
            0.9 * lo,
        ),
        (
            format!("CSS {:.3} mm, above the travel", 1.1 * hi),
            1.1 * hi,
        ),
    ] {
        cases.push(crusher_case("CSS", &name, Scene::lab(), 0.2, |c| {
            c.set_css_mm(css)
        }));
    }
    // 20 t/h released through a spot one rock wide: each rock waits for the last to fall
    // clear, longer than a choke time of 10 ms.
    let mut choke = Scene::lab();
    choke.feed.rate_tph = 20.0;
    choke.feed.release_r_mm = [0.0, 2.0];
    choke.feed.choke_wait_s = 0.01;
    cases.push(crusher_case(
        "feed",
        "20 t/h through a release spot one rock wide (choked)",
        choke,
        0.2,
        |_| Ok(()),
    ));
}

/// Least-squares slope of ln(y) against ln(x) over the pairs with both positive.
fn log_slope(pts: &[(f64, f64)]) -> Option<(f64, usize)> {
    let p: Vec<(f64, f64)> = pts
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = p.len();
    if n < 2 {
        return None;
    }
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n as f64;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n as f64;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    Some((sxy / sxx, n))
}

/// Run the atlas.
pub fn run_atlas(o: &AtlasOptions) -> Atlas {
    let mut cases = Vec::new();
    let mut orders = Vec::new();
    for law in &o.laws {
        for &cells in &o.cells {
            let from = cases.len();
            for &safety in &o.safeties {
                let groups: &[&'static str] = if safety > 1.0 {
                    &["time step", GUARD]
                } else {
                    &["time step"]
                };
                for g in groups {
                    cases.push(impact_case(
                        g,
                        law,
                        cells,
                        safety,
                        o.matrix_speed,
                        0.1,
                        o.seed,
                    ));
                }
            }
            let pts: Vec<(f64, f64)> = cases[from..]
                .iter()
                .filter(|c| c.group == "time step")
                .filter(|c| c.outcome == Outcome::Finished && c.safety <= 0.5)
                .filter_map(|c| c.energy_error_rel.map(|e| (c.safety, e)))
                .collect();
            let fit = log_slope(&pts);
            orders.push(Order {
                law: law.clone(),
                cells,
                order: fit.map(|f| f.0),
                points: fit.map_or(pts.len(), |f| f.1),
            });
        }
    }
    let law = "linear-softening";
    for &v in &o.speeds {
        cases.push(impact_case("impact", law, 200, 0.5, v, 0.1, o.seed));
    }
    for &d in &o.origins {
        cases.push(device_case(d, o.seed));
    }
    if o.machine_cases {
        // A 2 m rock of 20 cells: cells of about 0.7 m, far coarser than the softening
        // laws' 2 G_c k_n / σ² (a few cm for granite), so their nodes fail as brittle ones.
        for law in ["linear-softening", "sda-exponential"] {
            cases.push(impact_case("snap-back", law, 20, 0.5, 5.0, 2.0, o.seed));
        }
        machine_cases(&mut cases);
    }
    Atlas {
        energy_bound: ENERGY_BOUND,
        cases,
        orders,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_of_a_power_law_is_its_order() {
        let pts: Vec<(f64, f64)> = [0.1, 0.25, 0.5].iter().map(|x| (*x, 3.0 * x * x)).collect();
        let (p, n) = log_slope(&pts).unwrap();
        assert!((p - 2.0).abs() < 1e-12 && n == 3);
        assert!(log_slope(&[(0.1, 1.0)]).is_none());
        assert!(log_slope(&[(0.1, 0.0), (0.2, 1.0)]).is_none());
    }
}
