//! A closed crack that slides past its slide limit (a quarter of the face's size) must not
//! bring its closure springs back when it slides home: the cells may sink into each other
//! meanwhile, and a spring reappearing at that depth would make energy from nothing. Two
//! cubes joined by a four-node face are pressed together, twisted and slid until the nodes
//! on one side tear while the others still hold, pressed deeper, then slid back; the energy
//! balance (work of the driving cube against everything stored and dissipated) must hold.

mod common;

use conecrusher::dem::shapes::Shape;
use conecrusher::dem::{Engine, EngineConfig, Material, Motion};
use conecrusher::geom::{Polyhedron, V3};
use nalgebra::UnitQuaternion;

const H: f64 = 0.005;
const DT: f64 = 1e-7;

/// Two 10 mm cubes, a free and b driven, joined by a four-node face bond of the granite.
fn cubes() -> (Engine, usize) {
    let m = Material {
        viscosity: 0.0,
        bond_damping_ratio: 0.0,
        ..Material::granite()
    };
    let cfg = EngineConfig {
        gravity: V3::zeros(),
        law: "linear-softening".into(),
        dt: Some(DT),
        ..EngineConfig::default()
    };
    let (sn, st) = (m.tensile_strength, m.shear_strength);
    let mut e = Engine::new(m, cfg).unwrap();
    let s = e.shapes.add(Shape::new(Polyhedron::cuboid(
        -V3::repeat(H),
        V3::repeat(H),
        0,
    )));
    let id = UnitQuaternion::identity();
    // a is free but a billion times heavier, so that contact (which never acts between two
    // driven bodies) can take over from the crack and a barely moves.
    let a = e.add_body(s, V3::new(-H, 0.0, 0.0), id, 1.0, Motion::Dynamic);
    e.bodies.mass[a] *= 1e9;
    e.bodies.inertia[a] *= 1e9;
    let b = e.add_body(s, V3::new(H, 0.0, 0.0), id, 1.0, Motion::Kinematic);
    e.add_face_bond(&common::cube_face_bond(a, b, H, sn, st));
    (e, b)
}

/// Drive b at velocity `v` (m/s) and spin `w` (rad/s) for `steps` steps; returns the largest
/// energy gain over them, J.
fn drive(e: &mut Engine, b: usize, v: V3, w: V3, steps: usize) -> f64 {
    e.bodies.vel[b] = v;
    e.bodies.angvel[b] = w;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        e.step().unwrap();
        worst = worst.max(e.energy.gain());
    }
    worst
}

#[test]
fn a_torn_closed_crack_does_not_close_again_when_it_slides_back() {
    let (mut e, b) = cubes();
    e.prepare().unwrap();
    // Press 1 µm.
    let mut worst = drive(&mut e, b, V3::new(-0.1, 0.0, 0.0), V3::zeros(), 100);
    // Slide along y while turning about x at ωH = v: the nodes at z = −H slide √5 times as
    // fast as those at z = +H, so after 1.5 ms (0.3 rad) the first have slid 3.4 mm, past the
    // 2.5 mm limit, and the others 1.5 mm. Every node has long failed in shear by then.
    let (v, w) = (1.0, 1.0 / H);
    worst = worst.max(drive(
        &mut e,
        b,
        V3::new(0.0, v, 0.0),
        V3::new(w, 0.0, 0.0),
        15_000,
    ));
    assert!(e.bonds.state.iter().all(|s| s.broken));
    // Press 20 µm deeper, then slide back home.
    worst = worst.max(drive(&mut e, b, V3::new(-0.1, 0.0, 0.0), V3::zeros(), 2000));
    worst = worst.max(drive(
        &mut e,
        b,
        V3::new(0.0, -v, 0.0),
        V3::new(-w, 0.0, 0.0),
        15_000,
    ));
    let work = e.energy.external_work;
    assert!(work > 0.0, "the driver did work {work} J");
    assert!(
        worst < 1e-3 * work,
        "energy gained with no work: {worst:.3e} J against the driver's {work:.3e} J \
         (bonds store {:.3e} J, contacts {:.3e} J)",
        e.energy.bond_elastic,
        e.energy.contact_elastic
    );
}
