//! A cell of a rock pressed into something below it and its tessellation into sub-cells, for
//! the refinement tests (tests/swap.rs, tests/swap_bound.rs).

use conecrusher::bench::{bench_engine, template};
use conecrusher::dem::swap::Swap;
use conecrusher::dem::{Engine, Material, Motion};
use conecrusher::geom::V3;
use conecrusher::rng::Rng;
use conecrusher::rock::{HullSpec, RockTemplate, Seeding};
use nalgebra::UnitQuaternion;

/// Cell 2 of an 8-cell rock at `depth_ratio` of its size into whatever `place` puts below
/// it, with its tessellation into `k` loose sub-cells registered (their contact levers their
/// parent's when `inherit`). Returns the engine, the cell's index, the sub-cells' template
/// and first shape, and the depth δ of the cell's lowest vertex below z = 0, m.
pub fn cell_over(
    depth_ratio: f64,
    k: usize,
    inherit: bool,
    place: impl FnOnce(&mut Engine),
) -> (Engine, usize, RockTemplate, u32, f64) {
    let t = template(&HullSpec::irregular(0.05), 8, 5).unwrap();
    let mut e = bench_engine("linear-softening", 0.2, &Material::granite()).unwrap();
    let first = e.register_template(&t);
    let shape = first + 2;
    let poly = e.shapes.shapes[shape as usize].poly.clone();
    let size = 2.0 * e.shapes.shapes[shape as usize].r_eq;
    let lowest = poly
        .vertices
        .iter()
        .map(|v| v.z)
        .fold(f64::INFINITY, f64::min);
    let depth = depth_ratio * size;
    place(&mut e);
    let at = V3::new(0.0, 0.0, -lowest - depth);
    let i = e.add_body(shape, at, UnitQuaternion::identity(), 1.0, Motion::Dynamic);
    e.prepare().unwrap();
    let sub = RockTemplate::build(&poly, k, Seeding::default(), &mut Rng::new(6)).unwrap();
    let sub_first = e.register_template(&sub);
    if inherit {
        let lever = e.shapes.shapes[shape as usize].lever_radius();
        for s in &mut e.shapes.shapes[sub_first as usize..] {
            s.lever_r = Some(lever);
        }
    }
    (e, i, sub, sub_first, depth)
}

/// The swap of body `i` for the loose sub-cells `sub` (first shape `first`).
pub fn refinement(i: usize, sub: &RockTemplate, first: u32) -> Swap<'_> {
    Swap {
        body: i,
        template: sub,
        first_shape: first,
        frame: UnitQuaternion::identity(),
        bonded: false,
    }
}
