//! The time step and the instability guard: a step beyond the critical one is an error that
//! names the cause, never NaN; a bonded rock at rest under gravity stays bonded and settles.

use conecrusher::bench::template;
use conecrusher::dem::walls::Wall;
use conecrusher::dem::{DemError, Engine, EngineConfig, Material};
use conecrusher::geom::V3;
use conecrusher::rng::Rng;
use conecrusher::rock::HullSpec;
use nalgebra::UnitQuaternion;

fn rock_engine(cfg: EngineConfig, cells: usize) -> Engine {
    rock_engine_with(Material::granite(), cfg, cells)
}

fn rock_engine_with(m: Material, cfg: EngineConfig, cells: usize) -> Engine {
    let t = template(&HullSpec::irregular(0.05), cells, 7).unwrap();
    let mut e = Engine::new(m, cfg).unwrap();
    let first = e.register_template(&t);
    let mut rng = Rng::new(1);
    // Rest the rock on its largest hull face.
    let big = t
        .hull
        .faces
        .iter()
        .max_by(|a, b| t.hull.face_area(a).total_cmp(&t.hull.face_area(b)))
        .unwrap();
    let rot = UnitQuaternion::rotation_between(&big.normal, &-V3::z())
        .unwrap_or_else(UnitQuaternion::identity);
    let low = t
        .hull
        .vertices
        .iter()
        .map(|v| (rot * v).z)
        .fold(f64::INFINITY, f64::min);
    e.spawn_rock(
        &t,
        first,
        V3::new(0.0, 0.0, -low),
        rot,
        1.0,
        V3::new(0.3, -0.2, 0.5),
        V3::new(20.0, -10.0, 5.0),
        &mut rng,
    )
    .unwrap();
    e
}

#[test]
fn three_times_critical_step_is_refused_up_front() {
    let probe = rock_engine(EngineConfig::default(), 60);
    let (crit, _, _) = probe.critical_time_step();
    let cfg = EngineConfig {
        dt: Some(3.0 * crit),
        ..EngineConfig::default()
    };
    let mut e = rock_engine(cfg, 60);
    match e.step() {
        Err(DemError::UnstableTimeStep { dt, dt_crit }) => {
            assert!((dt / dt_crit - 3.0).abs() < 1e-9);
            assert!(DemError::UnstableTimeStep { dt, dt_crit }
                .to_string()
                .contains("critical"));
        }
        other => panic!("expected an unstable-time-step error, got {other:?}"),
    }
}

#[test]
fn three_times_critical_step_forced_through_is_caught_by_the_guard_not_nan() {
    let probe = rock_engine(EngineConfig::default(), 60);
    let (crit, _, _) = probe.critical_time_step();
    let cfg = EngineConfig {
        dt: Some(3.0 * crit),
        allow_unstable_dt: true,
        gravity: V3::zeros(),
        ..EngineConfig::default()
    };
    let mut e = rock_engine(cfg, 60);
    let mut err = None;
    for _ in 0..10_000 {
        if let Err(x) = e.step() {
            err = Some(x);
            break;
        }
        // Whatever is handed out between steps is finite.
        assert!(e
            .bodies
            .pos
            .iter()
            .chain(&e.bodies.vel)
            .all(|v| v.iter().all(|x| x.is_finite())));
    }
    let err = err.expect("an unstable step must be reported");
    let msg = err.to_string();
    assert!(
        matches!(
            err,
            DemError::EnergyGrowth { .. } | DemError::NonFinite { .. }
        ),
        "{err:?}"
    );
    assert!(msg.contains("body") && msg.contains("unstable"), "{msg}");
}

#[test]
fn safe_step_keeps_a_spinning_free_rock_stable() {
    let cfg = EngineConfig {
        gravity: V3::zeros(),
        ..EngineConfig::default()
    };
    let mut e = rock_engine(cfg, 60);
    e.run_steps(5000).unwrap();
    assert!(
        e.energy.gain().abs() < 1e-3 * e.energy.scale,
        "gain {}",
        e.energy.gain()
    );
    assert_eq!(e.bonds.broken_nodes(), 0);
}

#[test]
fn bonded_rock_on_plate_under_gravity_stays_bonded_and_comes_to_rest() {
    // A softer rock (E/10) takes a 3× longer step; gravity is the same.
    let mut m = Material::granite();
    m.youngs_modulus /= 10.0;
    let mut e = rock_engine_with(m, EngineConfig::default(), 40);
    for v in e.bodies.vel.iter_mut().chain(e.bodies.angvel.iter_mut()) {
        *v = V3::zeros();
    }
    e.add_wall(Wall::plane("plate", V3::zeros(), V3::z()));
    let mass: f64 = e.bodies.mass.iter().sum();
    e.run_until(0.01).unwrap();
    assert_eq!(
        e.bonds.broken_nodes(),
        0,
        "gravity alone must not break granite"
    );
    // Settled: the kinetic energy left is tiny against the weight times the rock size.
    let scale = mass * 9.81 * 0.05;
    assert!(
        e.energy.kinetic < 1e-6 * scale,
        "kinetic {} J vs {} J",
        e.energy.kinetic,
        scale
    );
    // And it rests on the plate: the plate carries the weight.
    let fz = e.walls[0].force.z;
    assert!(
        (fz + mass * 9.81).abs() < 0.05 * mass * 9.81,
        "plate load {fz} N vs weight {} N",
        mass * 9.81
    );
}
