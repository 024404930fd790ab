//! `conecrusher fit-transient CALIBRATION.json --runs DIR1,DIR2,..`: fits the reduced-order
//! crusher's transient (its chamber stages) to DEM step runs made by `conecrusher run --step`,
//! sets the CSS rate from the scene's machine, and writes the calibration with the fit and a
//! CSV per run comparing the DEM with the surrogate, revolution by revolution.

use super::calibrate_cmd::build;
use super::run_cmd::shared::JSON;
use super::{emit, flag, Command};
use conecrusher::crusher::{Machine, Scene};
use conecrusher::io::csv::write_csv;
use conecrusher::surrogate::calibration::{now_utc, Calibration};
use conecrusher::surrogate::transient::{fit_stages, replay, DemStepRun, TransientFit};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `fit-transient`'s flags.
pub const FIT_TRANSIENT: Command = Command {
    name: "fit-transient",
    args: "CALIBRATION.json",
    flags: &[
        flag("runs", "DIR1,DIR2,.."),
        flag("scene", "SCENE.json"),
        flag("out", "FILE"),
        JSON,
    ],
};

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (mut cal, rest) = super::surrogate_cmd::calibration_arg("fit-transient", args)?;
    let f = FIT_TRANSIENT.parse(rest)?;
    let scene = match f.get::<String>("scene")? {
        Some(p) => Scene::from_file(Path::new(&p))?,
        None => Scene::lab(),
    };
    if scene.name != cal.provenance.scene {
        return Err(format!(
            "the calibration is of the scene {:?}, not of {:?}: give its scene with --scene",
            cal.provenance.scene, scene.name
        ));
    }
    let css = cal.model.ranges.css_m;
    let css_rate = Machine::from_spec(&scene.machine)?.css_rate(css.min, css.max)?;
    let runs: Vec<DemStepRun> = match f.get::<String>("runs")? {
        Some(list) => list
            .split(',')
            .map(|d| {
                let run = DemStepRun::read(Path::new(d.trim()))?;
                run.fidelity
                    .check(&cal.provenance.fidelity)
                    .map_err(|e| format!("{}: {e}", d.trim()))?;
                Ok::<_, String>(run)
            })
            .collect::<Result<_, _>>()?,
        None => Vec::new(),
    };
    let out = PathBuf::from(
        f.get::<String>("out")?
            .unwrap_or_else(|| "out/transient/calibration.json".into()),
    );
    let dir = out.parent().unwrap_or(Path::new(".")).to_path_buf();
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    if runs.is_empty() {
        // The CSS rate only: the machine's, with the stages left as they are.
        cal.model.transient.css_rate_m_s = Some(css_rate);
        eprintln!(
            "no --runs: the CSS rate is set from the scene ({:.3} mm/s); the stages ({}) are \
             not fitted",
            css_rate * 1e3,
            cal.model.transient.stages
        );
    } else {
        let (model, scores) = fit_stages(&cal, &runs, css_rate)?;
        let first = cal.model.clone();
        cal.model = model;
        for run in &runs {
            compare_csv(&cal, &first, run, &dir.join(format!("{}.csv", run.name)))?;
        }
        cal.transient_fit = Some(TransientFit {
            runs,
            scores,
            build: build(),
            date_utc: now_utc(),
        });
    }
    let text = serde_json::to_string_pretty(&cal).map_err(|e| e.to_string())?;
    std::fs::write(&out, text + "\n")
        .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    emit(f.has("json"), &cal.model.transient, || print(&cal, &out))
}

/// The scores and the choice, for a person (a closed pipe ends the printing quietly).
fn print(cal: &Calibration, out: &Path) {
    let mut w = std::io::stdout().lock();
    let t = &cal.model.transient;
    let mut lines = vec![format!(
        "CSS rate {:.3} mm/s (the scene's setting rate and mantle geometry over the calibrated CSS)",
        t.css_rate_m_s.unwrap_or(f64::INFINITY) * 1e3
    )];
    if let Some(fit) = &cal.transient_fit {
        lines.push(format!(
            "{} step run(s); relative RMS differences from the DEM per revolution:",
            fit.runs.len()
        ));
        lines.push("stages  hold-up shape  hold-up  throughput  power".into());
        for s in &fit.scores {
            let mark = if s.stages == t.stages {
                "  <- fitted"
            } else {
                ""
            };
            lines.push(format!(
                "{:>6}  {:>13.3}  {:>7.3}  {:>10.3}  {:>5.3}{mark}",
                s.stages, s.holdup_shape_rms, s.holdup_rms, s.throughput_rms, s.power_rms
            ));
        }
    }
    lines.push(format!("wrote {}", out.display()));
    for l in lines {
        if writeln!(w, "{l}").is_err() {
            return;
        }
    }
}

/// `run` against the surrogate with the fitted transient and with `first`'s (before the fit),
/// one row per DEM revolution, into `path`.
fn compare_csv(
    cal: &Calibration,
    first: &conecrusher::surrogate::Model,
    run: &DemStepRun,
    path: &Path,
) -> Result<(), String> {
    let fitted = replay(cal, &cal.model, run)?;
    let before = replay(cal, first, run)?;
    let rows: Vec<Vec<f64>> = run
        .revolutions
        .iter()
        .zip(fitted.iter().zip(&before))
        .map(|(r, (a, b))| {
            vec![
                r.t_start_s,
                r.t_end_s,
                r.holdup_kg,
                a.holdup_kg,
                b.holdup_kg,
                r.throughput_kg_s * 3.6,
                a.throughput_kg_s * 3.6,
                b.throughput_kg_s * 3.6,
                r.power_w * 1e-3,
                a.power_w * 1e-3,
                b.power_w * 1e-3,
                r.css_m * 1e3,
                a.css_m * 1e3,
            ]
        })
        .collect();
    write_csv(
        path,
        &[
            "t_start_s",
            "t_end_s",
            "dem_holdup_kg",
            "surrogate_holdup_kg",
            "unfitted_holdup_kg",
            "dem_throughput_tph",
            "surrogate_throughput_tph",
            "unfitted_throughput_tph",
            "dem_power_kw",
            "surrogate_power_kw",
            "unfitted_power_kw",
            "dem_css_mm",
            "surrogate_css_mm",
        ],
        &rows,
    )
}
