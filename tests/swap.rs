//! Swapping a body for cells in place (`dem::swap`): a whole rock for its bonded cells and a
//! crumbling cell for its Voronoi sub-cells keep mass, linear and angular momentum and kinetic
//! energy, and the elastic energy a swap adds is booked in the ledger and bounded.

mod common;

use common::refine::{cell_over, refinement};
use conecrusher::bench::{bench_engine, template};
use conecrusher::dem::contact::LEVER_RATIO;
use conecrusher::dem::swap::Swap;
use conecrusher::dem::walls::Wall;
use conecrusher::dem::{Engine, Material};
use conecrusher::geom::V3;
use conecrusher::rng::Rng;
use conecrusher::rock::{HullSpec, RockTemplate, Seeding};
use nalgebra::UnitQuaternion;

/// Mass, momentum, angular momentum about the origin and kinetic energy of the bodies.
fn totals(e: &Engine) -> (f64, V3, V3, f64) {
    let b = &e.bodies;
    let mut out = (0.0, V3::zeros(), V3::zeros(), 0.0);
    for i in 0..b.len() {
        out.0 += b.mass[i];
        out.1 += b.vel[i] * b.mass[i];
        out.2 += b.pos[i].cross(&(b.vel[i] * b.mass[i])) + b.angular_momentum(i);
        out.3 += b.kinetic_energy(i);
    }
    out
}

fn assert_same(a: (f64, V3, V3, f64), b: (f64, V3, V3, f64), what: &str) {
    assert!(
        (a.0 - b.0).abs() <= 1e-14 * a.0,
        "{what}: mass {} vs {}",
        a.0,
        b.0
    );
    assert!(
        (a.1 - b.1).norm() <= 1e-12 * a.1.norm(),
        "{what}: momentum {:?} vs {:?}",
        a.1,
        b.1
    );
    assert!(
        (a.2 - b.2).norm() <= 1e-9 * a.2.norm(),
        "{what}: angular momentum {:?} vs {:?}",
        a.2,
        b.2
    );
    assert!(
        (a.3 - b.3).abs() <= 1e-9 * a.3,
        "{what}: kinetic energy {} vs {}",
        a.3,
        b.3
    );
}

#[test]
fn a_swap_keeps_mass_momentum_angular_momentum_and_kinetic_energy() {
    let t = template(&HullSpec::irregular(0.05), 24, 3).unwrap();
    let one = RockTemplate::build(&t.hull, 1, Seeding::default(), &mut Rng::new(3)).unwrap();
    let mut e = bench_engine("linear-softening", 0.5, &Material::granite()).unwrap();
    let cells = e.register_template(&t);
    let hull = e.register_template(&one);
    let rot = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
    let (pos, vel, spin) = (
        V3::new(0.4, -0.2, 1.3),
        V3::new(0.3, -0.2, 0.1),
        V3::new(5.0, -3.0, 8.0),
    );
    e.spawn_rock(&one, hull, pos, rot, 1.0, vel, spin, &mut Rng::new(0))
        .unwrap();
    let before = totals(&e);
    // The whole rock for its bonded cells.
    let s = Swap {
        body: 0,
        template: &t,
        first_shape: cells,
        frame: one.cells[0].orientation.inverse(),
        bonded: true,
    };
    let out = e.swap(&[s], &mut Rng::new(9)).unwrap();
    assert_eq!((out.replaced, out.cells, e.bodies.len()), (1, 24, 24));
    assert_eq!(e.bonds.face_count(), t.bonds.len());
    assert_same(before, totals(&e), "whole rock → cells");
    // The cells sit where the template puts them: the hull's frame turned by `rot`.
    let c0 = rot * t.cells[0].position + pos;
    assert!(
        (e.bodies.pos[0] - c0).norm() < 1e-9,
        "{:?} vs {c0:?}",
        e.bodies.pos[0]
    );
    // Cell 5 for its own 8 sub-cells, loose.
    let shape = e.bodies.shape[5] as usize;
    let sub = RockTemplate::build(
        &e.shapes.shapes[shape].poly,
        8,
        Seeding::default(),
        &mut Rng::new(4),
    )
    .unwrap();
    let first = e.register_template(&sub);
    let faces = e.bonds.face_count();
    let r = Swap {
        body: 5,
        template: &sub,
        first_shape: first,
        frame: UnitQuaternion::identity(),
        bonded: false,
    };
    let out = e.swap(&[r], &mut Rng::new(9)).unwrap();
    assert_eq!((out.cells, e.bodies.len()), (8, 31));
    assert!(
        e.bonds.face_count() < faces,
        "the refined cell's bonds left with it"
    );
    assert!(
        e.bodies.rock.iter().all(|&k| k == e.bodies.rock[0]),
        "one rock id"
    );
    assert_same(before, totals(&e), "cell → sub-cells");
}

/// A cell of an 8-cell rock pressed into a floor by 5 % of its size, refined into 8 loose
/// sub-cells, their contact levers their parent's (`inherit`) or their own. Returns the
/// engine after the swap, the energy booked, the contact energy before and the bound
/// max k_v · V · δ on what the sub-cells can store.
fn pressed_cell_refined(inherit: bool) -> (Engine, f64, f64, f64) {
    let floor = |e: &mut Engine| {
        e.add_wall(Wall::plane("floor", V3::zeros(), V3::z()));
    };
    let (mut e, i, sub, sub_first, depth) = cell_over(0.05, 8, inherit, floor);
    let (overlap, elastic_before, gain_before) =
        (e.overlap[i], e.energy.contact_elastic, e.energy.gain());
    assert!(overlap > 0.0 && elastic_before > 0.0);
    let s = refinement(i, &sub, sub_first);
    assert!(
        e.swap_step_limit(&s) >= e.dt(),
        "the step resolves the sub-cells"
    );
    let out = e.swap(&[s], &mut Rng::new(0)).unwrap();
    let added = out.energy_j;
    // Booked: the ledger's balance is where it was.
    assert!((e.energy.swapped - added).abs() < 1e-15);
    assert!(
        (e.energy.gain() - gain_before).abs() <= 1e-9 * e.energy.scale,
        "balance moved"
    );
    assert!((e.energy.contact_elastic - elastic_before - added).abs() <= 1e-12 * elastic_before);
    // The sub-cells overlap the floor by the cell's overlap V between them, none deeper than
    // the cell's depth δ.
    let sub_overlap: f64 = e.overlap.iter().sum();
    assert!(
        (sub_overlap - overlap).abs() <= 1e-9 * overlap,
        "{sub_overlap} vs {overlap}"
    );
    let lever_min = (0..e.bodies.len())
        .map(|k| e.shapes.shapes[e.bodies.shape[k] as usize].lever_radius())
        .fold(f64::INFINITY, f64::min);
    let k_max =
        e.material.contact_stiffness_scale * e.bond_material().k_n / (LEVER_RATIO * lever_min);
    (e, added, elastic_before, k_max * overlap * depth)
}

/// Step 2000 times: the guard's balance stays within 5 % of the energy scale.
fn steps_on_with_the_ledger_closed(e: &mut Engine) {
    e.run_steps(2000).unwrap();
    let (gain, scale) = (e.energy.gain(), e.energy.scale);
    assert!(gain.abs() <= 0.05 * scale, "gain {gain} of {scale}");
}

#[test]
fn a_refinement_keeps_the_contact_energy_with_its_parents_levers_and_books_it_without() {
    // With the parent's levers: a wall spring stores k_v V e with e the depth of the
    // overlap's centroid, and Σ V_k e_k = V e, so the energy is the parent's to rounding.
    let (mut e, added, before, _) = pressed_cell_refined(true);
    eprintln!("parent's levers: contact energy {before:.4e} J, the swap added {added:.3e} J");
    assert!(added.abs() <= 1e-9 * before, "{added} J of {before} J");
    steps_on_with_the_ledger_closed(&mut e);
    // With their own, shorter levers the sub-cells' springs are stiffer: the swap adds energy,
    // booked, and bounded by max k_v · V · δ.
    let (mut e, added, before, bound) = pressed_cell_refined(false);
    eprintln!(
        "own levers: contact energy {before:.3e} J → {:.3e} J (bound {bound:.3e} J)",
        before + added
    );
    assert!(added > 0.0, "smaller cells have stiffer contacts");
    assert!(
        before + added <= bound,
        "{} J above the bound {bound} J",
        before + added
    );
    steps_on_with_the_ledger_closed(&mut e);
}
