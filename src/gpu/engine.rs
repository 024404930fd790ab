//! The engine step on the device (`shaders/step.wgsl`) for bonded rocks: integration, the
//! bond stage with every bond law, crack closure and node dashpots, the CSR gather and the
//! finiteness guard. State stays on the device between steps; [`DeviceEngine::read`] brings
//! the bodies back at sensor points.
//!
//! Scope of this device step: bodies that are dynamic or fixed, bonds, gravity, contacts
//! between cells (a hashed grid rebuilt each step by counting sort, separating-plane tests,
//! the overlap of two cells by clipping each one's faces against the other's planes, the
//! contact law with a tangential spring per pair, each pair computed once by its smaller
//! index, at most 12 touching partners of larger index per cell) and
//! contacts with up to two walls, planes or surfaces of revolution (the tangent plane at the
//! profile's point nearest each cell, as the CPU), fixed, translating or gyrating like the
//! crusher's mantle, with their force, torque and power summed on the device, and the
//! hydraulics that carry one of them ([`super::walls`]).
//!
//! Bodies come and go (feed, discharge) between batches of steps: [`DeviceEngine::write_back`]
//! hands the state to the CPU engine, and [`DeviceEngine::reload`] puts the changed engine
//! back on the device with the compiled pipelines kept. The contact springs travel both ways,
//! so friction carries across the hand-over.

use super::bond_laws::host_state;
use super::context::{f32_bytes, Gpu};
use super::layout::{self, records};
use super::upload::{load, Loaded};
use super::walls::{self, Hydraulics, MachineState, MAX_WALLS};
use crate::dem::bondlaw::device_law_id;
use crate::dem::contact::keys::{pair_key, wall_key};
use crate::dem::state::Motion;
use crate::dem::Engine;
use crate::geom::V3;
use nalgebra::{Quaternion, UnitQuaternion};

/// The step's shader files by stage (`shaders/step/`), in the order they are joined:
/// declarations and bindings first, then the stages (WGSL takes module-scope items in any
/// order, so the order only makes the joined source read as the step runs).
const STEP_WGSL: [&str; 8] = [
    include_str!("shaders/step/common.wgsl"),
    include_str!("shaders/step/walls.wgsl"),
    include_str!("shaders/step/integrate.wgsl"),
    include_str!("shaders/step/grid.wgsl"),
    include_str!("shaders/step/bonds.wgsl"),
    include_str!("shaders/step/contact_law.wgsl"),
    include_str!("shaders/step/pairs.wgsl"),
    include_str!("shaders/step/gather.wgsl"),
];

/// The step's shader: the registry's law constants, the bond laws, the host's slot counts
/// and guard bits (so the two sides cannot disagree), the step's stages.
pub(crate) fn shader() -> String {
    let host = format!(
        "const MAX_PAIRS: u32 = {MAX_PAIRS}u;\nconst MAX_CANDIDATES: u32 = {MAX_CANDIDATES}u;\n\
         const GUARD_CANDIDATES: u32 = {GUARD_CANDIDATES}u;\n\
         const GUARD_CONTACTS: u32 = {GUARD_CONTACTS}u;\n\
         const GUARD_LOOPS_CUT: u32 = {GUARD_LOOPS_CUT}u;\n"
    );
    let laws = [
        crate::dem::bondlaw::wgsl_law_constants().as_str(),
        super::bond_laws::LAWS_WGSL,
        host.as_str(),
    ]
    .concat();
    std::iter::once(laws.as_str())
        .chain(STEP_WGSL)
        .collect::<Vec<_>>()
        .join("\n")
}
const WORKGROUP: u32 = 64;
/// The step's kernels, in the order they run.
const STAGES: [&str; 11] = [
    "walls_stage",
    "kick_drift",
    "grid_clear",
    "grid_count",
    "grid_scan",
    "grid_scatter",
    "faces_stage",
    "pairs_stage",
    "contacts_stage",
    "gather",
    "walls_sum",
];
const BODY_BYTES: usize = std::mem::size_of::<layout::Body>();
const FACE_BYTES: usize = std::mem::size_of::<layout::Face>();
const FACE_DYN_BYTES: usize = std::mem::size_of::<layout::FaceDyn>();
const NODE_BYTES: usize = std::mem::size_of::<layout::Node>();
const STATE_BYTES: usize = std::mem::size_of::<layout::State>();
/// Contact slots per body (partners of larger index).
pub(super) const MAX_PAIRS: usize = 12;
/// Broad-phase candidates a cell keeps per step.
const MAX_CANDIDATES: usize = 48;
/// guard[1]'s bits: a cell had more candidates than [`MAX_CANDIDATES`], more contacts than
/// [`MAX_PAIRS`], or an invocation's loops were cut short ([`LOOPS_CUT`]). Bits, so that
/// one kind of trouble never hides another.
const GUARD_CANDIDATES: u32 = 1;
const GUARD_CONTACTS: u32 = 2;
const GUARD_LOOPS_CUT: u32 = 4;
/// Bytes of one cell-contact slot (spring and partner, force and volume, partner's torque).
const SLOT_BYTES: usize = std::mem::size_of::<layout::ContactSlot>();

/// A body's orientation from its device record `b` (q0: the base, x y z w; qacc: the vector
/// part of the rotation since q0 in whole quanta; qfine: the rest of that vector part below a
/// quantum): `quat0`, the f64 orientation at upload, composed with that rotation; where the
/// device has folded a rotation into q0 (past a quarter turn), its f32 q0 is the base instead.
fn orientation(quat0: &UnitQuaternion<f64>, b: &layout::Body) -> UnitQuaternion<f64> {
    let c = quat0.coords;
    let uploaded = [c.x as f32, c.y as f32, c.z as f32, c.w as f32];
    let q0 = b.q0;
    let base = if q0 == uploaded {
        *quat0
    } else {
        UnitQuaternion::from_quaternion(Quaternion::new(
            q0[3] as f64,
            q0[0] as f64,
            q0[1] as f64,
            q0[2] as f64,
        ))
    };
    // The vector part: its whole quanta and the rest below one.
    let v = v3(&b.qacc) + v3(&b.qfine);
    // The scalar part from the unit norm (f32 keeps the vector part's digits, not those of
    // 1 − |v|²/2; it is positive: the device folds a turn past a quarter into q0).
    let w = (1.0 - v.norm_squared()).max(0.0).sqrt();
    base * UnitQuaternion::from_quaternion(Quaternion::new(w, v.x, v.y, v.z))
}

/// Bodies as read back from the device (f32 widened to f64).
#[derive(Clone, Debug, Default)]
pub struct DeviceBodies {
    /// Centroid positions, m.
    pub pos: Vec<V3>,
    /// Velocities, m/s.
    pub vel: Vec<V3>,
    /// Angular velocities (world frame), rad/s.
    pub angvel: Vec<V3>,
    /// Orientations (body → world).
    pub quat: Vec<UnitQuaternion<f64>>,
    /// Forces of the last step, N.
    pub force: Vec<V3>,
    /// Torques of the last step, N·m.
    pub torque: Vec<V3>,
    /// Overlap volume of each body's contacts at the last evaluation, m³.
    pub overlap: Vec<f64>,
    /// The part of it with other cells, m³.
    pub cell_overlap: Vec<f64>,
    /// The part with each wall, m³.
    pub wall_overlap: Vec<[f64; 2]>,
}

/// What the host's discharge pass acts on, for the device to flag ([`DeviceEngine::watch`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Watch {
    /// Outlet plane: a fragment whose centroid is below it leaves, m.
    pub outlet_z: f64,
    /// A body above this height is lost, m.
    pub top_z: f64,
    /// A body farther from the machine axis is lost, m.
    pub max_r: f64,
    /// A cell overlapped by more than this fraction of its volume crumbles.
    pub crumble: f64,
    /// A cell whose through-squeeze (`crusher::discharge::through_squeeze`) exceeds this
    /// fraction of its volume crumbles (≤ 0: no crushing strength).
    pub crumble_stress: f64,
}

/// An engine's bodies and bonds on the device.
pub struct DeviceEngine {
    gpu: Gpu,
    layout: wgpu::BindGroupLayout,
    pipelines: [wgpu::ComputePipeline; STAGES.len()],
    loaded: Option<Loaded>,
    ledger: Ledger,
    watch: Option<Watch>,
    /// Steps since the upload already handed to the host (time, walls, records).
    synced: u64,
    /// The walls' shifts (since upload) already handed to the host, m.
    synced_shift: Vec<V3>,
    /// Uploads so far (the first and every reload).
    pub uploads: u64,
    /// Steps taken on the device since the last upload.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
}

/// The device's energy guard, as the CPU engine's: within an upload the bodies' energy may
/// not grow beyond the work the walls put in (dissipation only takes energy out) by more than
/// the tolerance times the run's energy scale. The scale is the CPU's: the largest energy
/// seen plus the work put in and the energy dissipated over the whole run (uploads before
/// this one included; dissipation inferred from each upload's balance). Checked from the
/// per-step records.
#[derive(Clone, Debug, Default)]
struct Ledger {
    /// Energy after the first step since the upload, J.
    first: Option<f64>,
    /// Energy after the last step checked, J.
    last: f64,
    /// Work the walls put in since, J (trapezoidal, as the CPU's ledger).
    work: f64,
    last_power: f64,
    /// Largest energy magnitude since the upload, J.
    peak: f64,
    /// Steps checked.
    checked: u64,
    /// Earlier uploads: the largest energy magnitude, |work| and dissipation, J.
    run_peak: f64,
    run_work: f64,
    run_dissipated: f64,
}

/// What the guard says when a contact stage's loops were cut short (`flag_if_loops_cut` in
/// shaders/step/common.wgsl): some drivers end every loop of an invocation after a fixed
/// number of iterations in all, and a cell with many neighbours needs more.
const LOOPS_CUT: &str = "the device's compiler ended a contact stage's loops before their end: \
    it stops every loop of an invocation after a fixed number of iterations in all (lavapipe: \
    65,535), and a cell with this many neighbours needs more, so contacts were missed";

/// The clause added to an instability when the loops were cut too (which may be its cause).
fn cut_too(cut: bool) -> String {
    if cut {
        format!("; and {LOOPS_CUT}, which may be why")
    } else {
        String::new()
    }
}

impl Ledger {
    /// Close this upload's account into the run's and start a new one.
    fn next_upload(&mut self) {
        if let Some(first) = self.first {
            self.run_peak = self.run_peak.max(self.peak);
            self.run_work += self.work.abs();
            self.run_dissipated += (first - self.last + self.work).max(0.0);
        }
        *self = Ledger {
            run_peak: self.run_peak,
            run_work: self.run_work,
            run_dissipated: self.run_dissipated,
            ..Ledger::default()
        };
    }

    /// The run's energy scale now, J.
    fn scale(&self) -> f64 {
        self.peak.max(self.run_peak)
            + self.work.abs()
            + self.run_work
            + self.run_dissipated
            + self
                .first
                .map_or(0.0, |f| (f - self.last + self.work).max(0.0))
    }
}

/// The xyz of a device vector, widened to f64.
fn v3(v: &[f32]) -> V3 {
    V3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

impl DeviceEngine {
    /// Whether the device step covers everything `engine` needs; the error says what not.
    pub fn supports(engine: &Engine) -> Result<(), String> {
        if engine.walls.len() > MAX_WALLS {
            return Err(format!(
                "the device step takes at most {MAX_WALLS} walls, this engine has {}",
                engine.walls.len()
            ));
        }
        for w in &engine.walls {
            walls::supported(w)?;
        }
        if engine.bodies.motion.contains(&Motion::Kinematic) {
            return Err("the device step has no kinematic bodies yet".into());
        }
        device_law_id(&engine.config.law).map(|_| ())
    }

    /// Compile the step on `gpu`; nothing is on the device until [`DeviceEngine::reload`].
    pub fn new(gpu: Gpu) -> Result<Self, String> {
        use wgpu::BufferBindingType as T;
        let (ro, rw) = (
            T::Storage { read_only: true },
            T::Storage { read_only: false },
        );
        let (layout, pipes) = gpu.pipelines(
            "step.wgsl",
            &shader(),
            &[T::Uniform, rw, ro, rw, ro, rw, ro, rw, ro, rw, rw, rw],
            &STAGES,
        )?;
        let pipelines: [wgpu::ComputePipeline; STAGES.len()] = pipes
            .try_into()
            .map_err(|_| "the step pipelines were not made".to_string())?;
        Ok(DeviceEngine {
            gpu,
            layout,
            pipelines,
            loaded: None,
            ledger: Ledger::default(),
            watch: None,
            uploads: 0,
            synced: 0,
            synced_shift: Vec::new(),
            steps: 0,
            dt: 0.0,
        })
    }

    /// Compile the step on `gpu` and mirror `engine` there (prepared first if it is not, so
    /// that its time step and first forces exist).
    pub fn from_engine(engine: &mut Engine, gpu: Gpu) -> Result<Self, String> {
        Self::supports(engine)?;
        let mut d = Self::new(gpu)?;
        d.reload(engine, None)?;
        Ok(d)
    }

    /// Put `engine` (changed since, by feed or discharge) on the device again, with the
    /// compiled pipelines kept; `hyd`: the hydraulics that carry a wall, if any.
    pub fn reload(&mut self, engine: &mut Engine, hyd: Option<&Hydraulics>) -> Result<(), String> {
        Self::supports(engine)?;
        self.loaded = None;
        self.loaded = Some(load(
            &self.gpu,
            &self.layout,
            engine,
            hyd,
            self.watch.as_ref(),
        )?);
        self.dt = engine.dt();
        self.uploads += 1;
        self.steps = 0;
        self.synced = 0;
        self.synced_shift = vec![V3::zeros(); engine.walls.len()];
        self.ledger.next_upload();
        Ok(())
    }

    /// Flag, from the next upload on, bodies the host's discharge pass may act on (see
    /// [`DeviceEngine::take_watch`]); `None`: no watch.
    pub fn set_watch(&mut self, w: Option<Watch>) {
        self.watch = w;
    }

    /// Whether a body was flagged by the watch since the last call (conservative: a body
    /// below the outlet or near the bounds, or overlapped near the crumbling threshold);
    /// clears the flag.
    pub fn take_watch(&self) -> Result<bool, String> {
        let l = self.l()?;
        let flag = self.gpu.download(&l.guard, 12)?;
        self.gpu.queue.write_buffer(&l.guard, 8, &[0u8; 4]);
        Ok(u32::from_le_bytes([flag[8], flag[9], flag[10], flag[11]]) != 0)
    }

    /// Change what drives the carried wall without a new upload: the hydraulics' setpoint
    /// offset (m), the eccentric speed and the spin speed (rad/s).
    pub fn update_drive(
        &self,
        hyd: &Hydraulics,
        eccentric_speed: f64,
        spin_speed: f64,
    ) -> Result<(), String> {
        let l = self.l()?;
        if hyd.wall >= l.n_walls {
            return Err(format!(
                "the hydraulics carry wall {}, which is not there",
                hyd.wall
            ));
        }
        let at = walls::gyration_offset(hyd.wall) as u64;
        let speeds = f32_bytes(&[eccentric_speed as f32, spin_speed as f32]);
        self.gpu.queue.write_buffer(&l.machine, at + 8, &speeds);
        let target = f32_bytes(&[hyd.target as f32]);
        self.gpu
            .queue
            .write_buffer(&l.machine, walls::TARGET_OFFSET as u64, &target);
        Ok(())
    }

    fn l(&self) -> Result<&Loaded, String> {
        self.loaded
            .as_ref()
            .ok_or_else(|| "nothing is loaded on the device".to_string())
    }

    /// The adapter the engine runs on.
    pub fn adapter(&self) -> String {
        self.gpu.adapter()
    }

    /// Take `n` steps on the device (submitted in batches; nothing but the guard flags and
    /// the step records is read back), checking after every 2048 steps: a non-finite body, a
    /// cell with more partners than the device keeps, and energy growing with no work put in
    /// (the CPU engine's guard, from the records) are errors that say which and when.
    pub fn step(&mut self, n: u64) -> Result<(), String> {
        let mut left = n;
        while left > 0 {
            let k = left.min(walls::RECORD_STEPS as u64 / 2);
            self.submit(k)?;
            let cut = self.check_flags()?;
            self.check_energy(cut)?;
            if cut {
                return Err(format!(
                    "{} by step {}; run the scene on the CPU (--backend cpu) or on a GPU \
                     without that limit",
                    LOOPS_CUT, self.steps
                ));
            }
            left -= k;
        }
        Ok(())
    }

    fn submit(&mut self, n: u64) -> Result<(), String> {
        const BATCH: u64 = 256;
        let l = self.l()?;
        let mut left = n;
        let mut taken = 0;
        while left > 0 {
            let k = left.min(BATCH);
            self.gpu.run("stepping on the device", |g| {
                let mut enc = g.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_bind_group(0, &l.group, &[]);
                    let wb = (l.n_bodies as u32).div_ceil(WORKGROUP);
                    let wf = (l.n_faces as u32).div_ceil(WORKGROUP).max(1);
                    let wm = l.buckets.div_ceil(WORKGROUP);
                    // walls, kick_drift, grid (clear, count, scan, scatter), faces, pairs,
                    // contacts, gather, wall sums.
                    let sizes = [1, wb, wm, wb, 1, wb, wf, wb, wb, wb, 1];
                    for _ in 0..k {
                        for (p, &n) in self.pipelines.iter().zip(&sizes) {
                            pass.set_pipeline(p);
                            pass.dispatch_workgroups(n, 1, 1);
                        }
                    }
                }
                g.queue.submit([enc.finish()]);
            })?;
            left -= k;
            taken += k;
        }
        self.steps += taken;
        Ok(())
    }

    /// The guard flags: an error for a cell with more partners than the device keeps and for
    /// a non-finite body; `Ok(true)` when a contact stage's loops were cut short (reported
    /// after the energy guard, whose message then says so too: see [`LOOPS_CUT`]). Each kind
    /// of trouble has its own bit ([`GUARD_CANDIDATES`] and the two after it, which
    /// [`shader`] writes into the WGSL), so every one found is named.
    fn check_flags(&self) -> Result<bool, String> {
        let flag = self.gpu.download(&self.l()?.guard, 8)?;
        let first = u32::from_le_bytes([flag[0], flag[1], flag[2], flag[3]]);
        let bits = u32::from_le_bytes([flag[4], flag[5], flag[6], flag[7]]);
        let cut = bits & GUARD_LOOPS_CUT != 0;
        let full = [
            (GUARD_CANDIDATES, format!("{MAX_CANDIDATES} candidates")),
            (
                GUARD_CONTACTS,
                format!("{MAX_PAIRS} contacts with cells of larger index"),
            ),
        ]
        .into_iter()
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, what)| what)
        .collect::<Vec<_>>();
        if !full.is_empty() {
            return Err(format!(
                "a cell had more contact partners than the device keeps ({}) by step {}{}",
                full.join(" and "),
                self.steps,
                cut_too(cut)
            ));
        }
        if first != 0 {
            return Err(format!(
                "the device step went unstable: body {} is no longer finite after step {}{}",
                first - 1,
                self.steps,
                cut_too(cut)
            ));
        }
        Ok(cut)
    }

    /// The energy guard over the records of the steps not checked yet.
    fn check_energy(&mut self, cut: bool) -> Result<(), String> {
        let m = self.machine()?;
        let l = self.l()?;
        let fresh = (self.steps - self.ledger.checked) as usize;
        let start = m.records.len().saturating_sub(fresh);
        let floor = 1e-9 * l.n_bodies as f64;
        let (tol, dt, dt_crit) = (l.energy_tolerance, self.dt, l.dt_crit);
        let mut at = self.ledger.checked;
        let mut bad = None;
        let g = &mut self.ledger;
        for r in &m.records[start..] {
            at += 1;
            let Some(first) = g.first else {
                g.first = Some(r.energy);
                g.last = r.energy;
                g.last_power = r.wall_power;
                g.peak = r.energy_scale;
                continue;
            };
            g.work += 0.5 * (g.last_power + r.wall_power) * dt;
            g.last_power = r.wall_power;
            g.last = r.energy;
            g.peak = g.peak.max(r.energy_scale);
            let gain = r.energy - first - g.work;
            let scale = g.scale();
            if !gain.is_finite() || gain > tol * (scale + floor) {
                bad = Some((gain, scale, at));
                break;
            }
        }
        g.checked = self.steps;
        let Some((gain, scale, at)) = bad else {
            return Ok(());
        };
        let d = self.read()?;
        let body = (0..d.vel.len())
            .max_by(|&a, &b| d.vel[a].norm().total_cmp(&d.vel[b].norm()))
            .unwrap_or(0);
        Err(format!(
            "the device step went unstable: the energy grew by {gain:.3e} J with no work put \
             in (the run's scale {scale:.3e} J) by step {at}; fastest body {body}; dt = \
             {dt:.3e} s, dt_crit = {dt_crit:.3e} s{}",
            cut_too(cut)
        ))
    }

    /// Set the velocity of `body` (m/s) on the device, keeping its mass.
    pub fn set_velocity(&self, body: usize, v: V3) -> Result<(), String> {
        let l = self.l()?;
        if body >= l.n_bodies {
            return Err(format!("no body {body} (the engine has {})", l.n_bodies));
        }
        let inv_m = self.bodies()?[body].vel[3];
        let at = BODY_BYTES * body + std::mem::offset_of!(layout::Body, vel);
        let vel = [v.x as f32, v.y as f32, v.z as f32, inv_m];
        self.gpu
            .queue
            .write_buffer(&l.bodies, at as u64, bytemuck::bytes_of(&vel));
        Ok(())
    }

    /// The bodies' device records.
    fn bodies(&self) -> Result<Vec<layout::Body>, String> {
        let l = self.l()?;
        let raw = self
            .gpu
            .download(&l.bodies, (BODY_BYTES * l.n_bodies) as u64)?;
        Ok(records(&raw))
    }

    /// The bond nodes' device states.
    fn node_states(&self) -> Result<Vec<layout::State>, String> {
        let l = self.l()?;
        let raw = self
            .gpu
            .download(&l.states, (STATE_BYTES * l.n_nodes) as u64)?;
        Ok(records(&raw))
    }

    /// The bonded faces' device states.
    fn face_states(&self) -> Result<Vec<layout::FaceDyn>, String> {
        let l = self.l()?;
        let raw = self
            .gpu
            .download(&l.dyn_faces, (FACE_DYN_BYTES * l.n_faces) as u64)?;
        Ok(records(&raw))
    }

    /// Read the bodies back.
    pub fn read(&self) -> Result<DeviceBodies, String> {
        let l = self.l()?;
        let mut out = DeviceBodies::default();
        for (k, b) in self.bodies()?.iter().enumerate() {
            // The f64 position at upload plus the device's accumulated change (whole quanta
            // and the rest below one).
            let fine = V3::new(b.dpos[3] as f64, b.w[3] as f64, b.qacc[3] as f64);
            out.pos.push(l.pos0[k] + (v3(&b.dpos) + fine));
            out.vel.push(v3(&b.vel));
            out.angvel.push(v3(&b.w));
            out.quat.push(orientation(&l.quat0[k], b));
            out.force.push(v3(&b.force));
            out.torque.push(v3(&b.torque));
            out.overlap.push(b.force[3] as f64);
            out.cell_overlap.push(b.cforce[3] as f64);
            out.wall_overlap
                .push([b.wt[0][3] as f64, b.wt[1][3] as f64]);
        }
        Ok(out)
    }

    /// The walls, hydraulics and per-step records since the last upload.
    pub fn machine(&self) -> Result<MachineState, String> {
        let l = self.l()?;
        let len = walls::HEADER_BYTES
            + walls::RECORD_BYTES * (self.steps as usize).min(walls::RECORD_STEPS);
        walls::unpack(&self.gpu.download(&l.machine, len as u64)?, l.n_walls)
    }

    /// Copy the device's state back into `e` (the engine it was last loaded from): bodies
    /// with their forces, node histories, the faces' intact counts and contact flags, the
    /// contact springs and overlaps, the walls' poses and sensors, time and step count. The
    /// energy ledger is not kept on the device and is left as it was. Returns the machine's
    /// state with the per-step records.
    pub fn write_back(&mut self, e: &mut Engine) -> Result<MachineState, String> {
        let l = self.l()?;
        if e.bodies.len() != l.n_bodies || e.bonds.len() != l.n_nodes {
            return Err("write_back needs the engine the device state was made from".into());
        }
        let d = self.read()?;
        e.bodies.pos = d.pos;
        e.bodies.vel = d.vel;
        e.bodies.angvel = d.angvel;
        e.bodies.quat = d.quat;
        e.bodies.force = d.force;
        e.bodies.torque = d.torque;
        for (k, d) in self.node_states()?.iter().enumerate() {
            let (st, loaded) = host_state(d);
            e.bonds.state[k] = st;
            e.bonds.virgin[k] = !loaded;
        }
        for (f, d) in self.face_states()?.iter().enumerate() {
            e.bonds.face_intact[f] = d.intact;
            e.bonds.face_contact[f] = d.contact & layout::FACE_CONTACT != 0;
            if let Some(t) = e.bonds.face_torn.get_mut(f) {
                *t = d.contact & layout::FACE_TORN != 0;
            }
        }
        let contacts = self.springs()?;
        e.adopt_contacts(contacts, d.overlap, d.cell_overlap);
        self.sync_clock(e)
    }

    /// Hand the host what the steps since the last hand-over did to the clock and the walls
    /// (time, wall poses and sensors), leaving the bodies as the host has them. Returns the
    /// machine's state with the records of those steps only.
    pub fn sync_clock(&mut self, e: &mut Engine) -> Result<MachineState, String> {
        let free_spin_wall = self.l()?.free_spin_wall;
        let mut m = self.machine()?;
        let new = self.steps - self.synced;
        let keep = (new as usize).min(m.records.len());
        m.records.drain(..m.records.len() - keep);
        walls::advance_host(
            &mut e.walls,
            &m,
            &self.synced_shift,
            &m.records,
            new,
            self.dt,
            free_spin_wall,
        );
        // Time as the CPU counts it, one step at a time.
        for _ in 0..new {
            e.time += self.dt;
        }
        e.steps += new;
        self.synced = self.steps;
        self.synced_shift = m.shift.clone();
        Ok(m)
    }

    /// The tangential springs on the device as the CPU engine's contact history.
    fn springs(&self) -> Result<Vec<(u64, V3)>, String> {
        let l = self.l()?;
        let mut out = Vec::new();
        let hist: Vec<layout::ContactSlot> = records(
            &self
                .gpu
                .download(&l.hist, (SLOT_BYTES * MAX_PAIRS * l.n_bodies) as u64)?,
        );
        for (k, s) in hist.iter().enumerate() {
            let (body, partner) = ((k / MAX_PAIRS) as u32, s.spring[3].to_bits());
            // Each pair is held by its smaller index.
            if partner != 0 && body < partner - 1 {
                out.push((pair_key(body, partner - 1), v3(&s.spring)));
            }
        }
        for (k, b) in self.bodies()?.iter().enumerate() {
            for w in 0..l.n_walls {
                // Touching (overlap in wt[w].w) keeps the spring, zero or not, as the CPU.
                if b.wt[w][3] > 0.0 {
                    out.push((wall_key(w, k as u32), v3(&b.ft[w])));
                }
            }
        }
        Ok(out)
    }

    /// Bond nodes broken so far.
    pub fn broken_nodes(&self) -> Result<usize, String> {
        Ok(self
            .node_states()?
            .iter()
            .filter(|d| d.flags & 1 != 0)
            .count())
    }

    /// Faces whose nodes have all failed and opened (where contact would act).
    pub fn faces_in_contact(&self) -> Result<usize, String> {
        Ok(self
            .face_states()?
            .iter()
            .filter(|d| d.contact & layout::FACE_CONTACT != 0)
            .count())
    }

    /// Device bytes per body (with its contact springs and grid entries), face and node of
    /// this step's arrays, and the grid's fixed part.
    pub fn bytes(&self) -> (usize, usize, usize, usize) {
        (
            BODY_BYTES + SLOT_BYTES * MAX_PAIRS + 8,
            FACE_BYTES + FACE_DYN_BYTES,
            NODE_BYTES + STATE_BYTES,
            4 * (3 * self.loaded.as_ref().map_or(0, |l| l.buckets) as usize + 1),
        )
    }
}
