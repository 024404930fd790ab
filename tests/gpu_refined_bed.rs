//! The device's contact stage where its loops are longest: a bed of freshly refined sub-cells
//! round the rock cells their parents were bonded to (lavapipe in CI). The lab scene with
//! cells that crumble easily (a twentieth of the default overlap), refined into 8 down to
//! 1 mm, is run on the CPU to the first discharge pass after 0.528 s that refines a cell;
//! from there one step on the device and one on the CPU. A rock cell there has up to 46
//! candidates within reach, and its invocation iterates ~5,000 times a candidate (the clip's
//! faces × planes × vertices). Reference: the CPU's f64 clip. Asserted: either every body's
//! overlap with other cells is within 1 % (+ 1e-13 m³) of the CPU's, or the device says its
//! compiler ended the stage's loops early (lavapipe's llvmpipe ends all loops of an
//! invocation after 65,535 iterations in all, silently: a rock cell then kept 5 of its 10
//! contacts, the last pair clipped to 0.45–3.8 × its volume, and the run blew up 25 steps
//! later). What may not happen is an answer that is off with no error.

use conecrusher::crusher::{Crusher, Scene};
use conecrusher::gpu::engine::DeviceEngine;

mod common;

#[test]
fn a_refined_bed_on_the_device_matches_the_cpu_clip_or_says_its_loops_were_cut(
) -> Result<(), String> {
    let mut scene = Scene::lab();
    scene.fidelity.crumble_overlap = 0.0075;
    scene.fidelity.refine_into = 8;
    scene.fidelity.min_fragment_mm = Some(1.0);
    scene.output.snapshot_interval_s = 0.0;
    let mut c = Crusher::new(scene)?;
    c.advance_to(0.528)?;
    let mut t = c.engine.time;
    let mut e = loop {
        let before = c.resolution.cells_refined;
        t += c.engine.dt();
        c.advance_to(t)?;
        if c.resolution.cells_refined > before {
            break c.engine.clone();
        }
        if t > 0.54 {
            return Err("no cell was refined between 0.528 and 0.54 s".into());
        }
    };
    let mut d = DeviceEngine::from_engine(&mut e.clone(), common::gpu()?)?;
    let stepped = d.step(1);
    e.run_steps(1).map_err(|x| x.to_string())?;
    if let Err(msg) = stepped {
        eprintln!("on {}: {msg}", d.adapter());
        assert!(
            msg.contains("ended a contact stage's loops") && msg.contains("--backend cpu"),
            "{msg}"
        );
        return Ok(());
    }
    let dev = d.read()?;
    for i in 0..e.bodies.len() {
        let (cpu, gpu) = (e.cell_overlap[i], dev.cell_overlap[i]);
        assert!(
            (gpu - cpu).abs() <= 1e-2 * cpu.abs() + 1e-13,
            "body {i}: cell overlap {gpu:.3e} m³ on the device, {cpu:.3e} m³ on the CPU"
        );
    }
    Ok(())
}
