//! The device step against the CPU engine on the same rock (lavapipe in CI): a 60-cell granite
//! rock 2.4 m from the origin (where f32 resolves only ~0.2 µm of absolute position, against
//! bond openings of ~0.1–1 µm), spinning at 200 rad/s and vibrating in free space below the
//! bonds' onset, so the whole run is the elastic phase. Tolerance: f32 (the device) against
//! f64 (the reference) over 5000 steps. The bond openings are exact to f32 on small
//! quantities (see step.wgsl), so what remains is f32 rounding of forces and velocities
//! (~1e-6 per step), which adds up: velocities agree to 2e-4 of the rock's velocity scale
//! (5e-5 measured on lavapipe), and positions and orientations (as the displacement of a point
//! at the rock's size) to 1e-3 of the distance travelled and turned (1.4e-4 measured).

use conecrusher::bench::specimen;
use conecrusher::dem::Material;
use conecrusher::geom::V3;
use conecrusher::gpu::engine::DeviceEngine;
use conecrusher::rng::Rng;
use conecrusher::rock::HullSpec;
use nalgebra::UnitQuaternion;

mod common;
use common::{granite_engine, lower_to_clearance, Clearance};

#[test]
fn device_and_cpu_trajectories_agree_over_the_elastic_phase() -> Result<(), String> {
    let gpu = common::gpu()?;
    let size = 0.05;
    let (mut cpu, _) = specimen(
        &HullSpec::irregular(size),
        60,
        7,
        "linear-softening",
        0.5,
        &Material::granite(),
        UnitQuaternion::identity(),
    )?;
    // Rigid spin plus a small random velocity per cell (elastic vibration).
    let spin = V3::new(120.0, -80.0, 140.0);
    let far = V3::new(2.0, 1.0, -0.8);
    let mut rng = Rng::new(11);
    let mut v_scale: f64 = 0.0;
    for i in 0..cpu.bodies.len() {
        let r = cpu.bodies.pos[i];
        cpu.bodies.pos[i] += far;
        let jitter = V3::new(
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
        ) * 0.02;
        cpu.bodies.vel[i] = spin.cross(&r) + jitter + V3::new(0.5, 0.0, 0.0);
        cpu.bodies.angvel[i] = spin;
        v_scale = v_scale.max(cpu.bodies.vel[i].norm());
    }
    cpu.prepare().map_err(|e| e.to_string())?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), gpu)?;
    let steps: u64 = 5000;
    let start = cpu.bodies.pos.clone();
    cpu.run_steps(steps).map_err(|e| e.to_string())?;
    dev.step(steps)?;
    let d = dev.read()?;
    let mut dv: f64 = 0.0;
    let mut dx: f64 = 0.0;
    let mut moved: f64 = 0.0;
    let mut turned: f64 = 0.0;
    for (i, x0) in start.iter().enumerate() {
        dv = dv.max((d.vel[i] - cpu.bodies.vel[i]).norm());
        dx = dx.max((d.pos[i] - cpu.bodies.pos[i]).norm());
        moved = moved.max((cpu.bodies.pos[i] - x0).norm());
        turned = turned.max(cpu.bodies.quat[i].angle());
        dx = dx.max(d.quat[i].angle_to(&cpu.bodies.quat[i]) * size);
    }
    let broken_cpu = cpu.bonds.state.iter().filter(|s| s.broken).count();
    let broken_dev = dev.broken_nodes()?;
    eprintln!(
        "{} cells, {} steps on {}: max |Δv| {:.3e} m/s (scale {:.3} m/s), max |Δx| {:.3e} m (moved {:.3e} m, turned {:.3} rad), broken {} / {}",
        cpu.bodies.len(),
        steps,
        dev.adapter(),
        dv,
        v_scale,
        dx,
        moved,
        turned,
        broken_cpu,
        broken_dev
    );
    assert_eq!(broken_cpu, 0, "the run stays elastic");
    assert_eq!(broken_dev, 0);
    assert!(turned > 0.2, "the rock turns");
    assert!(dv < 2e-4 * v_scale, "velocity difference {dv}");
    let travel = moved + turned * size;
    assert!(dx < 1e-3 * travel, "position difference {dx} over {travel}");
    Ok(())
}

fn small_rock() -> Result<conecrusher::dem::Engine, String> {
    let (mut e, _) = specimen(
        &HullSpec::irregular(0.05),
        20,
        3,
        "brittle",
        0.5,
        &Material::granite(),
        UnitQuaternion::identity(),
    )?;
    e.prepare().map_err(|x| x.to_string())?;
    Ok(e)
}

#[test]
fn a_non_finite_body_on_the_device_is_reported_by_index() -> Result<(), String> {
    let gpu = common::gpu()?;
    let mut e = small_rock()?;
    let mut dev = DeviceEngine::from_engine(&mut e, gpu)?;
    dev.step(3)?;
    dev.set_velocity(5, V3::new(f64::INFINITY, 0.0, 0.0))?;
    let err = dev.step(3).err().unwrap_or_default();
    assert!(err.contains("no longer finite"), "{err}");
    assert!(err.contains("body"), "{err}");
    assert!(dev.set_velocity(999, V3::zeros()).is_err());
    Ok(())
}

/// A 60-cell rock forced through at 1.5 × the critical time step: the device's energy guard
/// (the CPU engine's test, from the per-step records) reports the instability while every
/// value is still finite, and says so with the time steps; a stable run of the same rock
/// passes it.
#[test]
fn an_unstable_time_step_on_the_device_is_caught_by_its_energy_guard() -> Result<(), String> {
    let make = |factor: f64| -> Result<conecrusher::dem::Engine, String> {
        let (mut e, _) = specimen(
            &HullSpec::irregular(0.05),
            60,
            7,
            "linear-softening",
            0.5,
            &Material::granite(),
            UnitQuaternion::identity(),
        )?;
        let (crit, _, _) = e.critical_time_step();
        e.config.dt = Some(factor * crit);
        e.config.allow_unstable_dt = true;
        e.config.gravity = V3::zeros();
        let mut rng = Rng::new(5);
        for v in e.bodies.vel.iter_mut() {
            *v = V3::new(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            ) * 0.05;
        }
        e.prepare().map_err(|x| x.to_string())?;
        Ok(e)
    };
    let mut stable = DeviceEngine::from_engine(&mut make(0.5)?, common::gpu()?)?;
    stable.step(4000)?;
    let mut dev = DeviceEngine::from_engine(&mut make(1.5)?, common::gpu()?)?;
    let mut err = String::new();
    for _ in 0..200 {
        if let Err(e) = dev.step(16) {
            err = e;
            break;
        }
    }
    eprintln!("{err}");
    assert!(
        err.contains("energy grew") && err.contains("dt_crit"),
        "{err}"
    );
    let d = dev.read()?;
    assert!(d.vel.iter().all(|v| v.iter().all(|x| x.is_finite())));
    Ok(())
}

#[test]
fn a_scene_the_device_step_cannot_run_is_refused_with_the_reason() -> Result<(), String> {
    let gpu = common::gpu()?;
    let mut e = small_rock()?;
    let tilted = conecrusher::dem::walls::Wall::plane("platen", V3::zeros(), V3::z()).gyrating(
        conecrusher::dem::walls::Gyration {
            nutation: 0.01,
            phase: 0.0,
            eccentric_speed: 10.0,
            spin: 0.0,
            spin_speed: 0.0,
        },
    );
    e.add_wall(tilted);
    let err = DeviceEngine::from_engine(&mut e, gpu)
        .err()
        .unwrap_or_default();
    assert!(
        err.contains("platen") && err.contains("gyrates only walls of revolution"),
        "{err}"
    );
    Ok(())
}

/// A 60-cell rock dropped at 0.5 m/s onto a fixed plate with gravity, from 0.5 mm above it:
/// contact, compression and rebound stay elastic (no node reaches onset), so the device and
/// the CPU must agree over the whole impact. Tolerance as for free flight, with the contact's
/// clipping in f32 (relative to the plate's point) added: 2e-3 of the impact speed (8e-4
/// measured on lavapipe).
#[test]
fn device_and_cpu_agree_through_an_elastic_impact_on_a_plate() -> Result<(), String> {
    let gpu = common::gpu()?;
    let size = 0.05;
    let t = conecrusher::bench::template(&HullSpec::irregular(size), 60, 5)?;
    let (mut cpu, first) = granite_engine(&t, V3::new(0.0, 0.0, -9.81))?;
    let low = t
        .hull
        .vertices
        .iter()
        .map(|v| v.z)
        .fold(f64::INFINITY, f64::min);
    let speed = 0.5;
    cpu.spawn_rock(
        &t,
        first,
        V3::new(0.0, 0.0, 5e-4 - low),
        UnitQuaternion::identity(),
        1.0,
        V3::new(0.0, 0.0, -speed),
        V3::zeros(),
        &mut Rng::new(2),
    )
    .map_err(|e| e.to_string())?;
    cpu.add_wall(conecrusher::dem::walls::Wall::plane(
        "plate",
        V3::zeros(),
        V3::z(),
    ));
    cpu.prepare().map_err(|e| e.to_string())?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), gpu)?;
    // Approach (1 ms) plus the contact and rebound.
    let steps = (2.0e-3 / cpu.dt()).ceil() as u64;
    let mut min_vz = f64::INFINITY;
    let mut max_vz = f64::NEG_INFINITY;
    let mut worst: f64 = 0.0;
    let chunk = steps / 10;
    for _ in 0..10 {
        cpu.run_steps(chunk).map_err(|e| e.to_string())?;
        dev.step(chunk)?;
        let d = dev.read()?;
        let n = cpu.bodies.len() as f64;
        let vz: f64 = cpu.bodies.vel.iter().map(|v| v.z).sum::<f64>() / n;
        min_vz = min_vz.min(vz);
        max_vz = max_vz.max(vz);
        for i in 0..cpu.bodies.len() {
            worst = worst.max((d.vel[i] - cpu.bodies.vel[i]).norm());
        }
    }
    let broken = cpu.bonds.state.iter().filter(|s| s.broken).count();
    eprintln!(
        "impact: {} steps, mean v_z from {min_vz:.3} to {max_vz:.3} m/s, max |Δv| {worst:.3e} m/s, broken {broken} / {}",
        steps,
        dev.broken_nodes()?
    );
    assert!(max_vz > 0.1, "the rock rebounds");
    assert_eq!(broken, 0, "the impact stays elastic");
    assert_eq!(dev.broken_nodes()?, 0);
    assert!(worst < 2e-3 * speed, "velocity difference {worst}");
    Ok(())
}

/// Two 30-cell rocks flying at each other at 1 m/s (no gravity) meet, press and part: the
/// cell–cell contacts on the device against the CPU's, through the whole collision (elastic:
/// no node reaches onset). Tolerance 2e-3 of the closing speed, as for the plate.
#[test]
fn device_and_cpu_agree_through_a_collision_of_two_rocks() -> Result<(), String> {
    let gpu = common::gpu()?;
    let size = 0.04;
    let t = conecrusher::bench::template(&HullSpec::irregular(size), 30, 9)?;
    let (mut cpu, first) = granite_engine(&t, V3::zeros())?;
    let max_x = t
        .hull
        .vertices
        .iter()
        .map(|v| v.x)
        .fold(f64::NEG_INFINITY, f64::max);
    let min_x = t
        .hull
        .vertices
        .iter()
        .map(|v| v.x)
        .fold(f64::INFINITY, f64::min);
    let speed = 0.5;
    let mut rng = Rng::new(4);
    for (side, turn) in [(-1.0, 0.0), (1.0, 0.4)] {
        cpu.spawn_rock(
            &t,
            first,
            // Facing sides 0.2 mm from the middle plane (a turn about x keeps x extents).
            V3::new(
                if side < 0.0 {
                    -max_x - 2e-4
                } else {
                    -min_x + 2e-4
                },
                0.003 * side,
                0.0,
            ),
            UnitQuaternion::from_euler_angles(turn, 0.0, 0.0),
            1.0,
            V3::new(-side * speed, 0.0, 0.0),
            V3::zeros(),
            &mut rng,
        )
        .map_err(|e| e.to_string())?;
    }
    // Slide the right rock along x until its cells are 0.2 mm from touching the left rock's.
    let n = cpu.bodies.len() / 2;
    let overlaps = |e: &conecrusher::dem::Engine, dx: f64| {
        use conecrusher::dem::contact::narrow::{poly_poly, WorldPoly};
        let world = |i: usize, shift: f64| {
            let b = &e.bodies;
            let rot = b.quat[i].to_rotation_matrix().into_inner();
            WorldPoly::new(
                &e.shapes.shapes[b.shape[i] as usize],
                &(b.pos[i] + V3::new(shift, 0.0, 0.0)),
                &rot,
                b.scale[i],
            )
        };
        (0..n).any(|i| (n..2 * n).any(|j| poly_poly(&world(i, 0.0), &world(j, -dx)).is_some()))
    };
    let (mut lo, mut hi) = (0.0, 0.1);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if overlaps(&cpu, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    for i in n..2 * n {
        cpu.bodies.pos[i].x -= lo - 2e-4;
    }
    cpu.prepare().map_err(|e| e.to_string())?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), gpu)?;
    let steps = (1.5e-3 / cpu.dt()).ceil() as u64;
    let chunk = steps / 6;
    let mut worst: f64 = 0.0;
    let mut touched = false;
    for _ in 0..6 {
        cpu.run_steps(chunk).map_err(|e| e.to_string())?;
        dev.step(chunk)?;
        touched |= cpu.active_contacts > 0;
        let d = dev.read()?;
        for i in 0..cpu.bodies.len() {
            worst = worst.max((d.vel[i] - cpu.bodies.vel[i]).norm());
        }
    }
    let vx_left: f64 = cpu.bodies.vel[..n].iter().map(|v| v.x).sum::<f64>() / n as f64;
    let broken = cpu.bonds.state.iter().filter(|s| s.broken).count();
    eprintln!(
        "collision: {} steps, left rock's mean v_x {vx_left:.3} m/s after, max |Δv| {worst:.3e} m/s, broken {broken} / {}",
        steps,
        dev.broken_nodes()?
    );
    assert!(touched, "the rocks met");
    assert!(
        vx_left < 0.2 * speed,
        "the left rock was stopped or thrown back"
    );
    assert_eq!(broken, 0, "the collision stays elastic");
    assert!(worst < 2e-3 * 2.0 * speed, "velocity difference {worst}");
    Ok(())
}

/// The impact bench at 20 m/s (a 60-cell rock shatters on the plate) on both backends: the
/// broken-bond count and the fragments agree within a stated tolerance. After the first node
/// fails, f32 against f64 is a chaotic divergence (which node goes first decides the next),
/// so the counts can differ a little; measured on lavapipe: 1403 vs 1390 broken nodes (0.9%),
/// 29 vs 28 fragments. Asserted: 5% and 3 fragments.
#[test]
fn device_and_cpu_break_the_same_bonds_in_a_shattering_impact() -> Result<(), String> {
    use conecrusher::bench::impact::{run_impact_on, ImpactOptions};
    use conecrusher::gpu::select::BackendChoice;
    common::gpu()?;
    let o = ImpactOptions {
        cells: 60,
        speed: 20.0,
        size: 0.05,
        ..ImpactOptions::default()
    };
    let cpu = run_impact_on(&o, BackendChoice::Cpu)?;
    let dev = run_impact_on(&o, BackendChoice::Gpu)?;
    assert_eq!(cpu["backend"], "cpu");
    assert_eq!(dev["backend"], "gpu", "{}", dev["backend_note"]);
    assert!(dev["adapter"].is_string());
    let count = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let (bc, bd) = (count(&cpu, "broken_nodes"), count(&dev, "broken_nodes"));
    let (fc, fd) = (count(&cpu, "fragments"), count(&dev, "fragments"));
    eprintln!("broken nodes cpu {bc} gpu {bd}; fragments cpu {fc} gpu {fd}");
    assert!(bc > 0.5 * count(&cpu, "bond_nodes"), "the rock shatters");
    assert!((bd - bc).abs() <= 0.05 * bc, "broken nodes {bd} vs {bc}");
    assert!((fd - fc).abs() <= 3.0, "fragments {fd} vs {fc}");
    Ok(())
}

/// A 40-cell rock dropped at 0.5 m/s into a fixed funnel (a wall of revolution: a cone
/// narrowing downwards, solid outside it) lands on the sloping wall and bounces: the device's
/// tangent-plane contact with the profile against the CPU's, through the landing (elastic).
#[test]
fn device_and_cpu_agree_for_a_rock_landing_in_a_funnel() -> Result<(), String> {
    use conecrusher::geom::profile::{Profile, Solid};
    let gpu = common::gpu()?;
    let size = 0.03;
    let t = conecrusher::bench::template(&HullSpec::irregular(size), 40, 12)?;
    let (mut cpu, first) = granite_engine(&t, V3::new(0.0, 0.0, -9.81))?;
    // Cone r = 0.005 + 0.5 z (45° wall at 26.6° from the vertical), the rock off the axis.
    let funnel = Profile::new(vec![[0.105, 0.2], [0.005, 0.0]], Solid::Outside)?;
    cpu.add_wall(conecrusher::dem::walls::Wall::revolution(
        "funnel",
        funnel,
        V3::zeros(),
    ));
    let speed = 0.5;
    cpu.spawn_rock(
        &t,
        first,
        V3::new(0.004, 0.0, 0.06),
        UnitQuaternion::identity(),
        1.0,
        V3::new(0.0, 0.0, -speed),
        V3::zeros(),
        &mut Rng::new(3),
    )
    .map_err(|e| e.to_string())?;
    // Lower the rock until its nearest cell vertex is 0.05 mm from the wall.
    lower_to_clearance(&mut cpu, 0, 5e-5, 0.06, Clearance::Surface);
    cpu.prepare().map_err(|e| e.to_string())?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), gpu)?;
    let steps = (2.0e-3 / cpu.dt()).ceil() as u64;
    let chunk = steps / 6;
    let mut worst: f64 = 0.0;
    for _ in 0..6 {
        cpu.run_steps(chunk).map_err(|e| e.to_string())?;
        dev.step(chunk)?;
        let d = dev.read()?;
        for i in 0..cpu.bodies.len() {
            worst = worst.max((d.vel[i] - cpu.bodies.vel[i]).norm());
        }
    }
    let n = cpu.bodies.len() as f64;
    let vz: f64 = cpu.bodies.vel.iter().map(|v| v.z).sum::<f64>() / n;
    eprintln!("funnel: {steps} steps, mean v_z after {vz:.3} m/s, max |Δv| {worst:.3e} m/s");
    // Free fall would end at −0.52 m/s; the sloping wall takes part of it (the rock slides).
    assert!(vz > -0.45, "the wall slowed the fall: mean v_z {vz}");
    assert_eq!(cpu.bonds.state.iter().filter(|s| s.broken).count(), 0);
    assert!(worst < 2e-3 * speed, "velocity difference {worst}");
    Ok(())
}

/// Mohr–Coulomb bonds on the device: the 60-cell rock at 10 m/s on the plate (it cracks where
/// it lands, in compression and shear) with a bond friction angle of 40°, on both backends.
/// The broken-node counts agree within the shattering test's tolerance (5%), and the friction
/// changes the count by more than that on the CPU, so a device ignoring it would fail.
#[test]
fn device_and_cpu_agree_on_frictional_bonds_in_an_impact() -> Result<(), String> {
    use conecrusher::bench::impact::{run_impact_on, ImpactOptions};
    use conecrusher::gpu::select::BackendChoice;
    common::gpu()?;
    let at = |phi: f64, backend| {
        let o = ImpactOptions {
            cells: 60,
            speed: 10.0,
            size: 0.05,
            material: Material {
                bond_friction_angle_deg: phi,
                ..Material::granite()
            },
            ..ImpactOptions::default()
        };
        run_impact_on(&o, backend).map(|v| v["broken_nodes"].as_f64().unwrap_or(f64::NAN))
    };
    let plain = at(0.0, BackendChoice::Cpu)?;
    let cpu = at(40.0, BackendChoice::Cpu)?;
    let dev = at(40.0, BackendChoice::Gpu)?;
    eprintln!("broken nodes: φ 0° cpu {plain}; φ 40° cpu {cpu} gpu {dev}");
    assert!(
        (dev - cpu).abs() <= 0.05 * cpu,
        "broken nodes {dev} vs {cpu}"
    );
    assert!(
        (cpu - plain).abs() > 0.1 * plain,
        "friction changed {plain} → {cpu}"
    );
    Ok(())
}
