//! Torque-free rotation of an asymmetric cell: the rotational splitting must conserve energy and
//! angular momentum (both invariants of Euler's equations).

use conecrusher::dem::shapes::Shape;
use conecrusher::dem::{Engine, EngineConfig, Material, Motion};
use conecrusher::geom::mass_properties;
use conecrusher::geom::{hull::convex_hull, V3};
use conecrusher::rock::template::principal_frame;
use nalgebra::UnitQuaternion;

#[test]
fn torque_free_asymmetric_cell_conserves_energy_and_angular_momentum() {
    // An irregular tetrahedron-like cell with three distinct principal moments.
    let pts = [
        V3::new(0.0, 0.0, 0.0),
        V3::new(0.03, 0.0, 0.0),
        V3::new(0.005, 0.018, 0.0),
        V3::new(0.008, 0.004, 0.011),
        V3::new(0.02, 0.01, 0.006),
    ];
    let hull = convex_hull(&pts).unwrap();
    let mp = mass_properties(&hull);
    let (rot, moments) = principal_frame(&mp.inertia);
    assert!(
        moments[1] - moments[0] > 0.05 * moments[2] && moments[2] - moments[1] > 0.05 * moments[2]
    );
    let inv = rot.inverse();
    let body = hull.transformed(inv.matrix(), &(-(inv * mp.centroid)));
    let cfg = EngineConfig {
        gravity: V3::zeros(),
        ..EngineConfig::default()
    };
    let mut e = Engine::new(Material::granite(), cfg).unwrap();
    let s = e.shapes.add(Shape::new(body));
    let b = e.add_body(
        s,
        V3::zeros(),
        UnitQuaternion::identity(),
        1.0,
        Motion::Dynamic,
    );
    // Spin mostly about the intermediate axis: the unstable, tumbling case.
    e.bodies.angvel[b] = V3::new(5.0, 300.0, 7.0);
    e.prepare().unwrap();
    let k0 = e.bodies.kinetic_energy(b);
    let l0 = e.bodies.angular_momentum(b);
    let mut turned = 0.0;
    for _ in 0..10_000 {
        e.step().unwrap();
        turned += e.bodies.angvel[b].norm() * e.dt();
    }
    let dk = (e.bodies.kinetic_energy(b) - k0).abs() / k0;
    let dl = (e.bodies.angular_momentum(b) - l0).norm() / l0.norm();
    assert!(dk < 1e-6, "energy drift {dk:e}");
    assert!(dl < 1e-6, "angular momentum drift {dl:e}");
    // The body really turned (several radians in all).
    assert!(turned > 1.0, "turned {turned} rad");
    eprintln!(
        "dt {:e}, turned {turned:.2} rad, dK/K {dk:e}, dL/L {dl:e}",
        e.dt()
    );
}
