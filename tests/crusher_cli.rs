//! The crusher's command line as a user runs it: `conecrusher run` writes its outputs and
//! refuses bad settings, `conecrusher sweep` gives each point's run and refuses a bad point
//! before the first runs, a stopped run keeps the revolutions it finished, a run resumed
//! from its checkpoint is the run taken in one go, and a closed pipe ends the report quietly.

#[test]
fn cli_run_writes_its_outputs_and_refuses_bad_settings() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_conecrusher");
    let dir = std::env::temp_dir().join(format!("conecrusher-cli-{}", std::process::id()));
    let out = Command::new(exe)
        .args(["run", "--time", "0.25", "--feed", "0", "--json"])
        .args(["--average-from", "0"])
        .args([
            "--cells-per-rock",
            "6",
            "--material-scale",
            "0.002",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "power_kw",
        "pressure_mpa",
        "throughput_tph",
        "p80_mm",
        "psd",
        "fed_kg",
        "product_kg",
        "holdup_kg",
        "mass_balance_error_kg",
        "sim_s",
        "wall_s",
        "cells_max",
        "cell_steps_per_s",
        "css_mm",
        "speed_rpm",
        "feed_tph",
    ] {
        assert!(j.get(k).is_some(), "summary lacks {k}");
    }
    assert_eq!(j["feed_tph"], 0.0);
    assert_eq!(j["cells_per_rock"], 6);
    assert_eq!(j["material_scale"], 0.002);
    // Both whole revolutions (0-0.1 and 0.1-0.2 s) from 0 s, not the last half of them.
    assert_eq!(
        (
            j["revolutions"].as_u64(),
            j["revolutions_averaged"].as_u64()
        ),
        (Some(2), Some(2))
    );
    assert_eq!(j["averaged_from_s"], 0.0);
    let ts = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert_eq!(
        ts.lines().count(),
        1 + j["revolutions"].as_u64().unwrap() as usize
    );
    for f in ["product.csv", "summary.json", "responses.png"] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    // Files written beside and renamed over (the CSVs, the chart drawn each revolution) are
    // all renamed: no partial file is left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains("part"), "{name} left behind");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    for bad in [
        vec!["run", "--css", "0"],
        vec!["run", "--css", "90"],
        vec!["run", "--feed", "-1"],
        vec!["run", "--speed", "0"],
        vec!["run", "/no/such/scene.json"],
        vec!["run", "--time", "abc"],
        vec!["run", "--cells-per-rock", "0"],
        vec!["run", "--material-scale", "0"],
        vec!["run", "--material-scale", "1.5"],
        vec!["run", "--average-from", "-1"],
        // The first revolution (0.1 s at 600 rpm) to begin at or after 0.15 s is 0.2-0.3 s,
        // and it closes a step past 0.3 s: after --time.
        vec!["run", "--time", "0.3", "--average-from", "0.15"],
        // With the eccentric stopped, a window is a second.
        vec![
            "run",
            "--time",
            "0.5",
            "--speed",
            "0",
            "--feed",
            "0",
            "--average-from",
            "0",
        ],
    ] {
        let o = Command::new(exe).args(&bad).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).starts_with("error: "),
            "{bad:?}"
        );
    }
}

/// `conecrusher sweep` runs each point as `conecrusher run` would: its 8-cells-per-rock point
/// must give that run's (a preset overridden field by field) responses, time step and mass to the last digit (only the wall time
/// may differ), its table must hold the same numbers as its JSON, its chart must be a PNG, and
/// a bad point must be refused before anything runs.
#[test]
fn cli_sweep_gives_the_runs_responses_and_refuses_a_bad_point_first() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_conecrusher");
    let dir = std::env::temp_dir().join(format!("conecrusher-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |args: &[&str], out: &std::path::Path| {
        let o = Command::new(exe)
            .args(args)
            .args(["--time", "0.5", "--json", "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let calibration = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/resources/lab-crusher.calibration.json"
    );
    let sweep = run(
        &[
            "sweep",
            "--cells-per-rock",
            "4,8",
            "--surrogate",
            calibration,
        ],
        &dir.join("sweep"),
    );
    // The single run names a preset and overrides each of its three fields with the sweep's
    // point: the flags beside a preset win.
    let single = run(
        &[
            "run",
            "--preset",
            "coarse",
            "--cells-per-rock",
            "8",
            "--material-scale",
            "0.001",
            "--time-step-safety",
            "0.5",
        ],
        &dir.join("run"),
    );
    let points = sweep.as_array().unwrap();
    assert_eq!(points.len(), 3);
    // The surrogate joins as the last point, marked by its law, keeping its mass.
    let s = &points[2];
    assert_eq!(s["law"], "surrogate");
    assert_eq!(s["cells_per_rock"], 0);
    let fed = s["fed_kg"].as_f64().unwrap();
    assert!(fed > 0.0 && s["mass_balance_error_kg"].as_f64().unwrap().abs() <= 1e-12 * fed);
    let points = &points[..2];
    assert_eq!(points[0]["cells_per_rock"], 4);
    assert_eq!(points[1]["cells_per_rock"], 8);
    for k in [
        "power_kw",
        "power_kw_se",
        "pressure_mpa",
        "crushing_force_kn",
        "throughput_tph",
        "p80_mm",
        "p80_mm_se",
        "psd",
        "fed_kg",
        "product_kg",
        "holdup_kg",
        "lost_kg",
        "dt_s",
        "cells_max",
        "revolutions",
        "material_scale",
        "time_step_safety",
    ] {
        assert_eq!(points[1][k], single[k], "{k}");
    }
    assert!(
        single["product_kg"].as_f64().unwrap() > 0.0,
        "nothing left by 0.5 s"
    );
    for p in points {
        assert!(p["mass_balance_error_kg"].as_f64().unwrap().abs() < 1e-12);
    }
    // The table is the JSON's numbers.
    let table = std::fs::read_to_string(dir.join("sweep/sweep.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for (line, p) in lines.zip(points) {
        // An empty field is a missing value (a standard error without enough revolutions).
        let v: Vec<Option<f64>> = line
            .split(',')
            .map(|x| (!x.is_empty()).then(|| x.parse().unwrap()))
            .collect();
        for key in [
            "cells_per_rock",
            "time_step_safety",
            "dt_s",
            "power_kw",
            "power_kw_se",
            "throughput_tph",
            "p80_mm",
            "p80_mm_se",
            "holdup_rise_kg",
        ] {
            let i = header.iter().position(|h| *h == key).unwrap();
            match (v[i], p[key].as_f64()) {
                (Some(got), Some(want)) => {
                    assert!((got - want).abs() <= 1e-8 * want.abs(), "{key}: {got}")
                }
                (got, _) => assert!(got.is_none() && p[key].is_null(), "{key}: {got:?}"),
            }
        }
        // Three revolutions averaged: the power has its error.
        assert!(p["power_kw_se"].as_f64().is_some_and(|e| e >= 0.0));
        let steady = header.iter().position(|h| *h == "steady").unwrap();
        assert_eq!(v[steady] == Some(1.0), p["steady"].as_bool().unwrap());
    }
    let png = std::fs::read(dir.join("sweep/sweep.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    for sub in ["cells-4_scale-0.001", "cells-8_scale-0.001"] {
        assert!(
            dir.join("sweep").join(sub).join("summary.json").exists(),
            "{sub}"
        );
    }
    // A bad point anywhere in the lists is refused before the first run.
    for bad in [
        vec!["sweep", "--cells-per-rock", "8,0"],
        vec!["sweep", "--cells-per-rock", "8,x"],
        vec!["sweep", "--material-scale", "0.001,2"],
        vec!["sweep", "--time-step-safety", "0.5,1.5"],
        vec!["sweep", "--preset", "ultra"],
        vec!["sweep", "--snapshots", "0.1"],
        vec!["sweep", "--reference", "/nonexistent/summary.json"],
        vec!["sweep", "--surrogate", "/nonexistent/calibration.json"],
    ] {
        let out = dir.join("bad");
        let o = Command::new(exe)
            .args(&bad)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).starts_with("error: "),
            "{bad:?}"
        );
        assert!(!out.exists(), "{bad:?} ran before refusing");
    }
    // `sweep-chart` draws the chart anew from sweep lists, joined: the list (two runs and the
    // surrogate) twice is 6 points.
    let list = dir.join("sweep/sweep.json");
    let again = dir.join("again.png");
    let o = Command::new(exe)
        .arg("sweep-chart")
        .args([&list, &list])
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("6 points"));
    assert_eq!(&std::fs::read(&again).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/resources/lab-crusher.json");
    let o = Command::new(exe)
        .args(["sweep-chart", scene])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a sweep's list"));
    // Against a reference run named by its summary.json; a file that is not one is refused.
    let reference = dir.join("sweep/cells-8_scale-0.001/summary.json");
    let o = Command::new(exe)
        .arg("sweep-chart")
        .arg(&list)
        .arg("--reference")
        .arg(&reference)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(exe)
        .arg("sweep-chart")
        .arg(&list)
        .args(["--reference", scene])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a run's summary.json"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run that is stopped keeps the revolutions it finished: `timeseries.csv` is on disk,
/// whole, while the run goes on. The run is killed after its third revolution; every row it
/// left has the header's columns and spans one eccentric period (60 / 600 rpm = 0.1 s, to
/// within a step), and the chart drawn after each revolution is there, whole.
#[test]
fn a_stopped_run_keeps_the_revolutions_it_finished() {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    let exe = env!("CARGO_BIN_EXE_conecrusher");
    let dir = std::env::temp_dir().join(format!("conecrusher-stop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(exe)
        .args([
            "run", "--time", "1000", "--feed", "0", "--speed", "600", "--out",
        ])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let path = dir.join("timeseries.csv");
    let rows = |text: &str| text.lines().count().saturating_sub(1);
    let begun = Instant::now();
    let text = loop {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        if rows(&text) >= 3 || begun.elapsed() > Duration::from_secs(120) {
            break text;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(still_running, "the run ended by itself");
    assert!(rows(&text) >= 3, "no revolutions on disk after 120 s");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (k, t0, t1) = (col("revolution"), col("t_start_s"), col("t_end_s"));
    for (i, line) in lines.enumerate() {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), header.len(), "row {i} is cut short");
        assert_eq!(v[k], i as f64);
        // A revolution closes at the first step past its period (dt = 2.7e-6 s here).
        assert!((v[t1] - v[t0] - 0.1).abs() < 1e-5, "row {i}: {line}");
    }
    // The chart of the revolutions so far is on disk too, and whole: a PNG from its
    // signature to its end chunk (it is drawn beside and renamed over).
    let png = std::fs::read(dir.join("responses.png")).expect("no chart drawn mid-run");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[png.len() - 8..png.len() - 4], b"IEND");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--checkpoint` and `--resume`: a lab run of 0.5 s taken in two legs (0.25 s with a
/// checkpoint, then resumed from it to 0.5 s) gives the one-leg run's responses, time series
/// and product to the last digit, its snapshots go on where the first leg's stopped, and it
/// counts both legs' wall time. A resumed run refuses a
/// scene file, a flag that would change the scene and a time the checkpoint has reached; a
/// file that is not a checkpoint, or one cut short, is refused with a reason.
#[test]
fn a_run_resumed_from_its_checkpoint_is_the_run_taken_in_one_go() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_conecrusher");
    let dir = std::env::temp_dir().join(format!("conecrusher-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |args: &[&str]| Command::new(exe).args(args).output().unwrap();
    let json = |o: &std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (one, two) = (dir.join("one"), dir.join("two"));
    let (one_s, two_s) = (one.to_str().unwrap(), two.to_str().unwrap());
    // A seed of its own, so that a resume that built the lab scene anew would differ.
    let scene = ["run", "--seed", "7", "--snapshots", "0.1", "--json"];
    let whole = json(&run(
        &[&scene[..], &["--time", "0.5", "--out", one_s]].concat()
    ));
    let first = json(&run(&[
        &scene[..],
        &["--time", "0.25", "--checkpoint", "1000", "--out", two_s],
    ]
    .concat()));
    let ck = two.join("checkpoint.json");
    let ck_s = ck.to_str().unwrap();
    let after = json(&run(&[
        "run", "--resume", ck_s, "--time", "0.5", "--json", "--out", two_s,
    ]));
    assert!(whole["product_kg"].as_f64().unwrap() > 0.0 && whole["revolutions"].as_u64() > Some(1));
    for (k, v) in whole.as_object().unwrap() {
        if k != "wall_s" && k != "cell_steps_per_s" {
            assert_eq!(&after[k], v, "{k}");
        }
    }
    let wall = |s: &serde_json::Value| s["wall_s"].as_f64().unwrap();
    assert!(
        wall(&after) > wall(&first),
        "the first leg's wall time is counted"
    );
    // The snapshots go on where the first leg stopped: the same files, the same bodies.
    let snaps = |d: &std::path::Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".vtu"))
            .collect();
        v.sort();
        v
    };
    assert_eq!(snaps(&one).len(), 5, "{:?}", snaps(&one));
    assert_eq!(snaps(&one), snaps(&two));
    for f in ["timeseries.csv", "product.csv", "snapshot_0004.vtu"] {
        assert_eq!(
            std::fs::read(one.join(f)).unwrap(),
            std::fs::read(two.join(f)).unwrap(),
            "{f}"
        );
    }
    // Refusals, each with exit status 2 and its reason.
    let refused = |args: &[&str], why: &str| {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(why), "{args:?}: {err}");
    };
    let lab = concat!(env!("CARGO_MANIFEST_DIR"), "/resources/lab-crusher.json");
    refused(&["run", lab, "--resume", ck_s], "drop the scene file");
    refused(
        &["run", "--resume", ck_s, "--css", "8"],
        "--css cannot change it",
    );
    refused(&["run", "--resume", ck_s, "--time", "0.1"], "already");
    refused(&["run", "--resume", lab], "is not a ConeCrusher checkpoint");
    let text = std::fs::read(&ck).unwrap();
    let cut = dir.join("cut.json");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    refused(
        &["run", "--resume", cut.to_str().unwrap(), "--time", "0.5"],
        "does not read as a checkpoint",
    );
    refused(&["run", "--checkpoint", "0"], "--checkpoint");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_reader_gone_away_ends_the_report_quietly() {
    // `conecrusher presets | head -0`: the pipe is closed before the first line is written.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_conecrusher"))
        .arg("presets")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "status {:?}: {err}", o.status);
    assert!(!err.contains("panicked"), "{err}");
}
