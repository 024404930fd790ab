//! DEM step runs (`conecrusher run --step`) and the transient fit (`conecrusher fit-transient`)
//! as a user runs them: the DEM's CSS moves to a stepped setting at the rate the machine's
//! hydraulics and geometry give, the surrogate replays it at that rate, and bad steps, a run
//! of another fidelity and a calibration of another scene are refused with a message.

use conecrusher::crusher::{Machine, Scene};
use std::path::Path;
use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_conecrusher");
const LAB_CAL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/resources/lab-crusher.calibration.json"
);

fn refused(args: &[&str], says: &str) {
    let o = Command::new(EXE).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(says), "{args:?}: {err}");
}

fn column(csv: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == name)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_step_run_moves_the_css_at_the_machines_rate_and_the_fit_replays_it() {
    let dir = std::env::temp_dir().join(format!("conecrusher-transient-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let step = dir.join("step");
    let o = Command::new(EXE)
        .args(["run", "--css", "6", "--step", "css:8@0.15", "--time", "0.6"])
        .arg("--out")
        .arg(&step)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(step.join("input_steps.json")).unwrap())
            .unwrap();
    assert_eq!(record["css_mm"], 6.0);
    assert_eq!(record["steps"][0]["input"], "css");

    // The mean rate of the CSS over 6–8 mm from the machine's geometry and setting rate,
    // against the DEM's hydraulics moving the mantle step by step.
    let rate_mm_s = Machine::from_spec(&Scene::lab().machine)
        .unwrap()
        .css_rate(0.006, 0.008)
        .unwrap()
        * 1e3;
    let ts = step.join("timeseries.csv");
    let (ends, css) = (column(&ts, "t_end_s"), column(&ts, "css_mm"));
    assert!((ends[1] - 0.2).abs() < 1e-4, "{ends:?}");
    assert!((css[0] - 6.0).abs() < 1e-6, "{css:?}");
    let moved = css[1] - 6.0;
    let want = rate_mm_s * (ends[1] - 0.15);
    assert!(
        (moved - want).abs() < 0.05 * want,
        "moved {moved} mm by 0.2 s, the rate says {want}"
    );
    let last = css[css.len() - 1];
    assert!((last - 8.0).abs() < 1e-6, "{css:?}");

    // The fit replays the run with the CSS at the same rate.
    let out = dir.join("fit").join("calibration.json");
    let o = Command::new(EXE)
        .args(["fit-transient", LAB_CAL, "--runs"])
        .arg(&step)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let t = &cal["model"]["transient"];
    let stages = t["stages"].as_u64().unwrap();
    assert!((1..=16).contains(&stages));
    assert!((t["css_rate_m_s"].as_f64().unwrap() * 1e3 - rate_mm_s).abs() < 1e-9);
    assert_eq!(cal["transient_fit"]["scores"].as_array().unwrap().len(), 16);
    let compare = dir.join("fit").join("step.csv");
    let replayed = column(&compare, "surrogate_css_mm");
    assert_eq!(replayed.len(), css.len());
    assert!(
        (replayed[1] - css[1]).abs() < 0.05 * moved,
        "{replayed:?} {css:?}"
    );

    // A run at another fidelity is another DEM's transient: refused.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    for f in ["input_steps.json", "timeseries.csv"] {
        std::fs::copy(step.join(f), other.join(f)).unwrap();
    }
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(step.join("summary.json")).unwrap()).unwrap();
    summary["cells_per_rock"] = serde_json::json!(4);
    std::fs::write(other.join("summary.json"), summary.to_string()).unwrap();
    let other = other.to_string_lossy().to_string();
    refused(
        &["fit-transient", LAB_CAL, "--runs", &other],
        "the calibration's DEM",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_steps_and_a_calibration_of_another_scene_are_refused() {
    refused(
        &["run", "--step", "css:8@0.7", "--time", "0.6"],
        "the run ends",
    );
    refused(&["run", "--step", "flow:1@0.1"], "INPUT:VALUE@TIME");
    refused(
        &[
            "run",
            "--resume",
            "x.json",
            "--time",
            "1",
            "--step",
            "css:8@0.5",
        ],
        "--step",
    );
    let ch660 = concat!(env!("CARGO_MANIFEST_DIR"), "/resources/ch660.json");
    refused(
        &["fit-transient", LAB_CAL, "--scene", ch660],
        "give its scene with --scene",
    );
}
