//! Moving walls on the device against the CPU engine (lavapipe in CI): a rock landing on a
//! gyrating, rising cone (the mantle's motion), the wall's force, torque and power summed on
//! the device, the hydraulics that carry the mantle against their closed-form motion, and a
//! hand-over to the host and back in the middle of a sliding contact.

use conecrusher::dem::walls::{Gyration, Wall};
use conecrusher::dem::Engine;
use conecrusher::geom::profile::{Profile, Solid};
use conecrusher::geom::V3;
use conecrusher::gpu::engine::DeviceEngine;
use conecrusher::gpu::walls::Hydraulics;
use conecrusher::rng::Rng;
use conecrusher::rock::HullSpec;
use nalgebra::UnitQuaternion;

mod common;
use common::{granite_engine, lower_to_clearance, Clearance};

/// A cone like a mantle (solid inside, apex 5 cm below the pivot at z = 0.3 m, widening to
/// r = 0.1 m 25 cm below it), gyrating at 60 rad/s with a 0.02 rad nutation, spinning at
/// 2 rad/s and rising at 20 mm/s; its surface under the rock moves at ~0.2 m/s.
fn mantle() -> Result<Wall, String> {
    let profile = Profile::new(vec![[0.0, -0.05], [0.1, -0.25]], Solid::Inside)?;
    let mut w = Wall::revolution("mantle", profile, V3::new(0.0, 0.0, 0.3)).gyrating(Gyration {
        nutation: 0.02,
        phase: 0.3,
        eccentric_speed: 60.0,
        spin: 0.0,
        spin_speed: 2.0,
    });
    w.velocity = V3::new(0.0, 0.0, 0.02);
    Ok(w)
}

/// A 40-cell rock 0.05 mm above the gyrating cone at r ≈ 5 cm, falling at 0.5 m/s.
fn rock_on_mantle() -> Result<Engine, String> {
    let t = conecrusher::bench::template(&HullSpec::irregular(0.03), 40, 12)?;
    let (mut e, first) = granite_engine(&t, V3::new(0.0, 0.0, -9.81))?;
    e.add_wall(mantle()?);
    e.spawn_rock(
        &t,
        first,
        V3::new(0.05, 0.0, 0.26),
        UnitQuaternion::identity(),
        1.0,
        V3::new(0.0, 0.0, -0.5),
        V3::zeros(),
        &mut Rng::new(3),
    )
    .map_err(|e| e.to_string())?;
    lower_to_clearance(&mut e, 0, 5e-5, 0.15, Clearance::TangentPlane);
    e.prepare().map_err(|e| e.to_string())?;
    Ok(e)
}

/// The landing on the moving cone (elastic: no node fails). The rock's velocity agrees to
/// 2e-3 of the impact speed (f32 against f64, as the fixed-wall tests); single cells to 5e-2
/// of it, because the landing on a slope sets the cells vibrating against each other and
/// stick–slip on the cone amplifies rounding in that vibration (the same landing on the cone
/// held still differs as much: the motion adds nothing measurable). The wall's force, torque,
/// power and normal force, summed on the device, agree with the CPU's to 2% of their peaks
/// over the run.
#[test]
fn device_and_cpu_agree_for_a_rock_landing_on_a_gyrating_mantle() -> Result<(), String> {
    let gpu = common::gpu()?;
    let mut cpu = rock_on_mantle()?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), gpu)?;
    let steps = (2.0e-3 / cpu.dt()).ceil() as u64;
    let chunk = steps / 8;
    let (mut dv, mut df, mut dt, mut dp): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let mut dm: f64 = 0.0;
    let (mut f_peak, mut t_peak, mut p_peak): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut dn, mut n_peak): (f64, f64) = (0.0, 0.0);
    for _ in 0..8 {
        cpu.run_steps(chunk).map_err(|e| e.to_string())?;
        dev.step(chunk)?;
        let d = dev.read()?;
        let mut mean = V3::zeros();
        for i in 0..cpu.bodies.len() {
            dv = dv.max((d.vel[i] - cpu.bodies.vel[i]).norm());
            mean += (d.vel[i] - cpu.bodies.vel[i]) * cpu.bodies.mass[i];
        }
        let mass: f64 = cpu.bodies.mass.iter().sum();
        dm = dm.max(mean.norm() / mass);
        let m = dev.machine()?;
        let w = &cpu.walls[0];
        df = df.max((m.force[0] - w.force).norm());
        dt = dt.max((m.torque[0] - w.torque).norm());
        dp = dp.max((m.power[0] - w.power).abs());
        dn = dn.max((m.normal_force[0] - w.normal_force).abs());
        n_peak = n_peak.max(w.normal_force.abs());
        f_peak = f_peak.max(w.force.norm());
        t_peak = t_peak.max(w.torque.norm());
        p_peak = p_peak.max(w.power.abs());
    }
    eprintln!(
        "gyrating mantle: {steps} steps; max |Δv| {dv:.3e} m/s (of the rock's mean {dm:.3e}); |ΔF| {df:.3e} of {f_peak:.3e} N, \
         |Δτ| {dt:.3e} of {t_peak:.3e} N·m, |ΔP| {dp:.3e} of {p_peak:.3e} W, \
         |ΔF_n| {dn:.3e} of {n_peak:.3e} N"
    );
    assert_eq!(cpu.bonds.state.iter().filter(|s| s.broken).count(), 0);
    assert!(f_peak > 0.0 && p_peak > 0.0, "the rock met the moving wall");
    assert!(dm < 2e-3 * 0.5, "rock velocity difference {dm}");
    assert!(dv < 5e-2 * 0.5, "cell velocity difference {dv}");
    assert!(df < 0.02 * f_peak, "force {df} of {f_peak}");
    assert!(dt < 0.02 * t_peak, "torque {dt} of {t_peak}");
    assert!(dp < 0.02 * p_peak, "power {dp} of {p_peak}");
    assert!(
        n_peak > 0.0 && dn < 0.02 * n_peak,
        "normal force {dn} of {n_peak}"
    );
    Ok(())
}

/// Host and device hand the state over mid-contact (write_back, reload): a single cell on a
/// plane inclined at 10°, rattling and creeping on it under gravity, its friction spring
/// loaded. Carried across the hand-over, the wall's force in the step after it is the
/// uninterrupted run's to 1e-3 of the weight (f32 re-rounding; one step, so the rattling has
/// no time to amplify it); dropped, it differs a hundred times more (the cell slides, so the
/// friction comes back near its Coulomb limit within the step, but not to it): the check that
/// the spring is what the hand-over carries.
#[test]
fn a_hand_over_to_the_host_and_back_keeps_the_friction_spring() -> Result<(), String> {
    let t = conecrusher::bench::template(&HullSpec::irregular(0.01), 1, 4)?;
    let (mut e, first) = granite_engine(&t, V3::new(0.0, 0.0, -9.81))?;
    let tilt = 10f64.to_radians();
    e.add_wall(Wall::plane(
        "slope",
        V3::new(0.0, 0.0, 0.2),
        V3::new(tilt.sin(), 0.0, tilt.cos()),
    ));
    e.spawn_rock(
        &t,
        first,
        V3::new(0.0, 0.0, 0.25),
        UnitQuaternion::identity(),
        1.0,
        V3::zeros(),
        V3::zeros(),
        &mut Rng::new(3),
    )
    .map_err(|e| e.to_string())?;
    lower_to_clearance(&mut e, 0, 0.0, 0.1, Clearance::TangentPlane);
    e.prepare().map_err(|e| e.to_string())?;
    // Settle on the CPU (2 ms), so that the spring holds the cell, then hand over.
    e.run_steps((2e-3 / e.dt()).ceil() as u64)
        .map_err(|e| e.to_string())?;
    let weight = e.bodies.mass[0] * 9.81;
    let n = (0.2e-3 / e.dt()).ceil() as u64;
    let mut whole = DeviceEngine::from_engine(&mut e.clone(), common::gpu()?)?;
    whole.step(n + 1)?;
    let f = whole.machine()?.force[0];
    let run = |keep_springs: bool| -> Result<(f64, f64), String> {
        let mut host = e.clone();
        let mut dev = DeviceEngine::from_engine(&mut host, common::gpu()?)?;
        dev.step(n)?;
        dev.write_back(&mut host)?;
        let spring = host
            .contact_history()
            .iter()
            .map(|c| c.1.norm())
            .fold(0.0, f64::max);
        if !keep_springs {
            let (overlap, cells) = (host.overlap.clone(), host.cell_overlap.clone());
            host.adopt_contacts(Vec::new(), overlap, cells);
        }
        dev.reload(&mut host, None)?;
        dev.step(1)?;
        Ok(((dev.machine()?.force[0] - f).norm(), spring))
    };
    let ((kept, spring), (dropped, _)) = (run(true)?, run(false)?);
    eprintln!(
        "hand-over on a slope: friction spring {spring:.3e} N (weight {weight:.3e} N); the wall \
         force after the hand-over {kept:.3e} N from the uninterrupted run's with the spring \
         carried, {dropped:.3e} N with it dropped"
    );
    assert!(
        spring > 0.05 * weight,
        "the spring carries load at the hand-over"
    );
    assert!(kept < 1e-3 * weight, "force difference {kept}");
    assert!(
        dropped > 100.0 * kept,
        "dropping the spring changes the force: {dropped}"
    );
    Ok(())
}

/// The hydraulics on the device with no load on the mantle (the pressure is the shaft's weight
/// over the piston) against the CPU crusher's law stepped in f64 on the host: below the
/// relief pressure the mantle rises at the setting rate and stops at its setpoint; above it,
/// it gives way at the relief rate to the end of its travel and chatters there (in relief
/// again as soon as it is back above the end). Tolerance: f32 accumulation of a
/// sub-millimetre offset over 3000 steps, 1e-7 m (4e-4 of the motion), and at the end of
/// travel one step's relief motion, where f32 may chatter a step apart from f64.
#[test]
fn device_hydraulics_follow_setting_and_relief_rates() -> Result<(), String> {
    let t = conecrusher::bench::template(&HullSpec::irregular(0.02), 8, 5)?;
    let (mut e, first) = granite_engine(&t, V3::zeros())?;
    let mut w = mantle()?;
    w.velocity = V3::zeros();
    e.add_wall(w);
    // One rock far from the cone (the device step needs a body).
    e.spawn_rock(
        &t,
        first,
        V3::new(1.0, 0.0, 0.0),
        UnitQuaternion::identity(),
        1.0,
        V3::zeros(),
        V3::zeros(),
        &mut Rng::new(1),
    )
    .map_err(|e| e.to_string())?;
    e.prepare().map_err(|e| e.to_string())?;
    let dt = e.dt();
    let n = 3000usize;
    let (weight, area, setting, relief_rate) = (49.05, 2.8e-3, 0.02, 1.0);
    // The setpoint is reached, and the end of travel in relief, at step 1500.
    let (target, travel) = (setting * 1500.0 * dt, relief_rate * 1500.0 * dt);
    let mut dev = DeviceEngine::from_engine(&mut e.clone(), common::gpu()?)?;
    for relief_pressure in [2.0 * weight / area, 0.5 * weight / area] {
        let hyd = Hydraulics {
            wall: 0,
            offset: 0.0,
            target,
            setting_rate: setting,
            relief_rate,
            relief_pressure,
            travel,
            weight,
            piston_area: area,
            relieving: false,
            free_spin: None,
        };
        dev.reload(&mut e.clone(), Some(&hyd))?;
        dev.step(n as u64)?;
        let m = dev.machine()?;
        assert_eq!(m.records.len(), n);
        // The CPU crusher's law (Crusher::step) in f64.
        let (mut h, mut worst, mut relieving) = (0.0f64, 0.0f64, 0);
        for r in &m.records {
            let in_relief = weight / area > relief_pressure && h > -travel;
            let v = if in_relief {
                -relief_rate
            } else {
                ((target - h) / dt).clamp(-setting, setting)
            };
            h += v * dt;
            // Both must agree on relief but where f32 and f64 disagree whether the mantle has
            // reached the end of its travel (within the tolerance of it).
            let at_end = (h + travel).abs() < 2.0 * relief_rate * dt;
            assert!(
                r.relieving == in_relief || at_end,
                "relief {} vs {in_relief} at offset {h:.4e} m",
                r.relieving
            );
            // At the end of travel the relief chatters by one step's motion either side, and
            // f32 may chatter a step apart from f64.
            let allowed = if at_end { 1.1 * relief_rate * dt } else { 1e-7 };
            worst = worst.max((r.offset - h).abs() / allowed);
            relieving += usize::from(in_relief);
        }
        let end = m.records[n - 1].offset;
        eprintln!(
            "hydraulics (relief {relief_pressure:.3e} Pa): end offset {end:.4e} m, worst \
             error {worst:.3e} of the allowed, {relieving} relieving steps"
        );
        assert!(worst < 1.0, "offset off by {worst} of the allowed");
        if relief_pressure > weight / area {
            assert!((end - target).abs() < 1e-7 && relieving == 0);
        } else {
            assert!((end + travel).abs() < relief_rate * dt + 1e-7 && relieving > 1000);
        }
    }
    Ok(())
}

/// Free spin on the device: the mantle of the gyrating-cone landing, light (1e-5 kg·m²) and
/// on a bearing of 1e-3 N·m, turned by the rock's friction. Each step's spin speed on the
/// device against the CPU crusher's Coulomb law (`Crusher::update_free_spin`) replayed in
/// f64 from the device's own axial torques: within the bound of one f32 rounding of the spin
/// speed per step (steps × ε × |ψ̇|).
#[test]
fn device_free_spin_follows_the_coulomb_bearing_law() -> Result<(), String> {
    let mut e = rock_on_mantle()?;
    let (inertia, friction) = (1e-5, 1e-3);
    let hyd = Hydraulics {
        wall: 0,
        offset: 0.0,
        target: 0.0,
        setting_rate: 0.0,
        relief_rate: 0.0,
        relief_pressure: 1e12,
        travel: 1.0,
        weight: 0.0,
        piston_area: 1.0,
        relieving: false,
        free_spin: Some((inertia, friction)),
    };
    let mut dev = DeviceEngine::new(common::gpu()?)?;
    dev.reload(&mut e, Some(&hyd))?;
    let n = (2e-3 / e.dt()).ceil() as usize;
    let n = n.min(conecrusher::gpu::walls::RECORD_STEPS);
    dev.step(n as u64)?;
    let m = dev.machine()?;
    let dt = e.dt();
    let mut s = e.walls[0].gyration.map_or(0.0, |g| g.spin_speed);
    let s0 = s;
    let mut worst: f64 = 0.0;
    for r in &m.records {
        // Crusher::update_free_spin in f64.
        let tau = r.axial_torque;
        s = if s == 0.0 && tau.abs() <= friction {
            0.0
        } else {
            let dir = if s != 0.0 { s.signum() } else { tau.signum() };
            let next = s + dt * (tau - friction * dir) / inertia;
            if s != 0.0 && next.signum() != s.signum() {
                0.0
            } else {
                next
            }
        };
        worst = worst.max((r.spin_speed - s).abs());
    }
    let change = (s - s0).abs();
    eprintln!(
        "free spin: {n} steps, spin {s0:.3} → {s:.3} rad/s, device against the law {worst:.3e} rad/s"
    );
    assert!(change > 0.1, "the rock turned the mantle: {change}");
    let bound = n as f64 * f32::EPSILON as f64 * s.abs().max(s0.abs());
    assert!(worst < bound, "spin off by {worst} (bound {bound})");
    Ok(())
}
