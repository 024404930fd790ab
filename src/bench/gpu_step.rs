//! Bench of the engine step on both backends: `rocks` bonded granite rocks of `cells` cells
//! each (one template, tessellated once, placed on a cubic lattice), spinning in free space,
//! stepped `steps` times by the CPU engine (f64, all threads) and by the device (f32), both
//! with their broad and narrow phases running, as cell-steps per second, with the device
//! memory per cell. Many rocks give a GPU the hundreds of thousands of cells it needs to be
//! busy without tessellating one huge rock.

use crate::bench::{bench_engine, dem_err, template};
use crate::dem::Material;
use crate::geom::V3;
use crate::gpu::context::Gpu;
use crate::gpu::engine::DeviceEngine;
use crate::rng::Rng;
use crate::rock::HullSpec;
use nalgebra::UnitQuaternion;
use serde::Serialize;
use std::time::Instant;

/// Settings of the bench.
#[derive(Clone, Debug)]
pub struct GpuStepOptions {
    /// Cells of each rock.
    pub cells: usize,
    /// Rocks (copies of one template).
    pub rocks: usize,
    /// Steps on each backend.
    pub steps: u64,
    /// Bond law.
    pub law: String,
    /// Seed of the tessellation.
    pub seed: u64,
}

impl Default for GpuStepOptions {
    fn default() -> Self {
        GpuStepOptions {
            cells: 2000,
            rocks: 1,
            steps: 200,
            law: "linear-softening".into(),
            seed: 1,
        }
    }
}

/// What the bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct GpuStepReport {
    /// The adapter of the device run.
    pub adapter: String,
    /// Bond law.
    pub law: String,
    /// Cells in all.
    pub cells: usize,
    /// Rocks.
    pub rocks: usize,
    /// Bond nodes.
    pub nodes: usize,
    /// Steps on each backend.
    pub steps: u64,
    /// CPU cell-steps per second.
    pub cpu_cell_steps_per_s: f64,
    /// Device cell-steps per second (upload and read-back excluded).
    pub gpu_cell_steps_per_s: f64,
    /// gpu / cpu.
    pub speedup: f64,
    /// Device bytes per cell (bodies, faces, nodes, incidence).
    pub device_bytes_per_cell: f64,
}

/// Run the bench on the first adapter.
pub fn run_gpu_step(o: &GpuStepOptions) -> Result<GpuStepReport, String> {
    if o.cells < 2 || o.steps == 0 || o.rocks == 0 {
        return Err("cells must be at least 2, rocks and steps positive".into());
    }
    let size = 0.1;
    let t = template(&HullSpec::irregular(size), o.cells, o.seed)?;
    let mut cpu = bench_engine(&o.law, 0.5, &Material::granite())?;
    let first = cpu.register_template(&t);
    // A cubic lattice of rocks 2.5 sizes apart (they never touch while they spin).
    let side = (o.rocks as f64).cbrt().ceil() as usize;
    let spin = V3::new(20.0, -10.0, 30.0);
    for k in 0..o.rocks {
        let (a, b, c) = (k % side, (k / side) % side, k / (side * side));
        let centre = V3::new(a as f64, b as f64, c as f64) * (2.5 * size);
        let from = cpu.bodies.len();
        cpu.spawn_rock(
            &t,
            first,
            centre,
            UnitQuaternion::identity(),
            1.0,
            V3::zeros(),
            V3::zeros(),
            &mut Rng::new(o.seed ^ 0x5bec ^ k as u64),
        )
        .map_err(dem_err)?;
        for i in from..cpu.bodies.len() {
            cpu.bodies.vel[i] = spin.cross(&(cpu.bodies.pos[i] - centre));
            cpu.bodies.angvel[i] = spin;
        }
    }
    cpu.prepare().map_err(|e| e.to_string())?;
    let mut dev = DeviceEngine::from_engine(&mut cpu.clone(), Gpu::open()?)?;
    let n = cpu.bodies.len();
    let t = Instant::now();
    cpu.run_steps(o.steps).map_err(|e| e.to_string())?;
    let cpu_rate = (n as u64 * o.steps) as f64 / t.elapsed().as_secs_f64();
    dev.step(1)?; // warm-up: pipelines and first touch of the buffers
    let t = Instant::now();
    dev.step(o.steps)?;
    let gpu_rate = (n as u64 * o.steps) as f64 / t.elapsed().as_secs_f64();
    let (body, face, node, grid) = dev.bytes();
    let bonds = &cpu.bonds;
    let bytes = body * n
        + face * bonds.face_count()
        + node * bonds.len()
        + 4 * (n + 1 + 2 * bonds.face_count())
        + grid;
    Ok(GpuStepReport {
        adapter: dev.adapter(),
        law: o.law.clone(),
        cells: n,
        rocks: o.rocks,
        nodes: bonds.len(),
        steps: o.steps,
        cpu_cell_steps_per_s: cpu_rate,
        gpu_cell_steps_per_s: gpu_rate,
        speedup: gpu_rate / cpu_rate,
        device_bytes_per_cell: bytes as f64 / n as f64,
    })
}
