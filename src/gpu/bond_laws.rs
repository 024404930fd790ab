//! The five bond laws on the device (`shaders/bond_laws.wgsl`), in f32. A node's input is its
//! normal and tangential opening (relative quantities, m), penalties and strengths; its state
//! the same history as the CPU's [`NodeState`]. [`BondLawKernel::curves`] drives nodes
//! through whole opening paths in one dispatch (the traction–separation curves the tests
//! compare with the CPU laws); [`NodeBatch`] keeps many nodes on the device and updates them
//! all once per [`NodeBatch::step`], the engine's bond-law stage.

use super::context::{f32_bytes, f32_values, Gpu};
use super::layout::{records, State};
use crate::dem::bondlaw::{device_law_id, wgsl_law_constants, BondInput, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// The bond-law functions of the device (`shaders/laws.wgsl`), after the law constants the
/// registry makes ([`wgsl_law_constants`]).
pub const LAWS_WGSL: &str = include_str!("shaders/laws.wgsl");

/// The bond-law stage's shader: the registry's law constants, the laws, the stage.
fn shader() -> String {
    [
        wgsl_law_constants().as_str(),
        LAWS_WGSL,
        include_str!("shaders/bond_laws.wgsl"),
    ]
    .concat()
}

const INPUT_F32S: usize = 8;
const STATE_WORDS: usize = std::mem::size_of::<State>() / 4;
const OUT_F32S: usize = 3;
const WORKGROUP: u32 = 64;

/// Compiled pipelines of the bond-law shader.
pub struct BondLawKernel {
    layout: wgpu::BindGroupLayout,
    nodes: wgpu::ComputePipeline,
    curves: wgpu::ComputePipeline,
}

fn material_bytes(m: &BondMaterial, law: u32, n: u32, steps: u32) -> Vec<u8> {
    let mut b = f32_bytes(&[
        m.k_n as f32,
        m.k_t as f32,
        m.g_i as f32,
        m.g_ii as f32,
        m.viscosity as f32,
    ]);
    for w in [law, n, steps] {
        b.extend_from_slice(&w.to_le_bytes());
    }
    b.extend_from_slice(&f32_bytes(&[m.fracture_viscosity as f32, 0.0, 0.0, 0.0]));
    b
}

fn input_f32s(i: &BondInput) -> [f32; INPUT_F32S] {
    [
        i.u_n as f32,
        i.u_t as f32,
        i.kn as f32,
        i.kt as f32,
        i.strength_n as f32,
        i.strength_t as f32,
        i.dt as f32,
        0.0,
    ]
}

/// Flag of a node loaded past onset at least once (the CPU's `virgin == false`).
const LOADED: u32 = 4;

/// A node state as the device keeps it; `loaded`: the node was loaded past onset (the
/// engine's not-virgin flag).
pub(crate) fn device_state(s: &NodeState, loaded: bool) -> State {
    let flags = u32::from(s.broken) | (u32::from(s.coarse) << 1) | if loaded { LOADED } else { 0 };
    State {
        damage: s.damage as f32,
        kappa: s.kappa as f32,
        a0: s.aux[0] as f32,
        a1: s.aux[1] as f32,
        a2: s.aux[2] as f32,
        dissipated: s.dissipated as f32,
        flags,
    }
}

/// A node state from the device's, and whether it was loaded past onset.
pub(crate) fn host_state(d: &State) -> (NodeState, bool) {
    (
        NodeState {
            damage: d.damage as f64,
            kappa: d.kappa as f64,
            aux: [d.a0 as f64, d.a1 as f64, d.a2 as f64],
            dissipated: d.dissipated as f64,
            broken: d.flags & 1 != 0,
            coarse: d.flags & 2 != 0,
        },
        d.flags & LOADED != 0,
    )
}

/// The bytes of node states as the device keeps them.
fn state_bytes(states: impl Iterator<Item = State>) -> Vec<u8> {
    states
        .flat_map(|s| bytemuck::bytes_of(&s).to_vec())
        .collect()
}

fn states_from(b: &[u8]) -> Vec<NodeState> {
    records::<State>(b)
        .iter()
        .map(|d| host_state(d).0)
        .collect()
}

fn outputs_from(b: &[u8]) -> Vec<BondOutput> {
    f32_values(b)
        .chunks_exact(OUT_F32S)
        .map(|o| BondOutput {
            sigma: o[0] as f64,
            tau: o[1] as f64,
            energy: o[2] as f64,
        })
        .collect()
}

/// Device buffers of one batch of nodes.
struct Buffers {
    /// Held for the bind group.
    _material: wgpu::Buffer,
    inputs: wgpu::Buffer,
    states: wgpu::Buffer,
    outs: wgpu::Buffer,
    /// Held for the bind group.
    _path: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl BondLawKernel {
    /// Compile the shader on `gpu`.
    pub fn new(gpu: &Gpu) -> Result<Self, String> {
        use wgpu::BufferBindingType as T;
        let (ro, rw) = (
            T::Storage { read_only: true },
            T::Storage { read_only: false },
        );
        let (layout, mut p) = gpu.pipelines(
            "bond_laws.wgsl",
            &shader(),
            &[T::Uniform, ro, rw, rw, ro],
            &["respond_nodes", "respond_curves"],
        )?;
        let (curves, nodes) = match (p.pop(), p.pop()) {
            (Some(c), Some(n)) => (c, n),
            _ => return Err("the bond-law pipelines were not made".into()),
        };
        Ok(BondLawKernel {
            nodes,
            curves,
            layout,
        })
    }

    fn buffers(
        &self,
        gpu: &Gpu,
        material: &[u8],
        inputs: &[u8],
        states: &[u8],
        outs_len: usize,
        path: &[u8],
    ) -> Result<Buffers, String> {
        use wgpu::BufferUsages as U;
        let material = gpu.upload("material", material, U::UNIFORM)?;
        let inputs = gpu.upload("inputs", inputs, U::STORAGE)?;
        let states = gpu.upload("states", states, U::STORAGE | U::COPY_SRC)?;
        let outs = gpu.upload(
            "outs",
            &vec![0u8; 4 * OUT_F32S * outs_len],
            U::STORAGE | U::COPY_SRC,
        )?;
        let path = gpu.upload("path", path, U::STORAGE)?;
        let group = gpu.bind_group(
            "bond laws",
            &self.layout,
            &[&material, &inputs, &states, &outs, &path],
        );
        Ok(Buffers {
            _material: material,
            inputs,
            states,
            outs,
            _path: path,
            group,
        })
    }

    fn dispatch(
        &self,
        gpu: &Gpu,
        pipeline: &wgpu::ComputePipeline,
        b: &Buffers,
        n: u32,
        times: u32,
    ) -> Result<(), String> {
        gpu.run("running the bond laws", |g| {
            let mut enc = g.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &b.group, &[]);
                for _ in 0..times {
                    pass.dispatch_workgroups(n.div_ceil(WORKGROUP), 1, 1);
                }
            }
            g.queue.submit([enc.finish()]);
        })
    }

    /// Drive node `c` through `paths[c]` ((u_n, u_t) per point, m) with the penalties and
    /// strengths of `inputs[c]`, all nodes in one dispatch. Returns each point's tractions and
    /// each node's final state.
    pub fn curves(
        &self,
        gpu: &Gpu,
        m: &BondMaterial,
        law: &str,
        inputs: &[BondInput],
        paths: &[Vec<(f64, f64)>],
    ) -> Result<(Vec<Vec<BondOutput>>, Vec<NodeState>), String> {
        let id = device_law_id(law)?;
        let steps = paths.first().map_or(0, Vec::len);
        if inputs.len() != paths.len() || paths.iter().any(|p| p.len() != steps) {
            return Err("one input and one path of equal length per curve".into());
        }
        let n = inputs.len();
        let ib: Vec<f32> = inputs.iter().flat_map(input_f32s).collect();
        let sb = state_bytes((0..n).map(|_| device_state(&NodeState::default(), false)));
        let pb: Vec<f32> = paths
            .iter()
            .flat_map(|p| p.iter().flat_map(|&(a, b)| [a as f32, b as f32]))
            .collect();
        let b = self.buffers(
            gpu,
            &material_bytes(m, id, n as u32, steps as u32),
            &f32_bytes(&ib),
            &sb,
            n * steps,
            &f32_bytes(&pb),
        )?;
        self.dispatch(gpu, &self.curves, &b, n as u32, 1)?;
        let outs = outputs_from(&gpu.download(&b.outs, (4 * OUT_F32S * n * steps) as u64)?);
        let states = states_from(&gpu.download(&b.states, (4 * STATE_WORDS * n) as u64)?);
        Ok((
            outs.chunks(steps.max(1))
                .map(<[BondOutput]>::to_vec)
                .collect(),
            states,
        ))
    }
}

/// Many nodes kept on the device, updated together once per step.
pub struct NodeBatch<'k> {
    kernel: &'k BondLawKernel,
    buffers: Buffers,
    n: usize,
}

impl<'k> NodeBatch<'k> {
    /// Upload `inputs` and `states` for `law`.
    pub fn new(
        kernel: &'k BondLawKernel,
        gpu: &Gpu,
        m: &BondMaterial,
        law: &str,
        inputs: &[BondInput],
        states: &[NodeState],
    ) -> Result<Self, String> {
        let id = device_law_id(law)?;
        if inputs.len() != states.len() {
            return Err("one state per input".into());
        }
        let n = inputs.len();
        let ib: Vec<f32> = inputs.iter().flat_map(input_f32s).collect();
        let sb = state_bytes(states.iter().map(|s| device_state(s, false)));
        let buffers = kernel.buffers(
            gpu,
            &material_bytes(m, id, n as u32, 1),
            &f32_bytes(&ib),
            &sb,
            n,
            &[0u8; 16],
        )?;
        Ok(NodeBatch { kernel, buffers, n })
    }

    /// Update every node `times` times (the inputs stay as uploaded), without reading back.
    pub fn step(&self, gpu: &Gpu, times: u32) -> Result<(), String> {
        self.kernel
            .dispatch(gpu, &self.kernel.nodes, &self.buffers, self.n as u32, times)
    }

    /// Replace the inputs (this step's openings).
    pub fn set_inputs(&self, gpu: &Gpu, inputs: &[BondInput]) -> Result<(), String> {
        if inputs.len() != self.n {
            return Err(format!("{} inputs for {} nodes", inputs.len(), self.n));
        }
        let ib: Vec<f32> = inputs.iter().flat_map(input_f32s).collect();
        gpu.queue
            .write_buffer(&self.buffers.inputs, 0, &f32_bytes(&ib));
        Ok(())
    }

    /// Read the tractions of the last step and the states back.
    pub fn read(&self, gpu: &Gpu) -> Result<(Vec<BondOutput>, Vec<NodeState>), String> {
        let outs = outputs_from(&gpu.download(&self.buffers.outs, (4 * OUT_F32S * self.n) as u64)?);
        let states =
            states_from(&gpu.download(&self.buffers.states, (4 * STATE_WORDS * self.n) as u64)?);
        Ok((outs, states))
    }

    /// Device bytes held per node (inputs, state, output).
    pub fn bytes_per_node() -> usize {
        4 * (INPUT_F32S + STATE_WORDS + OUT_F32S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::bondlaw::test_support::{material, mode_i};
    use crate::dem::bondlaw::LAWS;

    /// A loading path: open to `u_max` in `k` points, close to zero, reopen to 8 `u_max`, with
    /// the shear opening `shear` × the normal one (0 for pure mode I).
    fn path(u_max: f64, k: usize, shear: f64) -> Vec<(f64, f64)> {
        let up = (0..=k).map(|i| u_max * i as f64 / k as f64);
        let down = (0..k).rev().map(|i| u_max * i as f64 / k as f64);
        let again = (0..=4 * k).map(|i| 8.0 * u_max * i as f64 / (4 * k) as f64);
        up.chain(down)
            .chain(again)
            .map(|u| (u, shear * u))
            .collect()
    }

    /// Opened in mode I to `u_open` (m) in `k` steps, then slid at that opening to `u_slide`:
    /// a path whose mode mix turns after onset (as many points as `path`'s).
    fn turned(u_open: f64, u_slide: f64, k: usize) -> Vec<(f64, f64)> {
        let open = (0..=k).map(|i| (u_open * i as f64 / k as f64, 0.0));
        let n = 5 * k + 1;
        let slide = (1..=n).map(|i| (u_open, u_slide * i as f64 / n as f64));
        open.chain(slide).collect()
    }

    #[test]
    fn every_bond_law_on_the_device_follows_the_cpu_curve_to_f32_accuracy() -> Result<(), String> {
        let gpu = match Gpu::open() {
            Ok(g) => g,
            Err(e) => {
                return Err(format!(
                    "the GPU tests need an adapter (lavapipe in CI): {e}"
                ))
            }
        };
        let kernel = BondLawKernel::new(&gpu)?;
        let mut m = material();
        m.viscosity = 2.0e6;
        // The viscoplastic law's rate-dependent fracture energy: at this path's ~0.35 m/s of
        // opening it raises G by about 1.8 times.
        m.fracture_viscosity = 1.0e7;
        let sn = 10e6;
        for entry in LAWS.iter().filter(|l| l.on_device) {
            let (law, cpu) = (entry.name, entry.law);
            // Lengths where the softening laws soften (and one too coarse for them), pure
            // mode I and mixed mode, and (shear < 0) a path opened in mode I past onset and
            // then slid.
            let cases = [
                (0.005, 0.0),
                (0.001, 0.0),
                (0.005, 0.5),
                (0.2, 0.0),
                (0.005, -1.0),
            ];
            let mut inputs = Vec::new();
            let mut paths = Vec::new();
            for &(l, shear) in &cases {
                let u_f = 2.0 * m.g_i / sn;
                inputs.push(mode_i(&m, l, sn, 0.0, 1e-7));
                paths.push(if shear < 0.0 {
                    turned(0.3 * u_f, 6.0 * u_f, 200)
                } else {
                    path(0.7 * u_f, 200, shear)
                });
            }
            let (dev, dev_states) = kernel.curves(&gpu, &m, law, &inputs, &paths)?;
            assert!(dev_states[0].broken, "{law}: the path runs past failure");
            let mut worst = 0.0f64;
            for (c, &(l, shear)) in cases.iter().enumerate() {
                let mut st = NodeState::default();
                for (k, &(un, ut)) in paths[c].iter().enumerate() {
                    let mut inp = mode_i(&m, l, sn, un, 1e-7);
                    inp.u_t = ut;
                    let r = cpu.respond(&m, &inp, &mut st);
                    let d = dev[c][k];
                    let tol = 1e-4 * sn;
                    worst = worst.max((d.sigma - r.sigma).abs().max((d.tau - r.tau).abs()) / sn);
                    assert!(
                        (d.sigma - r.sigma).abs() <= tol && (d.tau - r.tau).abs() <= tol,
                        "{law} l={l} shear={shear} point {k}: device ({}, {}) cpu ({}, {})",
                        d.sigma,
                        d.tau,
                        r.sigma,
                        r.tau
                    );
                }
                let ds = &dev_states[c];
                assert_eq!(ds.broken, st.broken, "{law} l={l}: broken");
                assert_eq!(ds.coarse, st.coarse, "{law} l={l}: coarse");
                let scale = st.dissipated.abs().max(1e-3 * m.g_i);
                assert!(
                    (ds.dissipated - st.dissipated).abs() <= 1e-3 * scale,
                    "{law} l={l} shear={shear}: dissipated {} vs {}",
                    ds.dissipated,
                    st.dissipated
                );
                assert!((ds.damage - st.damage).abs() <= 1e-4, "{law} l={l}: damage");
            }
            eprintln!("{law}: largest traction difference {worst:.2e} of the strength");
        }
        Ok(())
    }

    #[test]
    fn a_law_without_a_device_version_is_refused_by_name() {
        let e = device_law_id("glue").err().unwrap_or_default();
        assert!(e.contains("glue") && e.contains("linear-softening"), "{e}");
    }
}
