//! The lab crusher on both backends (lavapipe in CI). Both continue from one state of the CPU
//! run at 0.5 s (the chamber filled, product leaving), for three revolutions at 600 rpm.
//!
//! What sets the tolerance: the device steps in f32, and the first crack or contact that opens
//! a step apart sends the two runs' rock fragments on different paths (chaotic divergence).
//! The machine-level averages over three revolutions are then sums over a few dozen cells,
//! a handful of pinches and a few product particles, so they agree only to what such a small
//! sample allows: power, pressure and crushing force within 30%, P80 within 25%, and the
//! throughput within three of the largest product particles leaving in the window (a handful
//! leave in it: one more or one fewer moves it by tens of per cent). The mass balance holds
//! exactly on both. At the same state the two agree within 1% (the next test), so what the
//! averages differ by is the trajectories', not a bias of the device's sums.
//! Measured (lavapipe, 2026-12-15): CPU 1.529e-3 kW, device 1.239e-3 (−19%), pressure
//! −0.7%, throughput −45% (9.4e-3 t/h, 1.7 of the largest particle), P80 −5.7%. Device runs
//! started 1, 2, 3, 5 nm apart: 1.61, 1.56, 1.92, 1.20e-3 kW, and 1.37e-3 from the start
//! itself: mean 1.53e-3 against the CPU's 1.50–1.69e-3. Until the rotation since upload was
//! kept in quanta the device sat above the CPU in every comparison (seven runs 1.9–2.4e-3 kW,
//! +40% in this test): its f32 sum of the rotation rounded the same way step after step, so
//! the rocks read back at each hand-over (every feed) carried strain (docs/gpu.md).
//! 2026-12-17, lavapipe: CPU 1.834e-3 kW, 1.790e-2 kN; device 1.731e-3 kW (−5.6%), 2.262e-2
//! kN (+26%), pressure +3.8%. The CPU from the same state shifted by 1, 2, 3 nm (every body
//! alike) moved by at most 0.3% in power and 0.6% in crushing force (throughput once −10%):
//! one rounding at the start grows less in 0.3 s than the device's f32 rounding at every
//! step, so the CPU's own spread understates the device's.

use conecrusher::crusher::{Crusher, Outputs, Scene};

mod common;

fn show(label: &str, o: &Outputs) {
    eprintln!(
        "{label}: power {:.4e} kW, pressure {:.4e} MPa, crushing force {:.4e} kN, \
         throughput {:.4e} t/h, P80 {:.3} mm, hold-up {:.4e} kg",
        o.power_kw, o.pressure_mpa, o.crushing_force_kn, o.throughput_tph, o.p80_mm, o.holdup_kg
    );
}

/// Left out of the suite for its cost (0.3 s of the lab on the device, about 6 min on
/// lavapipe, the suite's longest test): `cargo test --release --test gpu_crusher --
/// --ignored` runs it. The next test checks the same sums from the same states every run.
#[test]
#[ignore = "about 6 min on lavapipe: cargo test --release --test gpu_crusher -- --ignored"]
fn the_lab_crusher_averages_agree_on_cpu_and_device() -> Result<(), String> {
    let mut start = Crusher::new(Scene::lab())?;
    start.advance_to(0.5)?;
    let end = 0.8;
    let mut cpu = start.clone();
    cpu.advance_to(end)?;
    let mut on_device = start.clone();
    on_device.set_backend(common::device_backend(&start)?);
    on_device.advance_to(end)?;
    // The CPU from the state shifted by 1 nm, every body alike (no bond strained): its own
    // chaotic spread from one such error, where the device makes f32's every step.
    let mut nudged = start.clone();
    for p in nudged.engine.bodies.pos.iter_mut() {
        p.x += 1e-9;
    }
    nudged.advance_to(end)?;
    let (a, b, c) = (
        cpu.outputs_over_last(3),
        on_device.outputs_over_last(3),
        nudged.outputs_over_last(3),
    );
    show("cpu", &a);
    show("device", &b);
    show("cpu, 1 nm moved", &c);
    for (label, run) in [("cpu", &cpu), ("device", &on_device)] {
        let err = run.mass_balance_error_kg();
        eprintln!(
            "{label}: {} revolutions, {} cells max, mass balance error {err:.1e} kg",
            run.sensors.revolutions.len(),
            run.cells_max
        );
        assert!(err.abs() < 1e-12, "{label} loses mass: {err}");
    }
    assert_eq!(
        cpu.sensors.revolutions.len(),
        on_device.sensors.revolutions.len()
    );
    let near = |x: f64, y: f64, rel: f64| (x - y).abs() <= rel * x.abs().max(y.abs());
    assert!(near(a.power_kw, b.power_kw, 0.3), "power");
    assert!(near(a.pressure_mpa, b.pressure_mpa, 0.3), "pressure");
    assert!(a.crushing_force_kn > 0.0, "the mantle crushed nothing");
    assert!(
        near(a.crushing_force_kn, b.crushing_force_kn, 0.3),
        "crushing force"
    );
    // Throughput: within three of the largest particles leaving in the window (t/h).
    let revs = &cpu.sensors.revolutions;
    let (t0, t1) = (revs[revs.len() - 3].t_start, revs[revs.len() - 1].t_end);
    let largest = [&cpu, &on_device]
        .iter()
        .flat_map(|r| r.products.iter())
        .filter(|p| p.time > t0 && p.time <= t1)
        .map(|p| p.mass)
        .fold(0.0, f64::max);
    let particle_tph = largest / (t1 - t0) * 3.6;
    eprintln!("largest product particle in the window: {largest:.3e} kg = {particle_tph:.3e} t/h");
    assert!(
        (a.throughput_tph - b.throughput_tph).abs() <= 3.0 * particle_tph,
        "throughput"
    );
    assert!(near(a.p80_mm, b.p80_mm, 0.25), "P80");
    Ok(())
}

/// The averages above differ by what chaos makes of a few pinches; at the same state the two
/// backends must agree closely. From 30 states of the CPU run, 0.01 s apart from 0.5 s, each
/// backend takes one step, and the mantle's crushing force (Σ F·n), power (Σ F·v) and
/// vertical force are compared: every state where the mantle presses with over 10 N within
/// 1%, and the sums over all states within 1% (measured, lavapipe 2026-12-17: worst state
/// 0.49%, sums −0.03%, −0.06%, −0.05%).
#[test]
fn at_the_same_state_the_mantle_forces_agree_on_cpu_and_device() -> Result<(), String> {
    let mut c = Crusher::new(Scene::lab())?;
    c.advance_to(0.5)?;
    let dev = common::device_backend(&c)?;
    let dt = c.engine.dt();
    let (mut cpu, mut device) = ([0.0; 3], [0.0; 3]);
    let (mut pressed, mut worst) = (0, 0.0f64);
    for _ in 0..30 {
        let t = c.time();
        let mut a = c.clone();
        a.advance_to(t + 1.5 * dt)?;
        let mut b = c.clone();
        b.set_backend(dev.clone());
        b.advance_to(t + 1.5 * dt)?;
        let (wa, wb) = (a.mantle_wall(), b.mantle_wall());
        let (x, y) = (
            [wa.normal_force, wa.power, wa.force.z],
            [wb.normal_force, wb.power, wb.force.z],
        );
        if x[0] > 10.0 {
            pressed += 1;
            let rel = (y[0] - x[0]).abs() / x[0];
            worst = worst.max(rel);
            assert!(
                rel < 0.01,
                "at t = {t:.3} s: crushing force {} N on the CPU, {} N on the device",
                x[0],
                y[0]
            );
        }
        for k in 0..3 {
            cpu[k] += x[k];
            device[k] += y[k];
        }
        c.advance_to(t + 0.01)?;
    }
    eprintln!(
        "{pressed} states pressed over 10 N, worst {worst:.2e}; sums (crushing N, power W, \
         vertical N) cpu {cpu:?}, device {device:?}"
    );
    assert!(
        pressed >= 5,
        "only {pressed} states with the mantle pressing"
    );
    for (k, what) in ["crushing force", "power", "vertical force"]
        .iter()
        .enumerate()
    {
        assert!(
            (device[k] - cpu[k]).abs() <= 0.01 * cpu[k].abs(),
            "{what}: {} on the CPU, {} on the device",
            cpu[k],
            device[k]
        );
    }
    Ok(())
}

/// Between hand-overs the state stays on the device; the host skips a discharge pass when the
/// device's watch flags nothing it could take out. Checked against the same run with the
/// state brought back after every batch and every pass run (which errs if a pass takes out
/// what the watch had not flagged): the two runs are the same to the last bit, since reloads
/// happen at the same batches in both.
#[test]
fn keeping_the_state_on_the_device_changes_nothing() -> Result<(), String> {
    let mut start = Crusher::new(Scene::lab())?;
    start.advance_to(0.5)?;
    let end = 0.55;
    let dev = common::device_backend(&start)?;
    let mut kept = start.clone();
    kept.set_backend(dev.clone());
    kept.advance_to(end)?;
    let (uploads, batches) = (dev.uploads(), ((end - 0.5) / 1e-3).round());
    eprintln!("{uploads} uploads for {batches} batches of 1 ms");
    assert!(
        (uploads as f64) < 0.5 * batches,
        "the state stays on the device"
    );
    let mut checked = start.clone();
    checked.set_backend(dev);
    checked.advance_on_device_checked(end)?;
    let (a, b) = (kept.outputs(), checked.outputs());
    show("state kept on the device", &a);
    show("brought back every batch", &b);
    eprintln!(
        "products {} / {}, cells {} / {}",
        kept.products.len(),
        checked.products.len(),
        kept.engine.bodies.len(),
        checked.engine.bodies.len()
    );
    assert_eq!(kept.engine.bodies.pos, checked.engine.bodies.pos);
    assert_eq!(kept.products, checked.products);
    assert_eq!(a, b);
    assert!(kept.mass_balance_error_kg().abs() < 1e-12);
    Ok(())
}

/// The device's watch flags what the crushing-strength rule crumbles: the lab scene with only
/// that rule (σ_c 50 MPa; the overlap limit set out of reach) from the CPU's state at 0.52 s,
/// stepped on the device with the state brought back after every batch, which errs if a pass
/// takes out a cell the watch had not flagged. The CPU run crumbles a cell at 0.532 s; the
/// device must crumble at least one in the window, and the mass balance holds.
#[test]
fn the_device_watch_flags_what_the_crushing_strength_crumbles() -> Result<(), String> {
    let mut scene = Scene::lab();
    scene.fidelity.crumble_overlap = 1.0;
    scene.fidelity.crumble_stress_mpa = Some(50.0);
    let mut start = Crusher::new(scene)?;
    start.advance_to(0.52)?;
    let before = start.fines_kg;
    let mut checked = start.clone();
    checked.set_backend(common::device_backend(&start)?);
    checked.advance_on_device_checked(0.545)?;
    let crumbled = checked.fines_kg - before;
    eprintln!("fines crumbled on the device from 0.52 to 0.545 s: {crumbled:.3e} kg");
    assert!(crumbled > 0.0, "nothing crumbled by stress on the device");
    assert!(checked.mass_balance_error_kg().abs() < 1e-12);
    Ok(())
}

/// Feed finer than the smallest rock bypasses the chamber on the device's loop as on the
/// CPU's: the lab scene fed 40 % below 10 mm, from the CPU's state at 0.3 s, to 0.33 s on
/// either. The bypass is host-side bookkeeping of the feed, so its product records (times,
/// masses, sizes) are the CPU's to the last bit, and the device run's mass balance holds.
#[test]
fn feed_that_bypasses_the_chamber_is_passed_on_alike_on_the_device() -> Result<(), String> {
    let mut start = Crusher::new(Scene::lab())?;
    start.set_feed_passing(&[5.0, 8.0, 10.0, 16.0], &[0.0, 0.25, 0.4, 1.0])?;
    start.advance_to(0.3)?;
    let mut cpu = start.clone();
    cpu.advance_to(0.33)?;
    let mut dev = start.clone();
    dev.set_backend(common::device_backend(&start)?);
    dev.advance_to(0.33)?;
    let bypass = |c: &Crusher| -> Vec<_> {
        c.products
            .iter()
            .filter(|p| p.bypass)
            .map(|p| (p.time, p.mass, p.sieve))
            .collect()
    };
    assert!(bypass(&cpu).len() > bypass(&start).len());
    assert_eq!(bypass(&dev), bypass(&cpu));
    assert_eq!(dev.feeder.bypassed, cpu.feeder.bypassed);
    assert!(dev.mass_balance_error_kg().abs() < 1e-12);
    Ok(())
}
