//! The bound on the elastic energy a refinement books (`dem::swap`, `dem::contact::narrow`):
//! sub-cells born wholly inside a neighbour store a Winkler energy no deeper than the overlap
//! they came from, and a refinement whose sub-cells would store more than
//! `REFINE_ENERGY_FACTOR` times their parent's contacts is undone.

mod common;

use common::refine::{cell_over, refinement};
use conecrusher::crusher::resolution::REFINE_ENERGY_FACTOR;
use conecrusher::dem::contact::narrow::poly_halfspace;
use conecrusher::dem::contact::{WorldPoly, LEVER_RATIO};
use conecrusher::dem::walls::Wall;
use conecrusher::dem::{Engine, Motion};
use conecrusher::geom::{Polyhedron, V3};
use conecrusher::rng::Rng;
use conecrusher::rock::{RockTemplate, Seeding};
use nalgebra::UnitQuaternion;

/// The contact stiffness k_v of bodies `a` and `b`, Pa/m: the bond's stiffness over the sum
/// of their levers (`Engine::contact_params`).
fn pair_stiffness(e: &Engine, a: usize, b: usize) -> f64 {
    let lever = |k: usize| {
        LEVER_RATIO * e.shapes.shapes[e.bodies.shape[k] as usize].lever_radius() * e.bodies.scale[k]
    };
    e.material.contact_stiffness_scale * e.bond_material().k_n / (lever(a) + lever(b))
}

#[test]
fn sub_cells_born_inside_a_neighbour_store_no_more_than_the_winkler_bound() {
    // The cell sunk to 20 %, 25 %, .. 60 % of its size into a fixed 1 m block whose top face
    // is z = 0: some of its 8 sub-cells are born wholly or nearly inside the block. The
    // Winkler energy of the overlap against that face is k_v V h_c (h_c its centroid's
    // depth), whichever way it is divided, and no more than k_v V δ. The sub-cells'
    // contacts store it within 15 % (0.92 to 1.02 ×). With the Winkler depth 0.5 V/A of
    // their crossing areas alone (`NESTED_RATIO` set to 0) they store up to 8.2 × it (at
    // 55 %), above k_v V δ.
    let mut nested = 0;
    for step in 0..9 {
        let ratio = 0.2 + 0.05 * step as f64;
        nested += sink_and_refine(ratio);
    }
    assert!(nested > 0, "some sub-cells are born inside");
}

/// One depth of [`sub_cells_born_inside_a_neighbour_store_no_more_than_the_winkler_bound`];
/// returns the nested contacts of the evaluation after the swap.
fn sink_and_refine(ratio: f64) -> u64 {
    let (mut e, i, sub, first, depth) = cell_over(ratio, 8, true, |e| {
        let block = Polyhedron::cuboid(V3::repeat(-0.5), V3::repeat(0.5), 0);
        let one = RockTemplate::build(&block, 1, Seeding::default(), &mut Rng::new(1)).unwrap();
        let s = e.register_template(&one);
        e.add_body(
            s,
            V3::new(0.0, 0.0, -0.5),
            UnitQuaternion::identity(),
            1.0,
            Motion::Fixed,
        );
    });
    let overlap = e.overlap[i];
    let before = e.energy.contact_elastic;
    assert!(overlap > 0.0 && before > 0.0);
    // The sub-cells keep their parent's lever, so every contact has the parent's k_v.
    let k_v = pair_stiffness(&e, i, 0);
    // The Winkler energy of the cell's overlap below the top face: k_v V h_c.
    let b = &e.bodies;
    let placed = WorldPoly::new(
        &e.shapes.shapes[b.shape[i] as usize],
        &b.pos[i],
        &b.quat[i].to_rotation_matrix().into_inner(),
        b.scale[i],
    );
    let g = poly_halfspace(&placed, &V3::zeros(), &V3::z()).unwrap();
    let winkler = k_v * g.volume * g.elastic_factor;
    let nested_before = e.nested_contacts;
    let out = e
        .swap(&[refinement(i, &sub, first)], &mut Rng::new(0))
        .unwrap();
    let bound = k_v * overlap * depth;
    eprintln!(
        "depth {ratio:.2}: parent {:.3} sub-cells {:.3} of the Winkler energy {winkler:.4e} J; bound {:.3}",
        before / winkler, out.cells_contact_j / winkler, bound / winkler
    );
    assert!(
        out.cells_contact_j <= bound,
        "depth {ratio}: {} J",
        out.cells_contact_j
    );
    assert!(
        (out.cells_contact_j / winkler - 1.0).abs() <= 0.15,
        "depth {ratio}: {} × the Winkler energy",
        out.cells_contact_j / winkler
    );
    assert!(before <= bound);
    assert!((out.energy_j - (out.cells_contact_j - before)).abs() <= 1e-9 * before);
    e.nested_contacts - nested_before
}

#[test]
fn a_refinement_over_the_energy_bound_is_undone_and_one_within_it_is_made() {
    // A cell pressed 5 % of its size into a floor, for 27 sub-cells. With their own levers
    // (a third of the parent's) their wall springs are about 3 × as stiff, so they would
    // store about 3 × the parent's energy: over the factor 2, undone, and the engine is as
    // it was, to the bit. With the parent's levers they store what it did: made.
    let floor = |e: &mut Engine| {
        e.add_wall(Wall::plane("floor", V3::zeros(), V3::z()));
    };
    let (mut e, i, sub, first, _) = cell_over(0.05, 27, false, floor);
    let (n, swapped, elastic, pos) = (
        e.bodies.len(),
        e.energy.swapped,
        e.energy.contact_elastic,
        e.bodies.pos.clone(),
    );
    let probe = e
        .clone()
        .swap(&[refinement(i, &sub, first)], &mut Rng::new(0));
    let ratio = probe.unwrap().cells_contact_j / elastic;
    assert!(ratio > REFINE_ENERGY_FACTOR, "ratio {ratio}");
    let out = e
        .swap_bounded(
            &[refinement(i, &sub, first)],
            &mut Rng::new(0),
            REFINE_ENERGY_FACTOR,
        )
        .unwrap();
    assert!(out.is_none(), "over the bound: undone");
    assert_eq!(e.bodies.len(), n);
    assert_eq!(e.energy.swapped.to_bits(), swapped.to_bits());
    assert_eq!(e.energy.contact_elastic.to_bits(), elastic.to_bits());
    assert_eq!(e.bodies.pos, pos);
    let (mut e, i, sub, first, _) = cell_over(0.05, 27, true, floor);
    let before = e.energy.contact_elastic;
    let out = e
        .swap_bounded(
            &[refinement(i, &sub, first)],
            &mut Rng::new(0),
            REFINE_ENERGY_FACTOR,
        )
        .unwrap()
        .expect("within the bound: made");
    eprintln!(
        "own levers: {ratio:.2} × the parent's; parent's levers: {:.4} ×",
        out.cells_contact_j / before
    );
    assert_eq!(e.bodies.len(), 27);
    assert!((out.cells_contact_j / before - 1.0).abs() < 1e-6);
}
