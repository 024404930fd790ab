//! `conecrusher sweep [SCENE.json] [flags]`: the fidelity trade-off. The scene is run once per
//! cells-per-rock count, softened-rock factor and time-step safety asked for, each exactly as
//! `conecrusher run`
//! would run it, and the machine's responses are tabulated and charted against what each run
//! cost.

use super::point_task::{points_done, print_plan, task_flags, How, PointTask};
use super::run_cmd::shared::*;
use super::run_cmd::{backend, material_scale, pm, scene_with_overrides, split_scene, window};
use super::{emit, flag, positive, Command, Flags};
use conecrusher::crusher::accuracy::Cost;
use conecrusher::crusher::report::Summary;
use conecrusher::crusher::report::Window;
use conecrusher::surrogate::calibration::scene_digest;
use std::path::{Path, PathBuf};

/// `sweep`'s flags: `run`'s that set the scene and its leg, with lists for the three fidelity
/// settings, no snapshots, and the flags that run its points as tasks (`--points`,
/// `--checkpoint`, `--plan`).
pub const SWEEP: Command = Command {
    name: "sweep",
    args: "[SCENE.json]",
    flags: &[
        flag("cells-per-rock", "N1,N2,.."),
        flag("material-scale", "S1,S2,.."),
        flag("time-step-safety", "F1,F2,.."),
        WHOLE_ROCKS,
        REFINE_INTO,
        MIN_FRAGMENT,
        TIME,
        CSS,
        SPEED,
        FEED,
        FEED_PSD,
        SEED,
        PRESET,
        OUT,
        BACKEND,
        AVERAGE_FROM,
        REFERENCE,
        SURROGATE,
        POINTS,
        CHECKPOINT,
        PLAN,
        JSON,
    ],
};

/// `--surrogate`: a calibration whose reduced-order crusher joins the sweep as a point.
const SURROGATE: super::Flag = flag("surrogate", "CALIBRATION.json");

/// `--reference`: the run the chart measures differences from.
const REFERENCE: super::Flag = flag("reference", "SUMMARY.json");

/// `sweep-chart`'s flags.
pub const CHART: Command = Command {
    name: "sweep-chart",
    args: "SWEEP.json [MORE.json ..]",
    flags: &[
        flag("out", "FILE.png"),
        REFERENCE,
        flag("cost", "wall|work"),
    ],
};

/// The chart's reference: the run of `--reference` (a `summary.json`) when given, otherwise
/// the sweep's finest run; with the words that name it.
struct Reference(Option<(Summary, String)>);

impl Reference {
    fn from_flags(f: &Flags) -> Result<Self, String> {
        let Some(path) = f.get::<String>("reference")? else {
            return Ok(Reference(None));
        };
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("cannot read {path}: {e}"))?;
        let s: Summary = serde_json::from_str(&text)
            .map_err(|e| format!("--reference {path} is not a run's summary.json: {e}"))?;
        let name = format!(
            "the run of {path} ({} cells per rock, s = {})",
            s.cells_per_rock, s.material_scale
        );
        Ok(Reference(Some((s, name))))
    }

    /// The reference summary and its name for `runs`.
    fn pick<'a>(&'a self, runs: &'a [Summary]) -> Option<(&'a Summary, String)> {
        match &self.0 {
            Some((s, name)) => Some((s, name.clone())),
            None => conecrusher::crusher::accuracy::finest(runs).map(|s| {
                let name = format!(
                    "the sweep's finest run ({} cells per rock, s = {})",
                    s.cells_per_rock, s.material_scale
                );
                (s, name)
            }),
        }
    }
}

/// Draw the chart of `runs` against `reference` to `path`.
fn draw_chart(
    runs: &[Summary],
    reference: &Reference,
    cost: Cost,
    path: &Path,
) -> Result<(), String> {
    let (r, name) = reference.pick(runs).ok_or("no runs to chart")?;
    conecrusher::crusher::sweep_chart::write_sweep_chart(runs, r, &name, cost, path)
}

/// Columns of `sweep.csv`, in the order of [`row`].
const COLUMNS: &[&str] = &[
    "cells_per_rock",
    "material_scale",
    "time_step_safety",
    "dt_s",
    "sim_s",
    "wall_s",
    "wall_s_per_sim_s",
    "cells_max",
    "cell_steps_per_s",
    "power_kw",
    "power_kw_se",
    "pressure_mpa",
    "pressure_mpa_se",
    "crushing_force_kn",
    "crushing_force_kn_se",
    "throughput_tph",
    "throughput_tph_se",
    "p80_mm",
    "p80_mm_se",
    "fines_fraction",
    "holdup_kg",
    "lost_kg",
    "mass_balance_error_kg",
    "revolutions_averaged",
    "holdup_rise_kg",
    "steady",
];

/// A standard error for the table: NaN, which the table writes as an empty field, without
/// one.
fn missing(se: Option<f64>) -> f64 {
    se.unwrap_or(f64::NAN)
}

/// One run's line of `sweep.csv`; a standard error without a value is an empty field.
fn row(s: &Summary) -> Vec<f64> {
    vec![
        s.cells_per_rock as f64,
        s.material_scale,
        s.time_step_safety,
        s.dt_s,
        s.sim_s,
        s.wall_s,
        Cost::Wall.of(s),
        s.cells_max as f64,
        s.cell_steps_per_s,
        s.power_kw,
        missing(s.power_kw_se),
        s.pressure_mpa,
        missing(s.pressure_mpa_se),
        s.crushing_force_kn,
        missing(s.crushing_force_kn_se),
        s.throughput_tph,
        missing(s.throughput_tph_se),
        s.p80_mm,
        missing(s.p80_mm_se),
        s.fines_share(),
        s.holdup_kg,
        s.lost_kg,
        s.mass_balance_error_kg,
        s.revolutions_averaged as f64,
        s.holdup_rise_kg,
        if s.steady { 1.0 } else { 0.0 },
    ]
}

/// A comma-separated list from flag `name`, each entry read by `read`; `None` without the flag.
fn list<T>(
    f: &Flags,
    name: &str,
    read: impl Fn(&str) -> Result<T, String>,
) -> Result<Option<Vec<T>>, String> {
    let Some(text) = f.get::<String>(name)? else {
        return Ok(None);
    };
    let v: Vec<T> = text
        .split(',')
        .map(|x| read(x.trim()))
        .collect::<Result<_, _>>()?;
    if v.is_empty() {
        return Err(format!("--{name} needs at least one value"));
    }
    Ok(Some(v))
}

/// One design point: cells per rock, material scale, time-step safety.
#[derive(Clone, Copy)]
struct Point {
    cells: usize,
    scale: f64,
    safety: f64,
}

impl Point {
    /// The point in words, for progress and errors.
    fn words(&self) -> String {
        format!(
            "{} cells per rock, material scale {}, time-step safety {}",
            self.cells, self.scale, self.safety
        )
    }

    /// Its folder inside the sweep's `out`; the safety is named only when the sweep was given
    /// a list of them.
    fn dir(&self, out: &Path, safety_listed: bool) -> PathBuf {
        let mut name = format!("cells-{}_scale-{}", self.cells, self.scale);
        if safety_listed {
            name += &format!("_safety-{}", self.safety);
        }
        out.join(name)
    }
}

/// Write the table, the JSON list and the chart of the runs so far.
fn write_all(out: &Path, runs: &[Summary], reference: &Reference) -> Result<(), String> {
    let rows: Vec<Vec<f64>> = runs.iter().map(row).collect();
    conecrusher::io::csv::write_csv(&out.join("sweep.csv"), COLUMNS, &rows)?;
    let text = serde_json::to_string_pretty(runs).map_err(|e| e.to_string())?;
    std::fs::write(out.join("sweep.json"), text + "\n")
        .map_err(|e| format!("cannot write sweep.json: {e}"))?;
    if let Err(e) = draw_chart(runs, reference, Cost::Wall, &out.join("sweep.png")) {
        eprintln!("warning: no sweep chart written: {e}");
    }
    Ok(())
}

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (scene_path, rest) = split_scene(args);
    let f = SWEEP.parse(rest)?;
    let json = f.has("json");
    let base = scene_with_overrides(scene_path.as_deref(), &f)?;
    let cells = list(&f, "cells-per-rock", |x| {
        x.parse::<usize>()
            .map_err(|_| format!("--cells-per-rock: cannot read '{x}'"))
    })?
    .unwrap_or_else(|| vec![base.fidelity.cells_per_rock]);
    let scales = list(&f, "material-scale", |x| {
        x.parse::<f64>()
            .map_err(|_| format!("--material-scale: cannot read '{x}'"))
            .and_then(material_scale)
    })?
    .unwrap_or_else(|| vec![base.fidelity.material_scale]);
    let safeties = list(&f, "time-step-safety", |x| {
        x.parse::<f64>()
            .map_err(|_| format!("--time-step-safety: cannot read '{x}'"))
    })?;
    let safety_listed = safeties.is_some();
    let safeties = safeties.unwrap_or_else(|| vec![base.fidelity.time_step_safety]);
    let time = positive("time", f.get::<f64>("time")?.unwrap_or(1.0))?;
    let out = PathBuf::from(
        f.get::<String>("out")?
            .unwrap_or_else(|| "out/sweep".into()),
    );
    let choice = backend(&f)?;
    let window = window(&f)?;
    let reference = Reference::from_flags(&f)?;
    // Every point's scene is checked before the first one runs, so a bad count fails at once
    // rather than hours into a sweep.
    let mut scenes = Vec::new();
    for &safety in &safeties {
        for &scale in &scales {
            for &cells in &cells {
                let p = Point {
                    cells,
                    scale,
                    safety,
                };
                let mut scene = base.clone();
                scene.fidelity.cells_per_rock = cells;
                scene.fidelity.material_scale = scale;
                scene.fidelity.time_step_safety = safety;
                scene.output.snapshot_interval_s = 0.0;
                scene
                    .validate()
                    .map_err(|e| format!("{}: {e}", p.words()))?;
                scenes.push((p, scene));
            }
        }
    }
    // A point's record: the scene's digest before the point's fidelity, the point and the leg.
    let digest = scene_digest(&base)?;
    let average_from_s = match window {
        Window::From(t) => Some(t),
        Window::LastHalf => None,
    };
    let tasks: Vec<PointTask> = scenes
        .iter()
        .map(|(p, _)| PointTask {
            dir: p.dir(&out, safety_listed),
            record: serde_json::json!({
                "scene_digest": digest,
                "cells_per_rock": p.cells,
                "material_scale": p.scale,
                "time_step_safety": p.safety,
                "time_s": time,
                "average_from_s": average_from_s,
            }),
        })
        .collect();
    if f.has("plan") {
        print_plan(SWEEP.name, args, &tasks, json, |r| {
            format!(
                "{} cells per rock, material scale {}, time-step safety {}",
                r["cells_per_rock"], r["material_scale"], r["time_step_safety"]
            )
        });
        return Ok(());
    }
    let (only, checkpoint_every_s) = task_flags(&f, tasks.len())?;
    // The calibration is read before the runs too: a bad file fails at once.
    let surrogate = match f.get::<String>("surrogate")? {
        Some(path) => {
            let cal = conecrusher::surrogate::calibration::Calibration::read(Path::new(&path))
                .map_err(|e| format!("--surrogate {e}"))?;
            Some((path, cal))
        }
        None => None,
    };
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let total = scenes.len();
    let mut runs: Vec<Summary> = Vec::new();
    for (k, ((p, scene), task)) in scenes.into_iter().zip(&tasks).enumerate() {
        if only.as_ref().is_some_and(|o| !o.contains(&(k + 1))) {
            continue;
        }
        eprintln!("sweep {}/{total}: {}", k + 1, p.words());
        let (summary, how) = task
            .run(scene, time, window, choice, checkpoint_every_s)
            .map_err(|e| format!("{}: {e}", p.words()))?;
        if how == How::AlreadyRun {
            eprintln!(
                "  already run in {}: its summary is taken",
                task.dir.display()
            );
        }
        runs.push(summary);
        // The table grows as the runs end, so a long sweep that is stopped keeps its points.
        if only.is_none() {
            write_all(&out, &runs, &reference)?;
        }
    }
    if let Some(only) = only {
        points_done(&out, &only, total);
        return Ok(());
    }
    if let Some((path, cal)) = surrogate {
        eprintln!("sweep: the surrogate of {path}");
        let mut scene = base.clone();
        scene.output.snapshot_interval_s = 0.0;
        let s = conecrusher::surrogate::summary::surrogate_summary(&cal, &scene, time, 0.01)?;
        runs.push(s);
        write_all(&out, &runs, &reference)?;
    }
    emit(json, &runs, || {
        say!(
            "{:>6} {:>9} {:>7} {:>10} {:>12} {:>18} {:>18} {:>18} {:>18} {:>14} {:>7}",
            "cells",
            "scale",
            "safety",
            "dt s",
            "wall s/sim s",
            "power kW",
            "MPa",
            "crushing kN",
            "t/h",
            "P80 mm",
            "steady"
        );
        for r in &runs {
            say!(
                "{:>6} {:>9} {:>7} {:>10.3e} {:>12.1} {:>18} {:>18} {:>18} {:>18} {:>14} {:>7}",
                r.cells_per_rock,
                r.material_scale,
                r.time_step_safety,
                r.dt_s,
                Cost::Wall.of(r),
                pm(r.power_kw, r.power_kw_se, 4),
                pm(r.pressure_mpa, r.pressure_mpa_se, 4),
                pm(r.crushing_force_kn, r.crushing_force_kn_se, 4),
                pm(r.throughput_tph, r.throughput_tph_se, 4),
                pm(r.p80_mm, r.p80_mm_se, 2),
                if r.steady { "yes" } else { "no" }
            );
        }
        say!("(± one standard error from each run's averaged revolutions)");
        say!("table, chart and each run's outputs in {}", out.display());
    })
}

/// `conecrusher sweep-chart SWEEP.json [MORE.json ..] [--out FILE.png] [--cost wall|work]`: the
/// sweep chart drawn anew from the `sweep.json` lists of one or more sweeps (their points
/// joined), without running anything, against the wall time (default) or the work. The chart
/// goes next to the first list unless `--out` names it.
pub fn chart(args: &[String]) -> Result<(), String> {
    let (lists, rest) = super::positional(args);
    let f = CHART.parse(rest)?;
    let first = lists
        .first()
        .ok_or("sweep-chart needs at least one sweep.json")?;
    let mut runs: Vec<Summary> = Vec::new();
    for p in lists {
        let text = std::fs::read_to_string(p).map_err(|e| format!("cannot read {p}: {e}"))?;
        let part: Vec<Summary> = serde_json::from_str(&text)
            .map_err(|e| format!("{p} is not a sweep's list of run summaries: {e}"))?;
        runs.extend(part);
    }
    let out = match f.get::<String>("out")? {
        Some(o) => PathBuf::from(o),
        None => Path::new(first).with_file_name("sweep.png"),
    };
    let cost = match f.get::<String>("cost")? {
        Some(name) => Cost::parse(&name)?,
        None => Cost::Wall,
    };
    draw_chart(&runs, &Reference::from_flags(&f)?, cost, &out)?;
    say!("{} points charted in {}", runs.len(), out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_takes_the_flags_of_run_but_snapshots_resume_and_steps() {
        // ... and adds its chart's `--reference`, the `--surrogate` point and the task flags
        // `--points` and `--plan` (`--checkpoint` is each point's).
        let mut sweep: Vec<&str> = SWEEP
            .names()
            .filter(|n| !matches!(*n, "reference" | "surrogate" | "points" | "plan"))
            .collect();
        let mut run: Vec<&str> = super::super::run_cmd::RUN
            .names()
            .filter(|n| !matches!(*n, "snapshots" | "resume" | "step"))
            .collect();
        sweep.sort_unstable();
        run.sort_unstable();
        assert_eq!(sweep, run);
    }
}
