//! Bench of the bond-law stage on both backends: the same nodes (openings spread from intact
//! to softening, so every branch of the law runs) updated `steps` times by the CPU laws (f64,
//! all threads) and by the device kernel (f32), as node-updates per second.

use crate::dem::bondlaw::{law_by_name, BondInput, BondMaterial};
use crate::dem::bonds::NodeState;
use crate::gpu::bond_laws::{BondLawKernel, NodeBatch};
use crate::gpu::context::Gpu;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Settings of the bench.
#[derive(Clone, Debug)]
pub struct GpuBondOptions {
    /// Bond nodes.
    pub nodes: usize,
    /// Updates of every node.
    pub steps: u32,
    /// Bond law name.
    pub law: String,
}

impl Default for GpuBondOptions {
    fn default() -> Self {
        GpuBondOptions {
            nodes: 1 << 20,
            steps: 20,
            law: "linear-softening".into(),
        }
    }
}

/// What the bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct GpuBondReport {
    /// The adapter that ran the device kernel.
    pub adapter: String,
    /// Bond law.
    pub law: String,
    /// Nodes.
    pub nodes: usize,
    /// Updates of every node.
    pub steps: u32,
    /// CPU node-updates per second (f64, all threads).
    pub cpu_updates_per_s: f64,
    /// Device node-updates per second (f32, upload and read-back excluded).
    pub gpu_updates_per_s: f64,
    /// gpu / cpu.
    pub speedup: f64,
    /// Device bytes per node of this stage.
    pub device_bytes_per_node: usize,
}

fn inputs(m: &BondMaterial, n: usize) -> Vec<BondInput> {
    let (l, sn) = (0.005, 10e6);
    let u0 = sn * l / m.k_n;
    (0..n)
        .map(|i| {
            // Openings from 0 to 3 × onset, spread evenly (deterministic).
            let f = 3.0 * ((i as f64 * 0.618_033_988_75) % 1.0);
            BondInput {
                u_n: f * u0,
                u_t: 0.2 * f * u0,
                length: l,
                kn: m.k_n / l,
                kt: m.k_t / l,
                strength_n: sn,
                strength_t: 3.0 * sn,
                dt: 1e-7,
            }
        })
        .collect()
}

/// Run the bench on the first adapter.
pub fn run_gpu_bonds(o: &GpuBondOptions) -> Result<GpuBondReport, String> {
    if o.nodes == 0 || o.steps == 0 {
        return Err("nodes and steps must be positive".into());
    }
    let m = BondMaterial {
        k_n: 6.0e10,
        k_t: 2.5e10,
        g_i: 50.0,
        g_ii: 250.0,
        viscosity: 0.0,
        friction_tan: 0.0,
        fracture_viscosity: 0.0,
    };
    let law = law_by_name(&o.law)?;
    let inp = inputs(&m, o.nodes);
    let mut states = vec![NodeState::default(); o.nodes];
    let t = Instant::now();
    for _ in 0..o.steps {
        states
            .par_iter_mut()
            .zip(inp.par_iter())
            .for_each(|(s, i)| {
                std::hint::black_box(law.respond(&m, i, s));
            });
    }
    let cpu = (o.nodes as f64 * o.steps as f64) / t.elapsed().as_secs_f64();

    let gpu = Gpu::open()?;
    let kernel = BondLawKernel::new(&gpu)?;
    let fresh = vec![NodeState::default(); o.nodes];
    let batch = NodeBatch::new(&kernel, &gpu, &m, &o.law, &inp, &fresh)?;
    batch.step(&gpu, 1)?; // warm-up (pipeline, first touch of the buffers)
    let t = Instant::now();
    batch.step(&gpu, o.steps)?;
    let gpu_rate = (o.nodes as f64 * o.steps as f64) / t.elapsed().as_secs_f64();
    let (outs, _) = batch.read(&gpu)?;
    if outs
        .iter()
        .any(|r| !(r.sigma.is_finite() && r.tau.is_finite()))
    {
        return Err("the device returned a non-finite traction".into());
    }
    Ok(GpuBondReport {
        adapter: gpu.adapter(),
        law: o.law.clone(),
        nodes: o.nodes,
        steps: o.steps,
        cpu_updates_per_s: cpu,
        gpu_updates_per_s: gpu_rate,
        speedup: gpu_rate / cpu,
        device_bytes_per_node: NodeBatch::bytes_per_node(),
    })
}
