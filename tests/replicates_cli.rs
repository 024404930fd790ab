//! `conecrusher replicates` as a user runs it: a run's summary keeps its seed, runs on
//! several seeds pool to the mean and the standard error over the seeds, a comparison with
//! another setting pairs the runs by seed, and runs of different settings are refused.

use std::path::Path;
use std::process::{Command, Output};

fn conecrusher(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conecrusher"))
        .args(args)
        .output()
        .unwrap()
}

/// A copy of `summary` in `dir/summary.json` with its seed, power and whole-rock flag set.
fn replicate(summary: &serde_json::Value, dir: &Path, seed: u64, power: f64, whole: bool) {
    let mut s = summary.clone();
    s["seed"] = seed.into();
    s["power_kw"] = power.into();
    s["whole_rocks"] = whole.into();
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("summary.json"), s.to_string()).unwrap();
}

#[test]
fn runs_on_several_seeds_pool_and_pair_by_seed() {
    let dir = std::env::temp_dir().join(format!("conecrusher-replicates-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let first = dir.join("seed-7");
    let o = conecrusher(&[
        "run",
        "--time",
        "0.25",
        "--feed",
        "0",
        "--cells-per-rock",
        "6",
        "--material-scale",
        "0.002",
        "--seed",
        "7",
        "--json",
        "--out",
        first.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["seed"], 7);
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(first.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk["seed"], 7);

    // Three seeds at 1, 2 and 6 kW: mean 3, s² = 7, SE = √(7/3). The other setting draws
    // 0.25 kW less on each seed; its runs are given in another order than these.
    let mut these = Vec::new();
    let mut those = Vec::new();
    for (seed, p) in [(1u64, 1.0), (2, 2.0), (3, 6.0)] {
        let a = dir.join(format!("off-{seed}"));
        let b = dir.join(format!("whole-{seed}"));
        replicate(&summary, &a, seed, p, false);
        replicate(&summary, &b, seed, p - 0.25, true);
        these.push(a.to_str().unwrap().to_string());
        those.insert(0, b.join("summary.json").to_str().unwrap().to_string());
    }
    let against = those.join(",");
    let mut args: Vec<&str> = vec!["replicates"];
    args.extend(these.iter().map(String::as_str));
    args.extend(["--against", &against, "--json"]);
    let o = conecrusher(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let power = j["responses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "power draw")
        .unwrap();
    assert_eq!(power["mean"], 3.0);
    let se = power["se"].as_f64().unwrap();
    assert!((se - (7.0f64 / 3.0).sqrt()).abs() < 1e-12, "{se}");
    assert_eq!(power["difference"], 0.25);
    assert_eq!(power["difference_se"], 0.0);
    assert_eq!(j["paired_by"], "seed");
    assert_eq!(j["seeds"], serde_json::json!([1, 2, 3]));

    // For a person: the table, with the comparison.
    args.pop();
    let o = conecrusher(&args);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("3 replicates of"), "{text}");
    assert!(text.contains("paired by seed"), "{text}");

    // One setting's runs mixed with another's, one run alone, the same seed twice: refused.
    let o = conecrusher(&["replicates", &these[0], &those[0]]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("whole rocks false against true"), "{e}");
    let o = conecrusher(&["replicates", &these[0]]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("at least two runs"));
    let o = conecrusher(&["replicates", &these[0], &these[0]]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("both ran seed 1"));
    let o = conecrusher(&["replicates", &these[0], "/nonexistent/run"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read /nonexistent/run"));
    let _ = std::fs::remove_dir_all(&dir);
}
