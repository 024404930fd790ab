//! One face bond between two rigid cubes pulled apart in pure mode I: the engine's
//! force–opening curve must follow the law, and its area must be the law's fracture energy.

mod common;

use conecrusher::dem::shapes::Shape;
use conecrusher::dem::{Engine, EngineConfig, Material, Motion};
use conecrusher::geom::{Polyhedron, V3};
use nalgebra::UnitQuaternion;

const H: f64 = 0.005;

/// Two rigid 10 mm cubes, a fixed and b kinematic, joined across their shared face by a
/// four-node bond with the given strengths.
fn bonded_cubes(law: &str, strength_n: f64, strength_t: f64) -> (Engine, usize) {
    // Rate-independent: the viscoplastic law's crack viscosity is tested on its own.
    let m = Material {
        viscosity: 0.0,
        ..Material::granite()
    };
    bonded_cubes_of(m, law, strength_n, strength_t)
}

/// As [`bonded_cubes`], of the material `m`.
fn bonded_cubes_of(m: Material, law: &str, strength_n: f64, strength_t: f64) -> (Engine, usize) {
    let cfg = EngineConfig {
        gravity: V3::zeros(),
        law: law.into(),
        dt: Some(1e-7),
        ..EngineConfig::default()
    };
    let mut e = Engine::new(m, cfg).unwrap();
    let s = e.shapes.add(Shape::new(Polyhedron::cuboid(
        -V3::repeat(H),
        V3::repeat(H),
        0,
    )));
    let a = e.add_body(
        s,
        V3::new(-H, 0.0, 0.0),
        UnitQuaternion::identity(),
        1.0,
        Motion::Fixed,
    );
    let b = e.add_body(
        s,
        V3::new(H, 0.0, 0.0),
        UnitQuaternion::identity(),
        1.0,
        Motion::Kinematic,
    );
    e.add_face_bond(&common::cube_face_bond(a, b, H, strength_n, strength_t));
    (e, b)
}

/// Pull at `speed` (m/s) until `u_end`; returns (opening, force) samples and the engine.
fn pull(law: &str, speed: f64, u_end: f64) -> (Vec<(f64, f64)>, Engine) {
    let m = Material::granite();
    let (mut e, b) = bonded_cubes(law, m.tensile_strength, m.shear_strength);
    e.bodies.vel[b] = V3::new(speed, 0.0, 0.0);
    e.prepare().unwrap();
    let mut curve = vec![(0.0, 0.0)];
    while e.bodies.pos[b].x - H < u_end {
        e.step().unwrap();
        curve.push((e.bodies.pos[b].x - H, -e.bodies.force[b].x));
    }
    (curve, e)
}

fn area(c: &[(f64, f64)]) -> f64 {
    c.windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum()
}

#[test]
fn linear_softening_bond_follows_its_law_and_dissipates_g_i_times_area() {
    let m = Material::granite();
    let (kn, _) = m.bond_stiffness();
    let a = 4.0 * H * H;
    let l = 2.0 * H;
    let u0 = m.tensile_strength * l / kn;
    let uf = 2.0 * m.fracture_energy_i / m.tensile_strength;
    let (curve, e) = pull("linear-softening", 0.02, 1.05 * uf);
    for &(u, f) in &curve {
        // Fig. 6: rising at k_n A / l to the peak σ̄A at u₀, then straight down to zero at u_f.
        let want = if u <= u0 {
            kn * a / l * u
        } else if u < uf {
            m.tensile_strength * a * (uf - u) / (uf - u0)
        } else {
            0.0
        };
        assert!(
            (f - want).abs() <= 2e-3 * m.tensile_strength * a,
            "u={u:e}: {f} vs {want}"
        );
    }
    let g = area(&curve) / a;
    assert!(
        (g - m.fracture_energy_i).abs() / m.fracture_energy_i < 0.01,
        "area {g} J/m²"
    );
    assert!(
        (e.energy.bond_dissipated / a - m.fracture_energy_i).abs() / m.fracture_energy_i < 1e-6
    );
    // The grip's work went into the bond and nothing else.
    assert!(
        (e.energy.external_work - e.energy.bond_dissipated).abs() / e.energy.bond_dissipated < 0.01
    );
    assert_eq!(e.bonds.intact_faces(), 0);
}

#[test]
fn brittle_bond_releases_eq10_energy_at_its_strength() {
    let m = Material::granite();
    let (kn, _) = m.bond_stiffness();
    let a = 4.0 * H * H;
    let l = 2.0 * H;
    let u0 = m.tensile_strength * l / kn;
    let (curve, e) = pull("brittle", 0.002, 1.5 * u0);
    let peak = curve.iter().map(|c| c.1).fold(0.0, f64::max);
    assert!((peak - m.tensile_strength * a).abs() / (m.tensile_strength * a) < 0.01);
    // Eq. (10) summed over the n nodes of area A/n: G·A = σ̄² A l / (2 k_n).
    let g10 = m.tensile_strength.powi(2) * l / (2.0 * kn);
    assert!((e.energy.bond_dissipated / a - g10).abs() / g10 < 0.01);
    assert!(curve.last().unwrap().1.abs() < 1e-9);
}

#[test]
fn pair_joined_by_an_intact_bond_has_no_contact_force() {
    // Press the cubes together by 1 µm: the only force is the bond's closing spring,
    // k_n A / l × u (contact would add its own k_v V on top).
    let (mut e, b) = bonded_cubes("linear-softening", 1e12, 1e12);
    e.bodies.vel[b] = V3::new(-0.1, 0.0, 0.0);
    e.prepare().unwrap();
    e.run_steps(100).unwrap();
    let u = e.bodies.pos[b].x - H;
    assert!(u < -0.9e-6);
    let (kn, _) = Material::granite().bond_stiffness();
    let want = kn * 4.0 * H * H / (2.0 * H) * u;
    assert!(
        (e.bodies.force[b].x - (-want)).abs() < 1e-9 * want.abs(),
        "{} vs {}",
        e.bodies.force[b].x,
        -want
    );
    assert_eq!(e.active_contacts, 0);
}

#[test]
fn every_regularized_law_dissipates_g_i_times_area_on_the_engine() {
    let m = Material::granite();
    let a = 4.0 * H * H;
    for (law, reach) in [
        ("linear-softening", 1.05),
        ("sda-linear", 1.1),
        ("sda-exponential", 10.0),
        ("viscoplastic", 1.1),
    ] {
        let u_end = reach * 2.0 * m.fracture_energy_i / m.tensile_strength + 1e-5;
        let (curve, e) = pull(law, 0.05, u_end);
        let g = area(&curve) / a;
        assert!(
            (g - m.fracture_energy_i).abs() / m.fracture_energy_i < 0.01,
            "{law}: area {g} J/m²"
        );
        assert!(
            (e.energy.bond_dissipated / a - m.fracture_energy_i).abs() / m.fracture_energy_i < 0.01,
            "{law}"
        );
        assert_eq!(e.bonds.intact_faces(), 0, "{law} broke");
    }
}

/// Press the cubes together (or pull them apart) to the normal traction `sigma` (Pa, positive
/// = tension), hold it, and slide b along y: the peak shear traction, Pa.
fn shear_peak_at(friction_deg: f64, sigma: f64) -> f64 {
    let m = Material {
        viscosity: 0.0,
        bond_friction_angle_deg: friction_deg,
        ..Material::granite()
    };
    let (kn, _) = m.bond_stiffness();
    let (sn, c) = (m.tensile_strength, m.shear_strength);
    let (mut e, b) = bonded_cubes_of(m, "linear-softening", sn, c);
    let a = 4.0 * H * H;
    let u_n = sigma * 2.0 * H / kn;
    let steps = 4000;
    e.bodies.vel[b] = V3::new(u_n / (steps as f64 * 1e-7), 0.0, 0.0);
    e.prepare().unwrap();
    e.run_steps(steps).unwrap();
    let held = -e.bodies.force[b].x / a;
    assert!(
        (held - sigma).abs() < 1e-3 * sigma.abs(),
        "{held} vs {sigma}"
    );
    e.bodies.vel[b] = V3::new(0.0, 0.05, 0.0);
    let mut peak: f64 = 0.0;
    for _ in 0..30_000 {
        e.step().unwrap();
        peak = peak.max(-e.bodies.force[b].y / a);
    }
    peak
}

/// Mohr–Coulomb bonds (`bond_friction_angle_deg`): held in compression at σ, a node fails in
/// shear at c + tan φ |σ|; without friction, or held in tension, the compression adds nothing
/// and the quadratic onset (σ/σ̄)² + (τ/τ̄)² = 1 sets the peak, c √(1 − (σ/σ̄)²).
#[test]
fn compression_raises_the_shear_strength_of_a_frictional_bond_by_tan_phi() {
    let m = Material::granite();
    let (sn, c) = (m.tensile_strength, m.shear_strength);
    let tan = 30f64.to_radians().tan();
    for (phi, sigma, want) in [
        (30.0, -50e6, c + tan * 50e6),
        (30.0, -10e6, c + tan * 10e6),
        (0.0, -50e6, c),
        (30.0, 0.5 * sn, c * (1.0f64 - 0.25).sqrt()),
    ] {
        let peak = shear_peak_at(phi, sigma);
        assert!(
            (peak - want).abs() < 2e-3 * want,
            "φ {phi}°, σ {sigma:e}: peak {peak:e} Pa, Mohr–Coulomb {want:e}"
        );
    }
}

#[test]
fn a_body_made_fixed_mid_run_changes_its_bond_dashpot_at_once() {
    // The bond stage forms each face's dashpot from the two masses once; a body whose motion
    // changes must not keep the old one. Reference: the same run with the stage's caches
    // dropped (removing no bodies rebuilds them) right after the change.
    let m = Material {
        bond_damping_ratio: 0.3,
        ..Material::granite()
    };
    let run = |rebuild: bool| {
        let (mut e, b) = bonded_cubes_of(m.clone(), "linear-softening", 1e12, 1e12);
        e.bodies.motion[0] = Motion::Dynamic;
        e.bodies.motion[b] = Motion::Dynamic;
        e.bodies.vel[b] = V3::new(0.05, 0.02, 0.0);
        e.prepare().unwrap();
        e.run_steps(50).unwrap();
        e.bodies.motion[0] = Motion::Fixed;
        e.bodies.vel[0] = V3::zeros();
        if rebuild {
            e.remove_bodies(&[false, false]);
        }
        e.run_steps(50).unwrap();
        (
            e.bodies.pos[b],
            e.bodies.vel[b],
            e.energy.damping_dissipated,
        )
    };
    let (fresh, kept) = (run(true), run(false));
    assert_eq!(fresh, kept);
    // The dashpots work in this run (a fixed partner's, m_eff = m, is √2 a free one's, m/2):
    // with a stale dashpot the two runs part at the 1e-3 level.
    assert!(fresh.2 > 0.0);
}
