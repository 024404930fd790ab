//! A rock is one body until it is loaded: a whole rock (its hull) set on a plate stays one
//! body, and the same rock under a platen is swapped for its bonded cells before any bond
//! fails, with the force–displacement curve of the always-bonded rock up to the peak.

use conecrusher::bench::platens::{squeeze, PlatenOptions, PlatenRun};
use conecrusher::bench::{bench_engine, template};
use conecrusher::dem::swap::{splitting_load, SWAP_LOAD_FRACTION};
use conecrusher::dem::walls::Wall;
use conecrusher::dem::Material;
use conecrusher::geom::V3;
use conecrusher::rng::Rng;
use conecrusher::rock::HullSpec;
use conecrusher::rock::{RockTemplate, Seeding};
use nalgebra::UnitQuaternion;

fn platen(whole_until: Option<f64>) -> PlatenRun {
    let o = PlatenOptions {
        cells: 24,
        rate: 5.0,
        whole_until,
        travel_max: Some(3e-3),
        ..PlatenOptions::default()
    };
    squeeze(&HullSpec::irregular(0.05), UnitQuaternion::identity(), &o).expect("platen run")
}

/// The force of `run` at approach `x` (m), linear between its samples.
fn force_at(run: &PlatenRun, x: f64) -> f64 {
    let c = &run.curve;
    for w in c.windows(2) {
        if w[0][1] <= x && x <= w[1][1] {
            let f = (x - w[0][1]) / (w[1][1] - w[0][1]).max(1e-300);
            return w[0][2] + f * (w[1][2] - w[0][2]);
        }
    }
    c.last().map_or(0.0, |r| r[2])
}

#[test]
fn a_whole_rock_under_a_platen_swaps_before_any_bond_fails_and_follows_the_bonded_curve() {
    let bonded = platen(None);
    let whole = platen(Some(SWAP_LOAD_FRACTION));
    let swap = whole.swap_approach.expect("the whole rock was swapped");
    let first_break = bonded.first_break_approach.expect("the bonded rock broke");
    eprintln!(
        "bonded: peak {:.1} N at {:.3e} m, first break at {:.3e} m; whole: swap at {:.3e} m, \
         peak {:.1} N at {:.3e} m",
        bonded.peak_force,
        bonded.approach_at_peak,
        first_break,
        swap,
        whole.peak_force,
        whole.approach_at_peak
    );
    assert!(
        swap < first_break,
        "swap at {swap} m, first break at {first_break} m"
    );
    assert!(
        whole.first_break_approach.is_none_or(|b| b > swap),
        "no bond broke before the swap"
    );
    // The curves to the bonded peak, sample by sample, against the bonded peak force.
    let mut worst = 0.0f64;
    for r in bonded
        .curve
        .iter()
        .filter(|r| r[1] <= bonded.approach_at_peak)
    {
        worst = worst.max((force_at(&whole, r[1]) - r[2]).abs() / bonded.peak_force);
    }
    eprintln!(
        "largest force difference to the peak: {:.2} % of the peak",
        100.0 * worst
    );
    assert!(
        worst < 0.05,
        "curves differ by {:.1} % of the peak",
        100.0 * worst
    );
    let peak = (whole.peak_force - bonded.peak_force).abs() / bonded.peak_force;
    assert!(peak < 0.05, "peaks differ by {:.1} %", 100.0 * peak);
}

#[test]
fn a_whole_rock_set_gently_on_a_plate_stays_one_body() {
    let t = template(&HullSpec::irregular(0.05), 24, 1).unwrap();
    let one = RockTemplate::build(&t.hull, 1, Seeding::default(), &mut Rng::new(1)).unwrap();
    let mut e = bench_engine("linear-softening", 0.5, &Material::granite()).unwrap();
    e.config.gravity = V3::new(0.0, 0.0, -9.81);
    let hull = e.register_whole(&one, &t);
    let lowest = one
        .hull
        .vertices
        .iter()
        .map(|v| v.z)
        .fold(f64::INFINITY, f64::min);
    e.add_wall(Wall::plane("plate", V3::zeros(), V3::z()));
    // Set down from 0.1 mm above the plate.
    let zero = V3::zeros();
    let pos = V3::new(0.0, 0.0, -lowest + 1e-4);
    let rot = nalgebra::UnitQuaternion::identity();
    e.spawn_rock(&one, hull, pos, rot, 1.0, zero, zero, &mut Rng::new(0))
        .unwrap();
    let mut most = 0.0f64;
    while e.time < 0.5 {
        e.step().unwrap();
        assert!(
            !e.whole_swap_due(0, SWAP_LOAD_FRACTION),
            "swapped at t = {} s",
            e.time
        );
        most = most.max(e.through_force(0));
    }
    let weight = e.bodies.mass[0] * 9.81;
    // It stays on the plate, neither through it nor off it.
    let shape = &e.shapes.shapes[e.bodies.shape[0] as usize];
    let lowest_now = shape
        .poly
        .vertices
        .iter()
        .map(|v| (e.bodies.pos[0] + e.bodies.quat[0] * v).z)
        .fold(f64::INFINITY, f64::min);
    // (An irregular rock set on a vertex rocks for a while before it settles: that is why
    // its lowest point is checked, not its centroid.)
    assert!(lowest_now.abs() < 1e-4, "lowest point at z {lowest_now} m");
    let r_eq = e.shapes.shapes[e.bodies.shape[0] as usize].r_eq;
    let swap = SWAP_LOAD_FRACTION * splitting_load(r_eq, e.material.tensile_strength);
    eprintln!("largest load {most:.2} N, weight {weight:.2} N, swap load {swap:.0} N");
    // The plate carries it: its weight and its landing go through it, far below the swap.
    assert!(
        most > 0.3 * weight,
        "the plate carries the rock ({most} N of {weight} N)"
    );
}
