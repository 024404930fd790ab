//! Whole rocks and refinement in the crusher (`crusher::resolution`): nothing is lost, a
//! refinement that is refused everywhere is today's crumbling to fines, a run with whole
//! rocks is fed the rocks of the run without and their cells get the same strengths, bad
//! settings are refused with a message, and the device hands such a scene to the CPU with
//! the reason.

use conecrusher::crusher::{BackendChoice, Crusher, Scene};

fn run(mut s: Scene, t: f64) -> Crusher {
    s.output.snapshot_interval_s = 0.0;
    let mut c = Crusher::new(s).unwrap();
    c.advance_to(t).unwrap();
    c
}

/// The lab scene with cells that crumble easily (a twentieth of the default overlap), so that
/// crumbling happens within a short run.
fn crumbly() -> Scene {
    let mut s = Scene::lab();
    s.fidelity.crumble_overlap = 0.0075;
    s
}

#[test]
fn whole_rocks_and_refined_cells_keep_every_kilogram() {
    let mut s = crumbly();
    s.fidelity.whole_rocks = true;
    s.fidelity.refine_into = 8;
    s.fidelity.min_fragment_mm = Some(1.0);
    let c = run(s, 0.6);
    let r = c.summary(1.0);
    eprintln!(
        "whole {} swapped {} refined {} refused {} fines {:.4} kg of {:.4} kg product, swap energy {:.3e} J",
        r.rocks_whole_fed, r.rocks_swapped, r.cells_refined, r.refinements_refused, r.fines_kg,
        r.product_kg, r.swap_energy_j
    );
    assert!(
        r.rocks_whole_fed > 0 && r.rocks_swapped > 0,
        "rocks travelled whole and swapped"
    );
    assert!(r.cells_refined > 0, "cells were refined");
    assert_eq!(r.lost_kg, 0.0);
    assert!(
        r.mass_balance_error_kg.abs() < 1e-12 * r.fed_kg.max(1e-9),
        "{}",
        r.mass_balance_error_kg
    );
    assert!(r.power_kw.is_finite() && r.p80_mm.is_finite());
    // The swaps' elastic energy is in the ledger, whose balance stays closed.
    let e = &c.engine.energy;
    assert_eq!(e.swapped, r.swap_energy_j);
    assert!(e.gain().abs() <= c.engine.config.energy_tolerance * e.scale);
}

#[test]
fn refinement_refused_everywhere_is_crumbling_to_fines() {
    let plain = run(crumbly(), 0.5);
    let mut s = crumbly();
    s.fidelity.refine_into = 8;
    // No sub-cell of a lab rock is this large: every crumbling cell is refused.
    s.fidelity.min_fragment_mm = Some(50.0);
    let refused = run(s, 0.5);
    let (a, b) = (plain.summary(1.0), refused.summary(1.0));
    assert!(a.fines_kg > 0.0, "cells crumbled");
    assert_eq!(b.cells_refined, 0);
    assert!(b.refinements_refused > 0);
    assert_eq!(a.fines_kg, b.fines_kg);
    assert_eq!(a.product_kg, b.product_kg);
    assert_eq!(plain.engine.bodies.pos, refused.engine.bodies.pos);
}

/// The strengths of rock `rock`'s bond faces, sorted.
fn strengths(c: &Crusher, rock: u32) -> Vec<f64> {
    let (b, bo) = (&c.engine.bodies, &c.engine.bonds);
    let mut s: Vec<f64> = (0..bo.face_count())
        .filter(|&f| b.rock[bo.face_bodies[f].0 as usize] == rock)
        .map(|f| bo.face_strength_n[f])
        .collect();
    s.sort_by(f64::total_cmp);
    s
}

#[test]
fn whole_rocks_are_fed_as_the_rocks_without_and_get_their_strengths() {
    let t = 0.25;
    let plain = run(Scene::lab(), t);
    let mut s = Scene::lab();
    s.fidelity.whole_rocks = true;
    let whole = run(s, t);
    let (a, b) = (plain.summary(1.0), whole.summary(1.0));
    eprintln!(
        "fed {:.6} / {:.6} kg, {} rocks whole, {} swapped",
        a.fed_kg, b.fed_kg, b.rocks_whole_fed, b.rocks_swapped
    );
    assert!(b.rocks_swapped > 0, "a whole rock was swapped by {t} s");
    assert_eq!(a.fed_kg, b.fed_kg, "the same rocks fed");
    // Every rock swapped in the one run has the strengths the other gave it at release.
    let swapped: std::collections::BTreeSet<u32> = (0..whole.engine.bonds.face_count())
        .map(|f| whole.engine.bodies.rock[whole.engine.bonds.face_bodies[f].0 as usize])
        .collect();
    let mut compared = 0;
    for rock in swapped {
        let (x, y) = (strengths(&plain, rock), strengths(&whole, rock));
        if x.len() == y.len() {
            assert_eq!(x, y, "rock {rock}");
            compared += 1;
        }
    }
    assert!(compared > 0, "no rock kept all its faces in both runs");
}

#[test]
fn bad_resolution_settings_are_refused_with_a_message() {
    let with = |f: &dyn Fn(&mut Scene)| {
        let mut s = Scene::lab();
        f(&mut s);
        s.validate().err().unwrap_or_default()
    };
    assert!(with(&|s| s.fidelity.refine_into = 8).contains("min_fragment_mm"));
    assert!(with(&|s| {
        s.fidelity.refine_into = 1;
        s.fidelity.min_fragment_mm = Some(1.0);
    })
    .contains("refine_into"));
    assert!(with(&|s| {
        s.fidelity.refine_into = 8;
        s.fidelity.min_fragment_mm = Some(-1.0);
    })
    .contains("min_fragment_mm"));
    assert!(with(&|s| s.fidelity.swap_load_fraction = 0.0).contains("swap_load_fraction"));
    assert!(with(&|s| s.fidelity.swap_load_fraction = f64::NAN).contains("swap_load_fraction"));
    assert!(with(&|_| {}).is_empty());
}

#[test]
fn the_device_hands_whole_rocks_and_refinement_to_the_cpu_with_the_reason() {
    for (whole, refine, words) in [
        (true, 0, "swaps whole rocks"),
        (false, 8, "refines crumbling cells"),
    ] {
        let mut s = Scene::lab();
        s.fidelity.whole_rocks = whole;
        s.fidelity.refine_into = refine;
        s.fidelity.min_fragment_mm = Some(1.0);
        let mut c = Crusher::new(s).unwrap();
        for choice in [BackendChoice::Gpu, BackendChoice::Auto] {
            let sel = c.choose_backend(choice).clone();
            assert_eq!(sel.backend, "cpu");
            let note = sel.note.unwrap_or_default();
            assert!(note.contains(words) && note.contains("CPU"), "{note}");
        }
        assert!(c.choose_backend(BackendChoice::Cpu).note.is_none());
    }
}
