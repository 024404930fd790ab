//! `conecrusher bench NAME [flags]`: the lab benches (impact, tension, Brazilian, UCS, DIF,
//! drop weight, calibration) and the device benches, each with its declared flags.

use super::{emit, flag, material, positive, required, switch, Command, Flag, Flags};
use conecrusher::bench::brazilian::run_brazilian;
use conecrusher::bench::calibrate::calibrate;
use conecrusher::bench::dif::run_dif;
use conecrusher::bench::drop_weight::run_drop_weight;
use conecrusher::bench::impact::{run_impact, ImpactOptions};
use conecrusher::bench::platens::PlatenOptions;
use conecrusher::bench::tension::{run_tension, TensionOptions};
use conecrusher::bench::ucs::run_ucs;
use std::path::PathBuf;

const CELLS: Flag = flag("cells", "N");
const SEED: Flag = flag("seed", "S");
const LAW: Flag = flag("law", "L");
const MATERIAL: Flag = flag("material", "FILE");
const SAFETY: Flag = flag("safety", "F");
const RATE: Flag = flag("rate", "PER_S");
const CSV: Flag = flag("csv", "FILE");
const JSON: Flag = switch("json");

/// Every bench, with its flags (`brazilian|ucs` share theirs).
pub const BENCHES: &[Command] = &[
    Command {
        name: "bench impact",
        args: "",
        flags: &[
            CELLS,
            flag("speed", "M_PER_S"),
            flag("size", "MM"),
            SEED,
            LAW,
            MATERIAL,
            flag("out", "DIR"),
            SAFETY,
            flag("backend", "cpu|gpu|auto"),
            flag("origin", "M"),
            JSON,
        ],
    },
    Command {
        name: "bench gpu-step",
        args: "",
        flags: &[
            CELLS,
            flag("rocks", "K"),
            flag("steps", "S"),
            LAW,
            SEED,
            JSON,
        ],
    },
    Command {
        name: "bench gpu-bonds",
        args: "",
        flags: &[flag("nodes", "N"), flag("steps", "S"), LAW, JSON],
    },
    Command {
        name: "bench tension",
        args: "",
        flags: &[
            CELLS,
            RATE,
            SEED,
            LAW,
            MATERIAL,
            CSV,
            SAFETY,
            switch("guided"),
            JSON,
        ],
    },
    Command {
        name: "bench brazilian|ucs",
        args: "",
        flags: &[CELLS, RATE, SEED, LAW, MATERIAL, CSV, SAFETY, JSON],
    },
    Command {
        name: "bench dif",
        args: "",
        flags: &[
            flag("rates", "R1,R2,.."),
            CELLS,
            SEED,
            LAW,
            MATERIAL,
            CSV,
            SAFETY,
            JSON,
        ],
    },
    Command {
        name: "bench drop-weight",
        args: "",
        flags: &[
            flag("energies", "E1,E2,.."),
            CELLS,
            flag("size", "MM"),
            SEED,
            LAW,
            MATERIAL,
            SAFETY,
            JSON,
        ],
    },
    Command {
        name: "bench stability",
        args: "",
        flags: &[switch("quick"), flag("out", "DIR"), JSON],
    },
    Command {
        name: "bench calibrate",
        args: "",
        flags: &[
            required("target-bts", "PA"),
            flag("target-ucs", "PA"),
            CELLS,
            RATE,
            SEED,
            LAW,
            MATERIAL,
            flag("out", "FILE"),
            SAFETY,
            JSON,
        ],
    },
];

/// `--cells N` (1 to 1,000,000), or `default`.
fn cells(f: &Flags, default: usize) -> Result<usize, String> {
    let n = f.get::<usize>("cells")?.unwrap_or(default);
    if n == 0 || n > 1_000_000 {
        return Err(format!("--cells must be between 1 and 1000000, got {n}"));
    }
    Ok(n)
}

/// A comma-separated list of positive numbers from flag `name`, or `default`.
fn positive_list(f: &Flags, name: &str, default: &str) -> Result<Vec<f64>, String> {
    f.get::<String>(name)?
        .unwrap_or_else(|| default.into())
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("--{name}: cannot read '{x}'"))
                .and_then(|v| positive(name, v))
        })
        .collect()
}

/// Read the flags every bench shares, in place of the defaults they come with.
fn common(
    f: &Flags,
    cells_: &mut usize,
    seed: &mut u64,
    law: &mut String,
    safety: &mut f64,
) -> Result<(), String> {
    *cells_ = cells(f, *cells_)?;
    if let Some(v) = f.get::<f64>("safety")? {
        *safety = positive("safety", v)?;
    }
    if let Some(v) = f.get::<u64>("seed")? {
        *seed = v;
    }
    if let Some(v) = f.get::<String>("law")? {
        *law = v;
    }
    Ok(())
}

/// Run `conecrusher bench NAME [flags]`.
pub fn run(args: &[String]) -> Result<(), String> {
    let names = || {
        BENCHES
            .iter()
            .map(|c| c.name.trim_start_matches("bench "))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (kind, rest) = args
        .split_first()
        .ok_or_else(|| format!("bench needs a name: {}", names()))?;
    let spec = BENCHES
        .iter()
        .find(|c| {
            c.name
                .trim_start_matches("bench ")
                .split('|')
                .any(|n| n == kind)
        })
        .ok_or_else(|| format!("unknown bench '{kind}' ({})", names()))?;
    let f = spec.parse(rest)?;
    let json = f.has("json");
    match kind.as_str() {
        "stability" => super::stability_cmd::run(&f, json),
        "impact" => {
            let mut o = ImpactOptions {
                material: material(&f)?,
                ..ImpactOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            if let Some(v) = f.get::<f64>("speed")? {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(format!("--speed must be ≥ 0 m/s, got {v}"));
                }
                o.speed = v;
            }
            if let Some(v) = f.get::<f64>("size")? {
                o.size = positive("size", v)? * 1e-3;
            }
            o.out = f.get::<String>("out")?.map(PathBuf::from);
            if let Some(v) = f.get::<f64>("origin")? {
                if !v.is_finite() {
                    return Err(format!("--origin must be a finite distance in m, got {v}"));
                }
                o.origin_m = v;
            }
            if let Some(b) = f.get::<String>("backend")? {
                let choice: conecrusher::crusher::BackendChoice = b.parse()?;
                let v = conecrusher::bench::impact::run_impact_on(&o, choice)?;
                if json {
                    say!("{v}");
                } else {
                    say!(
                        "impact on {} ({}): {} cells, {} steps in {:.2} s ({:.3e} cell-steps/s), {} broken nodes, {} fragments{}",
                        v["backend"].as_str().unwrap_or("?"),
                        v["adapter"].as_str().unwrap_or("no adapter"),
                        v["cells"],
                        v["steps"],
                        v["wall_s"].as_f64().unwrap_or(0.0),
                        v["cell_steps_per_s"].as_f64().unwrap_or(0.0),
                        v["broken_nodes"],
                        v["fragments"],
                        v["backend_note"].as_str().map(|n| format!("\n{n}")).unwrap_or_default()
                    );
                }
                return Ok(());
            }
            let r = run_impact(&o)?;
            emit(json, &r, || {
                say!(
                    "impact: {} cells, {} bonds, {} steps of {:.3e} s in {:.2} s ({:.3e} cell-steps/s)\n\
                     energy in {:.4e} J (kinetic) + {:.3e} J (gravity); out: kinetic {:.4e}, elastic {:.3e}, bond {:.4e}, contact {:.4e}, damping {:.4e}; error {:.2e}\n\
                     {} fragments, largest {:.1}% of the mass",
                    r.cells,
                    r.bonds,
                    r.steps,
                    r.dt_s,
                    r.wall_s,
                    r.cell_steps_per_s,
                    r.kinetic_in_j,
                    r.gravity_work_j,
                    r.kinetic_out_j,
                    r.elastic_j,
                    r.dissipated_bond_j,
                    r.dissipated_contact_j,
                    r.dissipated_damping_j,
                    r.energy_error_rel,
                    r.fragments,
                    100.0 * r.largest_fragment_mass_fraction
                );
            })
        }
        "gpu-step" => {
            let mut o = conecrusher::bench::gpu_step::GpuStepOptions::default();
            if let Some(v) = f.get::<usize>("cells")? {
                o.cells = v;
            }
            if let Some(v) = f.get::<usize>("rocks")? {
                o.rocks = v;
            }
            if let Some(v) = f.get::<u64>("steps")? {
                o.steps = v;
            }
            if let Some(v) = f.get::<String>("law")? {
                o.law = v;
            }
            if let Some(v) = f.get::<u64>("seed")? {
                o.seed = v;
            }
            let r = conecrusher::bench::gpu_step::run_gpu_step(&o)?;
            emit(json, &r, || {
                say!(
                    "engine step ({}), {} rocks, {} cells / {} nodes × {} steps: CPU {:.3e} cell-steps/s, GPU {:.3e} cell-steps/s ({:.2}×) on {}, {:.0} device bytes per cell",
                    r.law, r.rocks, r.cells, r.nodes, r.steps, r.cpu_cell_steps_per_s, r.gpu_cell_steps_per_s, r.speedup, r.adapter, r.device_bytes_per_cell
                );
            })
        }
        "gpu-bonds" => {
            let mut o = conecrusher::bench::gpu_bonds::GpuBondOptions::default();
            if let Some(v) = f.get::<usize>("nodes")? {
                o.nodes = v;
            }
            if let Some(v) = f.get::<u32>("steps")? {
                o.steps = v;
            }
            if let Some(v) = f.get::<String>("law")? {
                o.law = v;
            }
            let r = conecrusher::bench::gpu_bonds::run_gpu_bonds(&o)?;
            emit(json, &r, || {
                say!(
                    "bond laws ({}), {} nodes × {} steps: CPU {:.3e} updates/s, GPU {:.3e} updates/s ({:.2}×) on {}, {} device bytes per node",
                    r.law, r.nodes, r.steps, r.cpu_updates_per_s, r.gpu_updates_per_s, r.speedup, r.adapter, r.device_bytes_per_node
                );
            })
        }
        "tension" => {
            let mut o = TensionOptions {
                material: material(&f)?,
                ..TensionOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            if let Some(v) = f.get::<f64>("rate")? {
                o.rate = positive("rate", v)?;
            }
            o.csv = f.get::<String>("csv")?.map(PathBuf::from);
            o.guided = f.has("guided");
            let r = run_tension(&o)?;
            emit(json, &r, || {
                say!(
                    "tension ({}): {} cells, peak {:.3} MPa, E {:.2} GPa, dissipated {:.4e} J over {:.3e} m² = {:.2} J/m², {} steps in {:.2} s",
                    r.law,
                    r.cells,
                    r.peak_stress_pa / 1e6,
                    r.youngs_modulus_pa / 1e9,
                    r.dissipated_j,
                    r.area_m2,
                    r.fracture_energy_j_per_m2,
                    r.steps,
                    r.wall_s
                );
                if r.fracture_nodes > 0 {
                    say!(
                        "  broken nodes spent {:.6} of the G_c of their onset mix ({} nodes)",
                        r.fracture_spent_over_owed,
                        r.fracture_nodes
                    );
                }
            })
        }
        "brazilian" | "ucs" => {
            let mut o = PlatenOptions {
                material: material(&f)?,
                ..PlatenOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            if let Some(v) = f.get::<f64>("rate")? {
                o.rate = positive("rate", v)?;
            }
            let csv = f.get::<String>("csv")?.map(PathBuf::from);
            if kind == "brazilian" {
                let r = run_brazilian(&o, csv.as_deref())?;
                emit(json, &r, || {
                    say!(
                        "brazilian ({}): {} cells, BTS {:.3} MPa (peak {:.1} N), {} steps in {:.2} s",
                        r.law,
                        r.cells,
                        r.tensile_strength_pa / 1e6,
                        r.peak_force_n,
                        r.steps,
                        r.wall_s
                    )
                })
            } else {
                let r = run_ucs(&o, csv.as_deref())?;
                emit(json, &r, || {
                    say!(
                        "ucs ({}): {} cells, UCS {:.2} MPa, E {:.2} GPa, {} steps in {:.2} s",
                        r.law,
                        r.cells,
                        r.ucs_pa / 1e6,
                        r.youngs_modulus_pa / 1e9,
                        r.steps,
                        r.wall_s
                    )
                })
            }
        }
        "dif" => {
            let mut o = TensionOptions {
                material: material(&f)?,
                law: "viscoplastic".into(),
                ..TensionOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            let rates = positive_list(&f, "rates", "1,10,30,100")?;
            let csv = f.get::<String>("csv")?.map(PathBuf::from);
            let r = run_dif(&o, &rates, csv.as_deref())?;
            emit(json, &r, || {
                for p in &r.points {
                    say!(
                        "dif ({}): rate {:.3e} 1/s, peak {:.3} MPa, DIF {:.3}",
                        r.law,
                        p.rate_per_s,
                        p.peak_stress_pa / 1e6,
                        p.dif
                    );
                }
            })
        }
        "calibrate" => {
            let mut o = PlatenOptions {
                material: material(&f)?,
                ..PlatenOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            if let Some(v) = f.get::<f64>("rate")? {
                o.rate = positive("rate", v)?;
            }
            let bts = positive(
                "target-bts",
                f.get::<f64>("target-bts")?
                    .ok_or("calibrate needs --target-bts PA")?,
            )?;
            let ucs = f.get::<f64>("target-ucs")?;
            let r = calibrate(&o, bts, ucs)?;
            if let Some(path) = f.get::<String>("out")? {
                let text = serde_json::to_string_pretty(&r.material).map_err(|e| e.to_string())?;
                std::fs::write(&path, text + "\n")
                    .map_err(|e| format!("cannot write {path}: {e}"))?;
            }
            emit(json, &r, || {
                say!(
                    "calibrated in {} rounds: bond tensile {:.3} MPa, shear {:.3} MPa; BTS {:.3} MPa{}",
                    r.rounds.len(),
                    r.material.tensile_strength / 1e6,
                    r.material.shear_strength / 1e6,
                    r.bts_pa / 1e6,
                    r.ucs_pa.map(|u| format!(", UCS {:.1} MPa, UCS/BTS {:.1}", u / 1e6, u / r.bts_pa)).unwrap_or_default()
                );
            })
        }
        "drop-weight" => {
            let mut o = ImpactOptions {
                material: material(&f)?,
                size: 0.03,
                ..ImpactOptions::default()
            };
            common(&f, &mut o.cells, &mut o.seed, &mut o.law, &mut o.safety)?;
            if let Some(v) = f.get::<f64>("size")? {
                o.size = positive("size", v)? * 1e-3;
            }
            let energies = positive_list(&f, "energies", "0.1,0.25,1.0,2.5")?;
            let r = run_drop_weight(&o, &energies)?;
            emit(json, &r, || {
                for p in &r.points {
                    say!(
                        "drop-weight: Ecs {:.3} kWh/t: t10 {:.1}% (t4 {:.1}%, t2 {:.1}%), {} fragments",
                        p.ecs_kwh_t, p.t10, p.t4, p.t2, p.fragments
                    );
                }
                say!("fit: A {:.1}, b {:.3}, A×b {:.1}", r.a, r.b, r.a_times_b);
            })
        }
        other => Err(format!("unknown bench '{other}' ({})", names())),
    }
}
