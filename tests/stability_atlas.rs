//! A corner of the stability atlas (`conecrusher bench stability` runs all of it): one law at
//! 50 cells at the default step and at four times the critical estimate (refused, and past the
//! refusal stopped by the energy guard), the most violent
//! impact, the device 100 km from the origin (lavapipe in CI, as for the other device tests),
//! cells too coarse for the softening laws, the CSS at and beyond the ends of the mantle's
//! travel, and a choked feed. No case may panic, end in a non-finite number or lose
//! mass; each must end the way the atlas says it does.

use conecrusher::bench::stability::{run_atlas, AtlasOptions, Case, Outcome, ENERGY_BOUND, GUARD};

fn find<'a>(cases: &'a [Case], group: &str, name_has: &str) -> &'a Case {
    cases
        .iter()
        .find(|c| c.group == group && c.name.contains(name_has))
        .unwrap_or_else(|| panic!("no {group} case with '{name_has}'"))
}

#[test]
fn a_corner_of_the_atlas_ends_as_each_case_should() {
    let atlas = run_atlas(&AtlasOptions {
        laws: vec!["linear-softening".into()],
        cells: vec![50],
        safeties: vec![0.5, 4.0],
        speeds: vec![50.0],
        origins: vec![1e5],
        ..AtlasOptions::full()
    });
    for c in &atlas.cases {
        assert_ne!(c.outcome, Outcome::Panicked, "{}: {:?}", c.name, c.message);
        assert!(c.energy_error_rel.is_none_or(f64::is_finite), "{}", c.name);
        assert!(
            c.mass_error_kg.is_finite() && c.mass_error_kg <= 1e-12,
            "{}",
            c.name
        );
        assert!(c.wall_s.is_finite());
    }
    let c = &atlas.cases;
    // The default step: finished, within the bound.
    let safe = find(c, "time step", "safety 0.5,");
    assert_eq!(safe.outcome, Outcome::Finished, "{:?}", safe.message);
    assert!(safe.energy_error_rel.unwrap() <= ENERGY_BOUND);
    // Four times the critical estimate: refused before the first step, with the ratio.
    let fast = find(c, "time step", "safety 4,");
    assert_eq!(fast.outcome, Outcome::Stopped);
    let why = fast.message.as_deref().unwrap_or("");
    assert!(
        why.contains("exceeds the estimated critical") && why.contains("4.00×"),
        "{why}"
    );
    // Past the refusal, the runtime energy guard stops it and says why.
    let probe = find(c, GUARD, "safety 4,");
    assert_eq!(probe.outcome, Outcome::Stopped);
    let why = probe.message.as_deref().unwrap_or("");
    assert!(
        why.contains("energy grew") && why.contains("critical"),
        "{why}"
    );
    // 50 m/s: ends either way, but is never wrong.
    let violent = find(c, "impact", "50 m/s");
    assert_ne!(violent.outcome, Outcome::Wrong, "{:?}", violent.message);
    // 100 km from the origin the device's f32 positions cannot resolve the contacts: its
    // energy guard stops the run and says why. Never a wrong answer.
    let far = find(c, "f32", "100000 m");
    assert_eq!(far.outcome, Outcome::Stopped, "{:?}", far.message);
    let why = far.message.as_deref().unwrap_or("");
    assert!(
        why.contains("device run") && why.contains("unstable"),
        "{why}"
    );
    // Cells far coarser than the softening laws can soften: the nodes fail as brittle ones,
    // and the run counts them.
    for law in ["linear-softening", "sda-exponential"] {
        let coarse = find(c, "snap-back", law);
        assert!(coarse.coarse_nodes > 0, "{law}: no coarse nodes counted");
        assert_ne!(
            coarse.outcome,
            Outcome::Wrong,
            "{law}: {:?}",
            coarse.message
        );
    }
    // The CSS at the ends of the travel runs; beyond them it is refused with the range.
    assert_eq!(find(c, "CSS", "smallest").outcome, Outcome::Finished);
    assert_eq!(find(c, "CSS", "largest").outcome, Outcome::Finished);
    for beyond in ["below the travel", "above the travel"] {
        let b = find(c, "CSS", beyond);
        assert_eq!(b.outcome, Outcome::Stopped, "{beyond}");
        assert!(
            b.message.as_deref().unwrap_or("").contains("CSS"),
            "{:?}",
            b.message
        );
    }
    // A feed far above capacity chokes, the run says so and keeps its mass.
    let choke = find(c, "feed", "choked");
    assert_eq!(choke.outcome, Outcome::Finished, "{:?}", choke.message);
    assert!(choke.message.as_deref().unwrap_or("").contains("choked"));
}
