//! `conecrusher calibrate-surrogate` and `conecrusher surrogate` as a user runs them: each
//! design point is the DEM run `conecrusher run` gives at that point to the last digit (run
//! in one process or as separate `--points` processes), a
//! design too small for the fit is refused before anything runs, and the calibrated
//! surrogate keeps its mass over an hour of plant time and names an input outside the
//! calibrated range.

use std::path::Path;
use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_conecrusher");

fn run_json(args: &[&str], out: &Path) -> serde_json::Value {
    let o = Command::new(EXE)
        .args(args)
        .arg("--json")
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_calibration_rests_on_the_runs_of_run_and_its_surrogate_keeps_the_mass() {
    let dir = std::env::temp_dir().join(format!("conecrusher-surrogate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // Two points cannot fit power laws in the hold-up and the CSS: refused, nothing run.
    let o = Command::new(EXE)
        .args([
            "calibrate-surrogate",
            "--css",
            "6,8",
            "--time",
            "0.5",
            "--out",
        ])
        .arg(dir.join("small"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot fit"));
    assert!(!dir.join("small").exists(), "ran before refusing");

    let design = [
        "calibrate-surrogate",
        "--css",
        "6,8",
        "--feed",
        "0.1,0.2",
        "--time",
        "0.8",
    ];
    // Points 2 and 3 run as two processes of their own (`--points`, as a cluster's tasks
    // would), which fit nothing; the whole design then runs the other two and fits all four.
    let by_points = |list: &str| {
        let mut c = Command::new(EXE);
        c.args(design)
            .args(["--points", list, "--out"])
            .arg(dir.join("cal"));
        c
    };
    // The whole design, with `extra` flags, into the same folder.
    let whole = |extra: &[&str]| {
        Command::new(EXE)
            .args(design)
            .args(extra)
            .arg("--out")
            .arg(dir.join("cal"))
            .output()
            .unwrap()
    };
    let mut tasks: Vec<_> = ["2", "3"]
        .iter()
        .map(|k| by_points(k).spawn().unwrap())
        .collect();
    for t in &mut tasks {
        assert!(t.wait().unwrap().success());
    }
    assert!(
        !dir.join("cal/calibration.json").exists(),
        "--points fitted"
    );
    let o = by_points("0").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("from 1 to 4"));
    let o = whole(&["--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("already run").count(), 2, "{err}");
    let cal: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let single = run_json(
        &["run", "--css", "8", "--feed", "0.2", "--time", "0.8"],
        &dir.join("run"),
    );
    let points = cal["provenance"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    let p = points
        .iter()
        .find(|p| p["css_mm"] == 8.0 && p["feed_tph"] == 0.2)
        .unwrap();
    for k in [
        "power_kw",
        "pressure_mpa",
        "throughput_tph",
        "holdup_kg",
        "psd",
        "dt_s",
    ] {
        assert_eq!(p["summary"][k], single[k], "{k}");
    }
    assert_eq!(cal["residuals"].as_array().unwrap().len(), 4);
    let file = dir.join("cal/calibration.json");
    assert!(file.exists());
    let digest = cal["provenance"]["scene_digest"].as_str().unwrap();
    assert_eq!(digest.len(), 16);

    // Started again with the same design, the calibration takes the points already run and
    // fits the same model; with another run time, it would run them again.
    let o = whole(&["--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr)
            .matches("already run")
            .count(),
        4
    );
    let again: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(again["model"], cal["model"]);
    let plan = |want: usize| {
        let o = whole(&["--plan"]);
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert_eq!(text.matches("(already run)").count(), want, "{text}");
    };
    // The plan's command for a point is the design with `--points K`.
    let o = whole(&["--plan", "--json"]);
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let command: Vec<&str> = rows[3]["command"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(command[1..=design.len()], design);
    assert_eq!(command[command.len() - 2..], ["--points", "4"]);
    assert_eq!(rows[3]["point"], 4);
    plan(4);
    let record = dir.join("cal/css-8_speed-600_feed-0.2/design_point.json");
    let mut rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
    assert_eq!(rec["time_s"], 0.8);
    rec["time_s"] = 2.5.into();
    std::fs::write(&record, rec.to_string()).unwrap();
    plan(3);
    let o = whole(&[]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("already run").count(), 3, "{err}");

    // An hour of plant time at the middle of the range: every kilogram fed is product or
    // hold-up.
    let o = Command::new(EXE)
        .arg("surrogate")
        .arg(&file)
        .args(["--css", "7", "--feed", "0.15", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let fed = r["fed_kg"].as_f64().unwrap();
    assert!((fed - 0.15 / 3.6 * 3600.0).abs() < 1e-9 * fed, "{fed}");
    assert!(r["mass_balance_error_kg"].as_f64().unwrap().abs() < 1e-9 * fed);
    assert!(r["outside_calibration"].as_array().unwrap().is_empty());
    // Outside the calibrated CSS: said, with the range.
    let o = Command::new(EXE)
        .arg("surrogate")
        .arg(&file)
        .args(["--css", "10", "--time", "10", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("css 10 mm is outside the calibrated 6 to 8 mm"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
