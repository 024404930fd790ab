//! Handing a rock over from the device to the host and back (as the crusher loop does at
//! every feed and discharge) must not strain it. A 60-cell granite rock spins at 55 rad/s in
//! free flight for 1000 steps (0.2 ms, 0.011 rad) on the device; it is written back to the
//! host and loaded again. A second test does the same after 4000 steps.
//!
//! Reference: the CPU engine from the same start. The bond openings the host forms from the
//! written-back positions and orientations must match the CPU's within 5e-10 m (1e-9 after
//! 4000 steps), the orientations within 1e-6 rad, and the first step after the reload must
//! load the rock as the CPU's next step does (largest force within 5% of the CPU's; after
//! 4000 steps within twice it). Measured on lavapipe: 6.3e-11 m, 1.4e-7 rad, 0.207 N against
//! 0.2035; after 4000 steps 2.0e-10 m, 0.30 N against 0.204. Earlier forms of the device fail:
//! while it multiplied an O(1) quaternion by each step's ~1e-5 rad turn in f32 (and summed the
//! displacement in one f32), it read back 2.3e-6 m, 2.2e-4 rad and 494 N; while it kept the
//! rotation since upload as one f32 vector sum, 1.2e-9 m and 0.22 N after 1000 steps, 4.1 N
//! after 4000 (the sum's rounding adds up as the square of the steps).

use conecrusher::dem::Engine;
use conecrusher::geom::V3;
use conecrusher::gpu::engine::DeviceEngine;
use conecrusher::rng::Rng;
use conecrusher::rock::HullSpec;
use nalgebra::UnitQuaternion;

mod common;
use common::granite_engine;

fn spinning_rock() -> Result<Engine, String> {
    let t = conecrusher::bench::template(&HullSpec::irregular(0.05), 60, 5)?;
    let (mut e, first) = granite_engine(&t, V3::new(0.0, 0.0, -9.81))?;
    e.spawn_rock(
        &t,
        first,
        V3::new(0.0, 0.0, 0.1),
        UnitQuaternion::identity(),
        1.0,
        V3::new(0.3, 0.0, -1.0),
        V3::new(50.0, -20.0, 10.0),
        &mut Rng::new(2),
    )
    .map_err(|e| e.to_string())?;
    e.prepare().map_err(|e| e.to_string())?;
    Ok(e)
}

/// Node k's opening x_j − x_i + R_j a_j − R_i a_i, m.
fn opening(e: &Engine, k: usize) -> V3 {
    let (i, j) = e.bonds.node_bodies(k);
    let b = &e.bodies;
    (b.pos[j] - b.pos[i]) + b.quat[j] * e.bonds.anchor_j[k] - b.quat[i] * e.bonds.anchor_i[k]
}

/// What a hand-over after `steps` steps gives: the largest difference of a node's opening
/// from the CPU's (m), the largest opening (m), the largest orientation difference (rad), and
/// the largest force in the first step after the reload on the device and on the CPU (N).
struct HandOver {
    worst: f64,
    elastic: f64,
    turn: f64,
    fdev: f64,
    fcpu: f64,
}

fn hand_over(steps: u64) -> Result<HandOver, String> {
    let start = spinning_rock()?;
    let mut cpu = start.clone();
    cpu.run_steps(steps).map_err(|e| e.to_string())?;
    let mut back = start.clone();
    let mut dev = DeviceEngine::from_engine(&mut back, common::gpu()?)?;
    dev.step(steps)?;
    dev.write_back(&mut back)?;
    let (mut worst, mut elastic, mut turn) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..cpu.bonds.len() {
        worst = worst.max((opening(&cpu, k) - opening(&back, k)).norm());
        elastic = elastic.max(opening(&cpu, k).norm());
    }
    for i in 0..cpu.bodies.len() {
        turn = turn.max(cpu.bodies.quat[i].angle_to(&back.bodies.quat[i]));
    }
    // Loaded again, the first step's bond forces against those of the CPU's next step.
    let mut cpu_next = cpu.clone();
    cpu_next.run_steps(1).map_err(|e| e.to_string())?;
    dev.reload(&mut back, None)?;
    dev.step(1)?;
    let d = dev.read()?;
    let fcpu = cpu_next
        .bodies
        .force
        .iter()
        .map(|f| f.norm())
        .fold(0.0, f64::max);
    let fdev = d.force.iter().map(|f| f.norm()).fold(0.0, f64::max);
    eprintln!(
        "after {steps} steps: openings read back within {worst:.3e} m of the CPU's (largest \
         elastic opening {elastic:.3e} m), orientations within {turn:.3e} rad; largest force \
         after the reload {fdev:.3e} N (CPU {fcpu:.3e} N)"
    );
    Ok(HandOver {
        worst,
        elastic,
        turn,
        fdev,
        fcpu,
    })
}

#[test]
fn a_rock_handed_over_from_the_device_carries_no_spurious_strain() -> Result<(), String> {
    let h = hand_over(1000)?;
    assert!(h.elastic > 0.0);
    assert!(h.worst < 5e-10, "openings read back off by {} m", h.worst);
    assert!(
        h.turn < 1e-6,
        "orientations read back off by {} rad",
        h.turn
    );
    assert!(
        (h.fdev - h.fcpu).abs() < 0.05 * h.fcpu,
        "the reload strains the rock: {} N against {} N",
        h.fdev,
        h.fcpu
    );
    Ok(())
}

/// Four times as long: a read-back error that adds up step after step shows here (it grew
/// as the square of the steps while the rotation since upload was one f32 sum).
#[test]
fn a_rock_handed_over_after_four_thousand_steps_carries_no_spurious_strain() -> Result<(), String> {
    let h = hand_over(4000)?;
    assert!(h.worst < 1e-9, "openings read back off by {} m", h.worst);
    assert!(
        h.fdev < 2.0 * h.fcpu,
        "the reload strains the rock: {} N against {} N",
        h.fdev,
        h.fcpu
    );
    Ok(())
}
