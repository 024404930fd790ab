//! `conecrusher bench stability [--quick] [--out DIR] [--json]`: the stability atlas
//! ([`conecrusher::bench::stability`]), written as `atlas.csv`, `atlas.json` and `atlas.png`.

use super::{emit, Flags};
use conecrusher::bench::stability::{run_atlas, Atlas, AtlasOptions, Outcome};
use conecrusher::bench::stability_map::write_atlas_map;
use std::path::{Path, PathBuf};

/// The quick corner: two laws at 50 cells, three safeties, one impact speed, no device or
/// machine cases.
fn quick() -> AtlasOptions {
    AtlasOptions {
        laws: vec!["linear-softening".into(), "brittle".into()],
        cells: vec![50],
        safeties: vec![0.25, 0.5, 2.0],
        speeds: vec![20.0],
        machine_cases: false,
        origins: vec![],
        ..AtlasOptions::full()
    }
}

/// The table: one row per case.
fn write_table(a: &Atlas, out: &Path) -> Result<(), String> {
    let mut text = String::from(
        "group,case,law,cells,safety,speed_m_s,outcome,energy_error_rel,dt_s,coarse_nodes,mass_error_kg,wall_s,message\n",
    );
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6e}"));
    for c in &a.cases {
        let outcome = serde_json::to_value(c.outcome).map_err(|e| e.to_string())?;
        text += &format!(
            "{},\"{}\",{},{},{},{},{},{},{},{},{:.3e},{:.3},\"{}\"\n",
            c.group,
            c.name.replace('"', "'"),
            c.law,
            c.cells,
            c.safety,
            c.speed_m_s,
            outcome.as_str().unwrap_or("?"),
            opt(c.energy_error_rel),
            opt(c.dt_s),
            c.coarse_nodes,
            c.mass_error_kg,
            c.wall_s,
            c.message.clone().unwrap_or_default().replace('"', "'")
        );
    }
    std::fs::write(out.join("atlas.csv"), text).map_err(|e| format!("cannot write atlas.csv: {e}"))
}

/// Run the command with its parsed flags.
pub fn run(f: &Flags, json: bool) -> Result<(), String> {
    let o = if f.has("quick") {
        quick()
    } else {
        AtlasOptions::full()
    };
    let out = PathBuf::from(
        f.get::<String>("out")?
            .unwrap_or_else(|| "out/stability".into()),
    );
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let atlas = run_atlas(&o);
    write_table(&atlas, &out)?;
    let text = serde_json::to_string_pretty(&atlas).map_err(|e| e.to_string())?;
    std::fs::write(out.join("atlas.json"), text + "\n")
        .map_err(|e| format!("cannot write atlas.json: {e}"))?;
    if let Err(e) = write_atlas_map(&atlas, &out.join("atlas.png")) {
        eprintln!("warning: no atlas map written: {e}");
    }
    emit(json, &atlas, || {
        let count = |o: Outcome| atlas.cases.iter().filter(|c| c.outcome == o).count();
        say!(
            "{} cases: {} finished, {} stopped by a check, {} wrong, {} panicked",
            atlas.cases.len(),
            count(Outcome::Finished),
            count(Outcome::Stopped),
            count(Outcome::Wrong),
            count(Outcome::Panicked)
        );
        for o in &atlas.orders {
            if let Some(p) = o.order {
                say!(
                    "  {} at {} cells: energy error ∝ dt^{p:.2} ({} runs)",
                    o.law,
                    o.cells,
                    o.points
                );
            }
        }
        say!("table, JSON and map in {}", out.display());
    })
}
