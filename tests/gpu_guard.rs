//! The device's guard when a cell has more partners than the device keeps a slot for: a
//! 30 mm cube (body 0) with small cubes pressed 0.1 mm into its faces, none touching another.
//! Reference: the CPU's f64 clip (`poly_poly`), which counts the cubes that overlap body 0.
//! With 13 of 10 mm, body 0 has one contact more than its slots (MAX_PAIRS, 12) and few
//! candidates: the error names the contacts and not the candidates. With 54 of 2 mm, it has
//! more candidates than it keeps (48) and more contacts than its slots: the error names both.
//! Each kind of trouble has its own bit, so one cannot hide another (a driver that cuts the
//! contact stage's loops, as lavapipe may in the second case, sets a third bit, which the
//! message then names too); a run with any of them stops with the message.

use conecrusher::dem::contact::narrow::{poly_poly, WorldPoly};
use conecrusher::dem::shapes::Shape;
use conecrusher::dem::{Engine, EngineConfig, Material, Motion};
use conecrusher::geom::{Polyhedron, V3};
use conecrusher::gpu::engine::DeviceEngine;
use nalgebra::UnitQuaternion;

mod common;

/// Half the big cube's side (m).
const HALF: f64 = 0.015;

/// An engine without gravity holding a 30 mm cube at the origin (body 0) and a cube of side
/// `side` (m) pressed 0.1 mm into a face of it at each of `spots` (face axis, sign, and the
/// two in-face offsets, m), with the number of them the f64 clip finds overlapping body 0.
fn cubes(side: f64, spots: &[(usize, f64, f64, f64)]) -> Result<(Engine, usize), String> {
    let cfg = EngineConfig {
        gravity: V3::zeros(),
        ..EngineConfig::default()
    };
    let mut e = Engine::new(Material::granite(), cfg).map_err(|x| x.to_string())?;
    let unit = e.shapes.add(Shape::new(Polyhedron::cuboid(
        -V3::repeat(0.5),
        V3::repeat(0.5),
        0,
    )));
    let q = UnitQuaternion::identity();
    e.add_body(unit, V3::zeros(), q, 2.0 * HALF, Motion::Dynamic);
    for &(axis, sign, u, v) in spots {
        let mut x = V3::zeros();
        x[axis] = sign * (HALF + 0.5 * side - 1e-4);
        x[(axis + 1) % 3] = u;
        x[(axis + 2) % 3] = v;
        e.add_body(unit, x, q, side, Motion::Dynamic);
    }
    let world = |k: usize| {
        WorldPoly::new(
            &e.shapes.shapes[e.bodies.shape[k] as usize],
            &e.bodies.pos[k],
            &e.bodies.quat[k].to_rotation_matrix().into_inner(),
            e.bodies.scale[k],
        )
    };
    let big = world(0);
    let touching = (1..e.bodies.len())
        .filter(|&k| poly_poly(&big, &world(k)).is_some_and(|g| g.volume > 0.0))
        .count();
    // No small cube touches another (each partner of body 0 only).
    for a in 1..e.bodies.len() {
        for b in a + 1..e.bodies.len() {
            if poly_poly(&world(a), &world(b)).is_some_and(|g| g.volume > 0.0) {
                return Err(format!("cubes {a} and {b} overlap"));
            }
        }
    }
    Ok((e, touching))
}

/// One device step of `e`: its error.
fn device_error(mut e: Engine) -> Result<String, String> {
    e.prepare().map_err(|x| x.to_string())?;
    let mut d = DeviceEngine::from_engine(&mut e, common::gpu()?)?;
    match d.step(1) {
        Ok(()) => Err("the device stepped with more partners than it keeps".into()),
        Err(msg) => {
            eprintln!("on {}: {msg}", d.adapter());
            Ok(msg)
        }
    }
}

#[test]
fn one_contact_more_than_the_slots_is_named() -> Result<(), String> {
    // 13 cubes of 10 mm: two on each face, one more on the first, none near another.
    let mut spots = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            spots.push((axis, sign, -0.0075, -0.0075));
            spots.push((axis, sign, 0.0075, 0.0075));
        }
    }
    spots.push((0, 1.0, 0.0075, -0.0075));
    let (e, touching) = cubes(0.010, &spots)?;
    assert_eq!(touching, 13, "the f64 clip's partners of body 0");
    let msg = device_error(e)?;
    assert!(msg.contains("12 contacts"), "{msg}");
    assert!(!msg.contains("candidates"), "{msg}");
    Ok(())
}

#[test]
fn too_many_candidates_and_contacts_are_both_named() -> Result<(), String> {
    // 54 cubes of 2 mm: a 3 × 3 grid 10 mm apart on each face.
    let mut spots = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            for u in [-0.01, 0.0, 0.01] {
                for v in [-0.01, 0.0, 0.01] {
                    spots.push((axis, sign, u, v));
                }
            }
        }
    }
    let (e, touching) = cubes(0.002, &spots)?;
    assert_eq!(touching, 54, "the f64 clip's partners of body 0");
    let msg = device_error(e)?;
    assert!(
        msg.contains("48 candidates") && msg.contains("12 contacts"),
        "{msg}"
    );
    Ok(())
}
