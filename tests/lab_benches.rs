//! The impact and tension benches against conservation laws and the material's own numbers.

use conecrusher::bench::impact::{run_impact, ImpactOptions};
use conecrusher::bench::tension::{run_tension, TensionOptions};
use conecrusher::dem::Material;

#[test]
fn impact_bench_closes_its_energy_balance() {
    for (speed, law) in [
        (5.0, "linear-softening"),
        (20.0, "linear-softening"),
        (20.0, "brittle"),
    ] {
        let r = run_impact(&ImpactOptions {
            cells: 60,
            speed,
            law: law.into(),
            ..ImpactOptions::default()
        })
        .unwrap();
        assert!(
            r.energy_error_rel < 0.01,
            "{law} at {speed} m/s: energy error {}",
            r.energy_error_rel
        );
        assert!(r.kinetic_out_j < r.kinetic_in_j + r.gravity_work_j);
        assert!(r.volume_error_rel < 1e-9);
    }
}

#[test]
fn faster_impact_breaks_more_bonds() {
    let run = |speed| {
        run_impact(&ImpactOptions {
            cells: 60,
            speed,
            ..ImpactOptions::default()
        })
        .unwrap()
    };
    let (slow, fast) = (run(2.0), run(30.0));
    assert!(fast.broken_nodes > slow.broken_nodes);
    assert!(fast.dissipated_bond_j > slow.dissipated_bond_j);
}

#[test]
fn same_seed_gives_bit_identical_results_with_any_thread_count() {
    let o = ImpactOptions {
        cells: 40,
        speed: 15.0,
        ..ImpactOptions::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_impact(&o).unwrap())
    };
    let (a, b, c) = (run(1), run(2), run(2));
    for r in [&b, &c] {
        assert_eq!(a.steps, r.steps);
        assert_eq!(a.broken_nodes, r.broken_nodes);
        assert_eq!(a.kinetic_out_j.to_bits(), r.kinetic_out_j.to_bits());
        assert_eq!(a.dissipated_bond_j.to_bits(), r.dissipated_bond_j.to_bits());
        assert_eq!(
            a.dissipated_contact_j.to_bits(),
            r.dissipated_contact_j.to_bits()
        );
    }
}

#[test]
fn intact_rock_modulus_is_within_15_percent_of_e() {
    let m = Material::granite();
    let r = run_tension(&TensionOptions {
        cells: 120,
        ..TensionOptions::default()
    })
    .unwrap();
    let rel = (r.youngs_modulus_pa - m.youngs_modulus).abs() / m.youngs_modulus;
    assert!(
        rel < 0.15,
        "apparent E {} Pa vs {} Pa",
        r.youngs_modulus_pa,
        m.youngs_modulus
    );
    assert!(r.separated);
    // The specimen fails near the bond strength (a lattice fails below its bond strength).
    assert!(r.peak_stress_pa < m.tensile_strength && r.peak_stress_pa > 0.4 * m.tensile_strength);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    assert!(run_impact(&ImpactOptions {
        speed: f64::NAN,
        ..ImpactOptions::default()
    })
    .is_err());
    assert!(run_impact(&ImpactOptions {
        law: "glue".into(),
        cells: 10,
        ..ImpactOptions::default()
    })
    .unwrap_err()
    .contains("unknown bond law"));
    assert!(run_tension(&TensionOptions {
        rate: -1.0,
        ..TensionOptions::default()
    })
    .is_err());
}

#[test]
fn compression_is_far_stronger_than_indirect_tension() {
    use conecrusher::bench::brazilian::run_brazilian;
    use conecrusher::bench::platens::PlatenOptions;
    use conecrusher::bench::ucs::run_ucs;
    let o = PlatenOptions {
        cells: 60,
        rate: 5.0,
        ..PlatenOptions::default()
    };
    let bts = run_brazilian(&o, None).unwrap().tensile_strength_pa;
    let ucs = run_ucs(&o, None).unwrap().ucs_pa;
    let sigma = Material::granite().tensile_strength;
    // A Brazilian disc fails in tension across its loaded diameter: near the bond strength.
    assert!(bts > 0.3 * sigma && bts < 1.5 * sigma, "BTS {bts} Pa");
    // Rock is many times stronger in compression (granite UCS/BTS ≈ 20; bonded sphere models
    // typically reach only 3–5).
    assert!(ucs > 8.0 * bts, "UCS {ucs} Pa vs BTS {bts} Pa");
}

#[test]
fn viscoplastic_dynamic_increase_factor_rises_with_strain_rate() {
    use conecrusher::bench::dif::run_dif;
    let dir = std::env::temp_dir().join(format!("cc_dif_{}", std::process::id()));
    let csv = dir.join("dif.csv");
    let base = TensionOptions {
        cells: 60,
        law: "viscoplastic".into(),
        ..TensionOptions::default()
    };
    let r = run_dif(&base, &[1.0, 30.0, 300.0], Some(&csv)).unwrap();
    let difs: Vec<f64> = r.points.iter().map(|p| p.dif).collect();
    assert!(difs.windows(2).all(|w| w[1] > w[0]), "{difs:?}");
    assert!(difs[2] > 1.2, "{difs:?}");
    // Inertia alone raises the peak too; the crack viscosity must add to it.
    let plain = run_dif(
        &TensionOptions {
            law: "linear-softening".into(),
            ..base.clone()
        },
        &[1.0, 300.0],
        None,
    )
    .unwrap();
    assert!(
        difs[2] > plain.points[1].dif,
        "{difs:?} vs {:?}",
        plain.points
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 4);
    assert!(text.starts_with("rate_per_s,peak_stress_pa,dif"));
}

#[test]
fn weak_grain_boundaries_lower_the_tensile_peak_and_only_boundary_bonds_are_weakened() {
    use conecrusher::bench::template;
    use conecrusher::rock::HullSpec;
    let t = template(
        &HullSpec::Box {
            size: conecrusher::geom::V3::new(0.02, 0.02, 0.04),
        },
        120,
        1,
    )
    .unwrap();
    let grain = t.grains(8);
    let grains = grain
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    assert_eq!(grains, 15);
    let boundary = t.bonds.iter().filter(|b| grain[b.i] != grain[b.j]).count();
    assert!(boundary > 0 && boundary < t.bonds.len());
    let run = |factor: f64| {
        let m = Material {
            cells_per_grain: Some(8),
            grain_boundary_strength_factor: factor,
            ..Material::granite()
        };
        run_tension(&TensionOptions {
            cells: 120,
            material: m,
            ..TensionOptions::default()
        })
        .unwrap()
    };
    // In an instance, exactly the boundary faces carry the reduced strength.
    let m = Material {
        cells_per_grain: Some(8),
        grain_boundary_strength_factor: 0.4,
        ..Material::granite()
    };
    let spec = HullSpec::Box {
        size: conecrusher::geom::V3::new(0.02, 0.02, 0.04),
    };
    let (e, t2) = conecrusher::bench::specimen(
        &spec,
        120,
        1,
        "linear-softening",
        0.5,
        &m,
        nalgebra::UnitQuaternion::identity(),
    )
    .unwrap();
    for (f, b) in t2.bonds.iter().enumerate() {
        let want = if grain[b.i] != grain[b.j] { 0.4 } else { 1.0 } * m.tensile_strength;
        assert!((e.bonds.face_strength_n[f] - want).abs() < 1e-6 * want);
    }
    let (strong, weak) = (run(1.0), run(0.4));
    assert!(
        weak.peak_stress_pa < 0.9 * strong.peak_stress_pa,
        "{} vs {}",
        weak.peak_stress_pa,
        strong.peak_stress_pa
    );
}

#[test]
fn calibrated_material_file_hits_the_target_bts() {
    use conecrusher::bench::brazilian::run_brazilian;
    use conecrusher::bench::calibrate::calibrate;
    use conecrusher::bench::platens::PlatenOptions;
    let o = PlatenOptions {
        cells: 60,
        rate: 5.0,
        ..PlatenOptions::default()
    };
    let target = 12e6;
    let r = calibrate(&o, target, None).unwrap();
    // Write, read back and rerun the Brazilian test with the calibrated file.
    let path = std::env::temp_dir().join(format!("cc_cal_{}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string_pretty(&r.material).unwrap()).unwrap();
    let m = Material::from_file(&path).unwrap();
    let bts = run_brazilian(
        &PlatenOptions {
            material: m,
            ..o.clone()
        },
        None,
    )
    .unwrap()
    .tensile_strength_pa;
    assert!((bts - target).abs() / target < 0.05, "BTS {bts} Pa");
    assert!(calibrate(&o, -1.0, None).is_err());
}

#[test]
fn drop_weight_t10_grows_with_energy_and_saturates() {
    use conecrusher::bench::drop_weight::run_drop_weight;
    let o = ImpactOptions {
        cells: 100,
        size: 0.03,
        ..ImpactOptions::default()
    };
    let r = run_drop_weight(&o, &[0.05, 0.2, 1.0, 3.0]).unwrap();
    let t: Vec<f64> = r.points.iter().map(|p| p.t10).collect();
    assert!(t.windows(2).all(|w| w[1] >= w[0]), "{t:?}");
    assert!(t[3] > t[0]);
    // Saturation: the last tripling of energy adds less than the first quadrupling did.
    assert!(t[3] - t[2] < t[1] - t[0], "{t:?}");
    assert!(r.a > 0.0 && r.b > 0.0);
}

/// Fracture energy against resolution in direct tension (50 and 200 cells). The brittle law
/// releases σ̄² l / 2k_n per node (eq. 10), so its energy per crack area falls as the cells
/// get finer. The regularized law (linear softening, G_II = G_I so that every failed node
/// owes G_I whatever its mode) dissipates G_I on the crack's faces at both resolutions: within
/// 10% of G_I and within 5% of each other (measured 53.6 and 54.7 J/m²). The damage spread
/// beside the crack (20% and 34% of the total) is reported, not asserted: this granite's
/// process zone E G / σ̄² ≈ 21 mm is as wide as the 20 mm specimen (the guided test below
/// takes it away).
#[test]
fn crack_faces_dissipate_g_at_any_resolution_and_the_brittle_law_does_not() {
    let per_crack = |law: &str, cells: usize, m: Material| {
        let r = run_tension(&TensionOptions {
            cells,
            law: law.into(),
            material: m,
            ..TensionOptions::default()
        })
        .unwrap();
        assert!(r.separated, "{law} {cells}");
        (
            r.dissipated_j / r.crack_area_m2,
            r.crack_faces_dissipated_j / r.crack_area_m2,
        )
    };
    let g = Material::granite();
    let (b50, _) = per_crack("brittle", 50, g.clone());
    let (b200, _) = per_crack("brittle", 200, g.clone());
    assert!(b200 < 0.8 * b50, "brittle: {b50} → {b200} J/m²");
    let even = Material {
        fracture_energy_ii: Some(g.fracture_energy_i),
        ..g.clone()
    };
    let (_, s50) = per_crack("linear-softening", 50, even.clone());
    let (_, s200) = per_crack("linear-softening", 200, even);
    let gi = g.fracture_energy_i;
    for s in [s50, s200] {
        assert!(
            (s - gi).abs() < 0.1 * gi,
            "crack faces {s} J/m² vs G_I {gi}"
        );
    }
    assert!((s200 - s50).abs() < 0.05 * s50, "{s50} → {s200} J/m²");
}

/// Mesh objectivity of the whole dissipation, crack guided to the mid-plane (`--guided`: the
/// bulk's bonds 10× stronger, so it stays elastic and only the crack dissipates), for every
/// regularized law at 50, 200 and 800 cells. The material's mode does not matter (G_II = G_I,
/// τ̄ = σ̄), so every node owes G_I: the energy dissipated per crack area is G_I within 5% at
/// each resolution and within 2% across them (and, the envelope fixed at onset, within 1%).
/// Measured: linear softening 50.00 / 50.03 / 50.01 J/m², sda-linear 50.00 / 50.02 / 50.00,
/// sda-exponential 49.94 / 49.91 / 49.99, viscoplastic with a tenth of the granite's crack
/// viscosity 50.15 / 50.24 / 50.29 (at the full s_d = 1.5e6 Pa·s/m the viscous overstress
/// adds 3–5% at this 1/s, a rate effect: 51.4 / 52.0 / 52.7). The material is
/// mode-blind because with the granite's G_II = 5 G_I the crack's inclined faces owe a mixed
/// G_c between the two, which G_I cannot check (VALIDATION.md).
#[test]
fn guided_cracks_dissipate_g_i_per_crack_area_at_every_resolution_with_every_regularized_law() {
    let g = Material::granite();
    let even = Material {
        fracture_energy_ii: Some(g.fracture_energy_i),
        shear_strength: g.tensile_strength,
        viscosity: 0.1 * g.viscosity,
        ..g.clone()
    };
    let gi = g.fracture_energy_i;
    for law in [
        "linear-softening",
        "sda-linear",
        "sda-exponential",
        "viscoplastic",
    ] {
        let per: Vec<f64> = [50, 200, 800]
            .iter()
            .map(|&cells| {
                let r = run_tension(&TensionOptions {
                    cells,
                    law: law.into(),
                    material: even.clone(),
                    guided: true,
                    ..TensionOptions::default()
                })
                .unwrap();
                assert!(r.separated && r.guided, "{law} {cells}");
                assert!(
                    r.diffuse_dissipated_j < 1e-3 * r.dissipated_j,
                    "{law} {cells}: the guided bulk damaged"
                );
                r.dissipated_j / r.crack_area_m2
            })
            .collect();
        eprintln!("{law}: {per:?} J/m² per crack area");
        for &s in &per {
            assert!((s - gi).abs() < 0.05 * gi, "{law}: {s} J/m² vs G_I {gi}");
            // Every law keeps its onset's envelope, so each node's path encloses G_c however
            // its mix turns after onset: within 0.6% (within 3.5% when the envelope followed
            // each step's mix).
            assert!((s - gi).abs() < 0.01 * gi, "{law}: {s} J/m² vs G_I {gi}");
        }
        let (lo, hi) = per
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
        assert!(hi - lo < 0.02 * lo, "{law}: {per:?}");
    }
}

/// The default granite (G_II = 5 G_I, τ̄ = 3σ̄): the crack's inclined faces fail in mixed mode,
/// so what a crack dissipates per area depends on the mix of its faces, and that mix changes
/// with the cells (VALIDATION.md). Each node must still spend the G_c of its own onset mix:
/// for every regularized law, guided and unguided, at 50 and 200 cells, what the law
/// dissipated on the nodes it broke is Σ G_c(onset mix) × node area within 0.1% (measured:
/// 1 + 2e-6 … 1.7e-5 for linear softening, 1 ± 1e-15 for sda-linear, 1 − 1e-4 for
/// sda-exponential, whose last 1e-4 of G_c is its tail; with the envelope taken from each
/// step's mix the mode-blind granite's crack owed 3.5% over G_I). The viscoplastic law spends
/// its viscous work on top: 1.0–1.1% at 1 /s, between 1 and 1.05 asserted. The brittle law
/// owes nothing and counts no node.
#[test]
fn every_regularized_law_spends_the_fracture_energy_of_its_nodes_onset_mix() {
    let run = |law: &str, cells: usize, guided: bool| {
        let r = run_tension(&TensionOptions {
            cells,
            law: law.into(),
            guided,
            ..TensionOptions::default()
        })
        .unwrap();
        assert!(r.separated, "{law} {cells} guided {guided}");
        r
    };
    for (law, cases) in [
        ("linear-softening", &[(50, false), (200, true)][..]),
        ("sda-linear", &[(50, false), (200, true)][..]),
        ("sda-exponential", &[(50, false), (50, true)][..]),
        ("viscoplastic", &[(50, false), (50, true)][..]),
    ] {
        for &(cells, guided) in cases {
            let r = run(law, cells, guided);
            let ratio = r.fracture_spent_over_owed;
            assert_eq!(ratio, r.fracture_spent_j / r.fracture_owed_j);
            eprintln!(
                "{law} {cells} guided {guided}: {} nodes, spent / owed {ratio}, {} J/m² per crack area",
                r.fracture_nodes, r.dissipated_per_crack_area_j_per_m2
            );
            // The crack's nodes are counted: almost all that was dissipated on its faces.
            assert!(
                r.fracture_nodes > 50,
                "{law} {cells}: {} nodes",
                r.fracture_nodes
            );
            assert!(
                r.fracture_spent_j > 0.95 * r.crack_faces_dissipated_j,
                "{law} {cells}: {} of {} J counted",
                r.fracture_spent_j,
                r.crack_faces_dissipated_j
            );
            if law == "viscoplastic" {
                assert!((1.0..1.05).contains(&ratio), "{law} {cells}: {ratio}");
            } else {
                assert!((ratio - 1.0).abs() < 1e-3, "{law} {cells}: {ratio}");
            }
        }
    }
    let b = run("brittle", 50, false);
    assert_eq!((b.fracture_nodes, b.fracture_owed_j), (0, 0.0));
}
