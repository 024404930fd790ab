//! `conecrusher calibrate-surrogate [SCENE.json] --css MM1,.. --speed RPM1,.. --feed TPH1,..`:
//! runs the scene's DEM at every combination of the three lists, each exactly as
//! `conecrusher run` would run it, and fits the reduced-order crusher to the runs
//! (`conecrusher::surrogate`), writing `calibration.json` with its provenance and residuals.

use super::point_task::{points_done, print_plan, task_flags, How, PointTask};
use super::run_cmd::shared::*;
use super::run_cmd::{backend, material_scale, scene_with_overrides, split_scene, window};
use super::{emit, flag, positive, Command, Flags};
use conecrusher::crusher::capacity::full_holdup_kg;
use conecrusher::crusher::report::Window;
use conecrusher::crusher::Machine;
use conecrusher::surrogate::calibration::{
    calibrate, now_utc, scene_digest, Calibration, DesignPoint, Provenance,
};
use std::path::PathBuf;

/// `calibrate-surrogate`'s flags.
pub const CALIBRATE: Command = Command {
    name: "calibrate-surrogate",
    args: "[SCENE.json]",
    flags: &[
        flag("css", "MM1,MM2,.."),
        flag("speed", "RPM1,RPM2,.."),
        flag("feed", "TPH1,TPH2,.."),
        TIME,
        AVERAGE_FROM,
        FEED_PSD,
        SEED,
        PRESET,
        flag("cells-per-rock", "N"),
        flag("material-scale", "S"),
        OUT,
        BACKEND,
        flag("refit", "CALIBRATION.json"),
        POINTS,
        CHECKPOINT,
        PLAN,
        JSON,
    ],
};

/// A comma-separated list of numbers from flag `name`, or the scene's value alone.
fn numbers(f: &Flags, name: &str, default: f64) -> Result<Vec<f64>, String> {
    let Some(text) = f.get::<String>(name)? else {
        return Ok(vec![default]);
    };
    text.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("--{name}: cannot read '{x}'"))
        })
        .collect()
}

/// The program that runs: the crate's version and, in a git checkout, the checkout's commit
/// (read from git when the command starts: a binary built from other sources would not show
/// it).
pub fn build() -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let version = format!("conecrusher {}", env!("CARGO_PKG_VERSION"));
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(c) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            format!("{version}, commit {c}{}", if dirty { "+dirty" } else { "" })
        }
        None => format!("{version} (no git checkout)"),
    }
}

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (scene_path, rest) = split_scene(args);
    let f = CALIBRATE.parse(rest)?;
    if let Some(file) = f.get::<String>("refit")? {
        return refit(scene_path.as_deref(), &file, &f);
    }
    // The lists are the design; `scene_with_overrides` must not read them as one value.
    let mut base = scene_with_overrides(scene_path.as_deref(), &without_lists(&f))?;
    if let Some(v) = f.get::<usize>("cells-per-rock")? {
        base.fidelity.cells_per_rock = v;
    }
    if let Some(v) = f.get::<f64>("material-scale")? {
        base.fidelity.material_scale = material_scale(v)?;
    }
    base.output.snapshot_interval_s = 0.0;
    base.validate()?;
    let css = numbers(&f, "css", base.css_mm)?;
    let speed = numbers(&f, "speed", base.eccentric_speed_rpm)?;
    let feed = numbers(&f, "feed", base.feed.rate_tph)?;
    let time = positive("time", f.get::<f64>("time")?.unwrap_or(4.0))?;
    let window = window(&f)?;
    let choice = backend(&f)?;
    let out = PathBuf::from(
        f.get::<String>("out")?
            .unwrap_or_else(|| "out/calibration".into()),
    );
    let digest = scene_digest(&base)?;
    let average_from_s = match window {
        Window::From(t) => Some(t),
        Window::LastHalf => None,
    };
    // Every point is checked before the first runs.
    let mut scenes = Vec::new();
    for &c in &css {
        for &n in &speed {
            for &q in &feed {
                let mut s = base.clone();
                s.css_mm = c;
                s.eccentric_speed_rpm = n;
                s.feed.rate_tph = q;
                s.validate()
                    .and_then(|_| {
                        Machine::from_spec(&s.machine)?
                            .offset_for_css(c * 1e-3)
                            .map(|_| ())
                    })
                    .map_err(|e| format!("CSS {c} mm, {n} rpm, {q} t/h: {e}"))?;
                scenes.push((c, n, q, s));
            }
        }
    }
    // The power laws fit a coefficient, the hold-up's exponent and one exponent per input
    // that varies.
    let varied = [&css, &speed, &feed].iter().filter(|l| l.len() > 1).count();
    if scenes.len() < varied + 2 {
        return Err(format!(
            "{} design points cannot fit the power laws in the hold-up and {varied} varied \
             input(s): give at least {} (more values in --css, --speed or --feed)",
            scenes.len(),
            varied + 2
        ));
    }
    let tasks: Vec<PointTask> = scenes
        .iter()
        .map(|(c, n, q, _)| {
            let record = DesignRecord {
                scene_digest: digest.clone(),
                css_mm: *c,
                speed_rpm: *n,
                feed_tph: *q,
                time_s: time,
                average_from_s,
            };
            Ok(PointTask {
                dir: out.join(format!("css-{c}_speed-{n}_feed-{q}")),
                record: serde_json::to_value(record).map_err(|e| e.to_string())?,
            })
        })
        .collect::<Result<_, String>>()?;
    if f.has("plan") {
        print_plan(CALIBRATE.name, args, &tasks, f.has("json"), |r| {
            format!(
                "CSS {} mm, {} rpm, {} t/h",
                r["css_mm"], r["speed_rpm"], r["feed_tph"]
            )
        });
        return Ok(());
    }
    let (only, checkpoint_every_s) = task_flags(&f, tasks.len())?;
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    // Read before the runs: the checkout the run began in.
    let build = build();
    let total = scenes.len();
    let mut points = Vec::new();
    for (k, ((c, n, q, s), task)) in scenes.into_iter().zip(&tasks).enumerate() {
        if only.as_ref().is_some_and(|o| !o.contains(&(k + 1))) {
            continue;
        }
        eprintln!(
            "calibration {}/{total}: CSS {c} mm, {n} rpm, {q} t/h",
            k + 1
        );
        let (summary, how) = task
            .run(s, time, window, choice, checkpoint_every_s)
            .map_err(|e| format!("CSS {c} mm, {n} rpm, {q} t/h: {e}"))?;
        if how == How::AlreadyRun {
            eprintln!(
                "  already run in {}: its summary is taken",
                task.dir.display()
            );
        }
        points.push(DesignPoint {
            css_mm: c,
            speed_rpm: n,
            feed_tph: q,
            summary,
        });
    }
    if let Some(only) = only {
        points_done(&out, &only, total);
        return Ok(());
    }
    let machine = Machine::from_spec(&base.machine)?;
    let full = full_holdup_kg(&base, &machine, machine.offset_for_css(base.css_mm * 1e-3)?)?;
    let provenance = Provenance {
        scene: base.name.clone(),
        scene_digest: digest,
        fidelity: base.fidelity.clone(),
        build,
        date_utc: now_utc(),
        run_time_s: time,
        average_from_s,
        points,
    };
    let cal = calibrate(&base, provenance, full)?;
    let path = out.join("calibration.json");
    write(&cal, &path)?;
    emit(f.has("json"), &cal, || print(&cal, &path))
}

/// `--refit CALIBRATION.json`: today's fit of the file's own design points (no DEM runs),
/// for `scene` (default the lab scene), which must be the one the points were run on: its
/// name, and its digest with the calibration's fidelity (with or without its presets, which
/// the DEM does not read). The transient and its fit are kept.
fn refit(scene: Option<&std::path::Path>, file: &str, f: &Flags) -> Result<(), String> {
    if let Some(k) = CALIBRATE
        .names()
        .filter(|k| !matches!(*k, "refit" | "out" | "json"))
        .find(|k| f.get::<String>(k).ok().flatten().is_some())
    {
        return Err(format!(
            "--refit fits the file's own design points; --{k} cannot change them"
        ));
    }
    let old = Calibration::read(std::path::Path::new(file))?;
    let scene = match scene {
        Some(p) => conecrusher::crusher::Scene::from_file(p)?,
        None => conecrusher::crusher::Scene::lab(),
    };
    let base = old
        .scene_as_run(&scene)
        .map_err(|e| format!("{file}: {e}"))?;
    let mut cal = calibrate(&base, old.provenance.clone(), old.model.max_holdup_kg)?;
    cal.model.transient = old.model.transient;
    cal.transient_fit = old.transient_fit.clone();
    let out = PathBuf::from(
        f.get::<String>("out")?
            .unwrap_or_else(|| "out/calibration".into()),
    );
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let path = out.join("calibration.json");
    write(&cal, &path)?;
    emit(f.has("json"), &cal, || print(&cal, &path))
}

/// What a design point was run as, written beside its run (`design_point.json`) when the
/// run has ended: a calibration stopped part-way and started again with the same design
/// takes the points whose record matches instead of running them again.
#[derive(Debug, PartialEq, serde::Serialize)]
struct DesignRecord {
    /// FNV-1a digest of the scene before the point's inputs.
    scene_digest: String,
    css_mm: f64,
    speed_rpm: f64,
    feed_tph: f64,
    /// Simulated time, s.
    time_s: f64,
    /// Start of the averaging window, s.
    average_from_s: Option<f64>,
}

/// `f` without the three design lists.
fn without_lists(f: &Flags) -> Flags {
    f.without(&["css", "speed", "feed"])
}

/// Write the calibration as pretty JSON.
fn write(c: &Calibration, path: &std::path::Path) -> Result<(), String> {
    let text = serde_json::to_string_pretty(c).map_err(|e| e.to_string())?;
    std::fs::write(path, text + "\n").map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The calibration for a person: the fitted parameters and the largest residuals.
fn print(c: &Calibration, path: &std::path::Path) {
    let m = &c.model;
    let b = &m.breakage;
    say!(
        "{} design points of scene '{}' ({} cells per rock, s = {})",
        c.provenance.points.len(),
        c.provenance.scene,
        c.provenance.fidelity.cells_per_rock,
        c.provenance.fidelity.material_scale
    );
    say!(
        "residence time {:.3} s at the reference (speed exponent {:.2}, CSS exponent {:.2}); \
         chamber full at {:.3} kg",
        m.residence_s.coefficient,
        m.residence_s.speed_exponent,
        m.residence_s.css_exponent,
        m.max_holdup_kg
    );
    say!(
        "classification K1 {:.2} CSS, K2 {:.2} CSS, K3 {:.2}; breakage t10 {:.3}, dust {:.3}",
        b.k1_per_css,
        b.k2_per_css,
        b.k3,
        b.t10,
        b.dust_fraction
    );
    let worst = |f: &dyn Fn(&conecrusher::surrogate::fit::Residual) -> f64| {
        c.residuals
            .iter()
            .map(f)
            .fold(0.0, |a: f64, x| a.max(x.abs()))
    };
    say!(
        "largest residuals: residence {:.1} %, power {:.1} %, pressure {:.1} %, force {:.1} %, \
         PSD {:.3}",
        100.0 * worst(&|r| r.residence_rel),
        100.0 * worst(&|r| r.mantle_power_rel),
        100.0 * worst(&|r| r.pressure_rel),
        100.0 * worst(&|r| r.crushing_force_rel),
        worst(&|r| r.psd_max_abs)
    );
    let unsteady = c
        .provenance
        .points
        .iter()
        .filter(|p| !p.summary.steady)
        .count();
    if unsteady > 0 {
        say!(
            "warning: {unsteady} of the design points were not steady: run them longer \
             (--time) or average later (--average-from)"
        );
    }
    say!("calibration in {}", path.display());
}
