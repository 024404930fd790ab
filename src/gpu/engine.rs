//! The engine step on the device (`shaders/step.wgsl`) for bonded rocks: integration, the
//! bond stage with every bond law, crack closure and node dashpots, the CSR gather and the
//! finiteness guard. State stays on the device between steps; [`DeviceEngine::read`] brings
//! the bodies back at sensor points.
//!
//! Scope of this device step: bodies that are dynamic or fixed, bonds, gravity, contacts
//! between cells (a hashed grid rebuilt each step by counting sort, separating-plane tests,
//! the overlap of two cells by clipping each one's faces against the other's planes, the
//! contact law with a tangential spring per pair, at most 16 touching partners per cell) and
//! contacts with up to two fixed walls, planes or surfaces of revolution (the tangent plane at
//! the profile's point nearest each cell, as the CPU). Moving and gyrating walls (the
//! crusher's mantle) are not on the device yet: such engines are refused with the reason.

use super::bond_laws::{law_id, state_bytes, state_from};
use super::context::{f32_bytes, f32_values, Gpu};
use crate::dem::contact::restitution::damping_ratio_for;
use crate::dem::engine::LEVER_RATIO;
use crate::dem::state::Motion;
use crate::dem::walls::WallShape;
use crate::dem::Engine;
use crate::geom::V3;
use nalgebra::{Quaternion, UnitQuaternion};

const SHADER: &str = concat!(
    include_str!("shaders/laws.wgsl"),
    include_str!("shaders/step.wgsl")
);
const WORKGROUP: u32 = 64;
/// The step's kernels, in the order they run.
const STAGES: [&str; 8] = [
    "kick_drift",
    "grid_clear",
    "grid_count",
    "grid_scan",
    "grid_scatter",
    "faces_stage",
    "contacts_stage",
    "gather",
];
const BODY_BYTES: usize = 224;
const FACE_BYTES: usize = 96;
const FACE_DYN_BYTES: usize = 96;
const NODE_BYTES: usize = 32;
const STATE_BYTES: usize = 28;
const PARAMS_BYTES: usize = 192;
const MAX_PAIRS: usize = 16;
const MAX_WALLS: usize = 2;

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
}

/// An engine's bodies and bonds on the device.
pub struct DeviceEngine {
    gpu: Gpu,
    pipelines: [wgpu::ComputePipeline; 8],
    buckets: u32,
    group: wgpu::BindGroup,
    bodies: wgpu::Buffer,
    dyn_faces: wgpu::Buffer,
    states: wgpu::Buffer,
    guard: wgpu::Buffer,
    _buffers: Vec<wgpu::Buffer>,
    n_bodies: usize,
    n_faces: usize,
    n_nodes: usize,
    /// Positions at upload (f64); the device adds its accumulated change.
    pos0: Vec<V3>,
    /// Steps taken on the device.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
}

fn v4(v: &V3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

fn push4(b: &mut Vec<u8>, v: [f32; 4]) {
    b.extend_from_slice(&f32_bytes(&v));
}

fn push_u32(b: &mut Vec<u8>, v: &[u32]) {
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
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
            if w.gyration.is_some() || w.velocity != V3::zeros() {
                return Err(format!(
                    "wall '{}': the device step has only fixed walls yet (moving and \
                     gyrating walls, like the crusher's mantle, run on the CPU)",
                    w.name
                ));
            }
        }
        if engine.bodies.motion.contains(&Motion::Kinematic) {
            return Err("the device step has no kinematic bodies yet".into());
        }
        law_id(&engine.config.law).map(|_| ())
    }

    /// Mirror `engine` (prepared, so that its time step and first forces exist) on `gpu`.
    pub fn from_engine(engine: &mut Engine, gpu: Gpu) -> Result<Self, String> {
        Self::supports(engine)?;
        // Walls as the shader's (point, normal, rotation) rows; profiles go after the cell
        // face planes in the vertex buffer.
        let mut wall_rows: Vec<[[f32; 4]; 3]> = Vec::new();
        let mut profiles: Vec<crate::geom::profile::Profile> = Vec::new();
        for w in &engine.walls {
            match &w.shape {
                WallShape::HalfSpace { point, normal } => wall_rows.push([
                    v4(&(w.origin + w.rotation * point), 0.0),
                    v4(&(w.rotation * normal), 0.0),
                    [0.0, 0.0, 0.0, 1.0],
                ]),
                WallShape::Revolution(p) => {
                    let q = UnitQuaternion::from_matrix(&w.rotation).coords;
                    wall_rows.push([
                        v4(&w.origin, 1.0),
                        [0.0, 0.0, 0.0, 0.0], // start and count: filled below
                        [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
                    ]);
                    profiles.push(p.clone());
                }
            }
        }
        engine.prepare().map_err(|e| e.to_string())?;
        let b = &engine.bodies;
        let law = law_id(&engine.config.law)?;
        let m = &engine.material;
        let (k_n, k_t) = m.bond_stiffness();
        let dt = engine.dt();
        let g = engine.config.gravity;
        let n_bodies = b.len();
        let bonds = &engine.bonds;
        let n_faces = bonds.face_count();
        let n_nodes = bonds.len();

        let mut params = Vec::with_capacity(PARAMS_BYTES);
        push4(&mut params, v4(&g, dt));
        params.extend_from_slice(&f32_bytes(&[
            k_n as f32,
            k_t as f32,
            m.fracture_energy_i as f32,
            m.g_ii() as f32,
            m.viscosity as f32,
            m.friction as f32,
        ]));
        let shapes = &engine.shapes.shapes;
        // Geometry as integers: shape table, face table, face vertex indices, incidence.
        let mut geom = Vec::new();
        let mut verts: Vec<u8> = Vec::new();
        let (mut nv, mut nf) = (0u32, 0u32);
        for sh in shapes {
            geom.extend_from_slice(&[
                nv,
                sh.poly.vertices.len() as u32,
                nf,
                sh.poly.faces.len() as u32,
            ]);
            nv += sh.poly.vertices.len() as u32;
            nf += sh.poly.faces.len() as u32;
            for v in &sh.poly.vertices {
                push4(&mut verts, v4(v, 0.0));
            }
        }
        let geom_faces = geom.len() as u32;
        let mut idx = Vec::new();
        for sh in shapes {
            for f in &sh.poly.faces {
                geom.extend_from_slice(&[idx.len() as u32, f.verts.len() as u32]);
                idx.extend(f.verts.iter().map(|&v| v as u32));
            }
        }
        let geom_index = geom.len() as u32;
        geom.extend_from_slice(&idx);
        let geom_incidence = geom.len() as u32;
        push_u32(
            &mut params,
            &[law, n_bodies as u32, n_faces as u32, wall_rows.len() as u32],
        );
        params.extend_from_slice(&f32_bytes(&[damping_ratio_for(m.restitution) as f32]));
        push_u32(&mut params, &[geom_faces]);
        // Profiles after the vertices and the face planes (whose count is known).
        let n_planes: usize = shapes.iter().map(|sh| sh.poly.faces.len()).sum();
        let mut profile_start = verts.len() / 16 + n_planes;
        let mut profile_rows: Vec<u8> = Vec::new();
        let mut next_profile = profiles.iter();
        for row in wall_rows.iter_mut() {
            if row[0][3] > 0.5 {
                if let Some(p) = next_profile.next() {
                    let pts = &p.points;
                    let sign = match p.solid {
                        crate::geom::profile::Solid::Outside => 1.0,
                        crate::geom::profile::Solid::Inside => -1.0,
                    };
                    row[1] = [profile_start as f32, pts.len() as f32, sign, 0.0];
                    for q in pts {
                        push4(&mut profile_rows, [q[0] as f32, q[1] as f32, 0.0, 0.0]);
                    }
                    profile_start += pts.len();
                }
            }
        }
        for w in 0..MAX_WALLS {
            let row = wall_rows.get(w).copied().unwrap_or([
                [0.0; 4],
                [0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ]);
            for r in row {
                push4(&mut params, r);
            }
        }
        let rmax = (0..n_bodies)
            .map(|i| shapes[b.shape[i] as usize].radius * b.scale[i])
            .fold(0.0, f64::max);
        let buckets = (2 * n_bodies).next_power_of_two().max(1024);
        push_u32(
            &mut params,
            &[
                geom_index,
                geom_incidence,
                (buckets - 1) as u32,
                (verts.len() / 16) as u32,
            ],
        );
        params.extend_from_slice(&f32_bytes(&[
            (2.0 * rmax).max(1e-6) as f32,
            (m.contact_stiffness_scale * k_n) as f32,
            m.poisson_ratio as f32,
            0.0,
        ]));
        // The cell face planes follow the vertices, in the faces' order, then the profiles.
        for sh in shapes {
            for f in &sh.poly.faces {
                push4(&mut verts, v4(&f.normal, f.offset));
            }
        }
        verts.extend_from_slice(&profile_rows);

        let mut bb = Vec::with_capacity(BODY_BYTES * n_bodies);
        for i in 0..n_bodies {
            let dynamic = b.motion[i] == Motion::Dynamic;
            let inv_m = if dynamic { 1.0 / b.mass[i] } else { 0.0 };
            let q = b.quat[i].coords;
            push4(&mut bb, v4(&b.pos[i], b.scale[i]));
            push4(&mut bb, [0.0; 4]);
            push4(&mut bb, v4(&b.vel[i], inv_m));
            push4(&mut bb, v4(&b.angvel[i], 0.0));
            push4(&mut bb, [q.x as f32, q.y as f32, q.z as f32, q.w as f32]);
            push4(&mut bb, v4(&b.inertia[i], b.mass[i]));
            push4(&mut bb, v4(&b.force[i], 0.0));
            push4(&mut bb, v4(&b.torque[i], 0.0));
            push4(&mut bb, [0.0; 4]);
            // What the contact constants need (as the CPU's contact_params).
            let sh = &shapes[b.shape[i] as usize];
            let lever = LEVER_RATIO * sh.r_eq * b.scale[i];
            push4(
                &mut bb,
                [
                    lever as f32,
                    (sh.r_eq * b.scale[i]) as f32,
                    (sh.radius * b.scale[i]) as f32,
                    b.shape[i] as f32,
                ],
            );
            for _ in 0..4 {
                push4(&mut bb, [0.0; 4]);
            }
        }

        let zeta = m.bond_damping_ratio;
        let mut fb = Vec::with_capacity(FACE_BYTES * n_faces);
        let mut db = Vec::with_capacity(FACE_DYN_BYTES * n_faces);
        for f in 0..n_faces {
            let (i, j) = bonds.face_bodies[f];
            let (start, count) = bonds.face_nodes[f];
            push_u32(&mut fb, &[i, j, start, count]);
            push4(&mut fb, v4(&bonds.face_normal_i[f], bonds.face_length[f]));
            push4(
                &mut fb,
                v4(&bonds.face_normal_j[f], bonds.face_node_area[f]),
            );
            let k_node = k_n * bonds.face_node_area[f] / bonds.face_length[f];
            let m_eff = b.effective_mass(i as usize, j as usize);
            let damping = if zeta > 0.0 && m_eff.is_finite() {
                2.0 * zeta * (m_eff * k_node).sqrt()
            } else {
                0.0
            };
            fb.extend_from_slice(&f32_bytes(&[
                bonds.face_strength_n[f] as f32,
                bonds.face_strength_t[f] as f32,
                (0.25 * bonds.face_area[f].sqrt()) as f32,
                damping as f32,
            ]));
            let (qi, qj) = (b.quat[i as usize], b.quat[j as usize]);
            let qref = (qi.inverse() * qj).coords;
            push4(
                &mut fb,
                [qref.x as f32, qref.y as f32, qref.z as f32, qref.w as f32],
            );
            let dx = b.pos[j as usize] - b.pos[i as usize];
            push4(&mut fb, v4(&qi.inverse_transform_vector(&dx), 0.0));
            push4(&mut db, [0.0; 4]);
            push4(&mut db, [0.0; 4]);
            for _ in 0..3 {
                push4(&mut db, [0.0; 4]);
            }
            push_u32(
                &mut db,
                &[bonds.face_intact[f], u32::from(bonds.face_contact[f]), 0, 0],
            );
        }

        let mut nb = Vec::with_capacity(NODE_BYTES * n_nodes);
        let mut sb = Vec::with_capacity(STATE_BYTES * n_nodes);
        for k in 0..n_nodes {
            // The node's opening now, in f64, written in i's frame (small: it is what f32
            // must not compute from the O(1) quantities it comes from).
            let (i, j) = bonds.node_bodies(k);
            let d0 = (b.pos[j] - b.pos[i]) + b.quat[j] * bonds.anchor_j[k]
                - b.quat[i] * bonds.anchor_i[k];
            push4(&mut nb, v4(&bonds.anchor_i[k], 0.0));
            push4(&mut nb, v4(&b.quat[i].inverse_transform_vector(&d0), 0.0));
            sb.extend_from_slice(&state_bytes(&bonds.state[k], !bonds.virgin[k]));
        }

        // CSR incidence: per body its faces, in face order, as the CPU gathers them.
        let (count, list) = bonds.incidence(n_bodies);
        geom.extend_from_slice(&count);
        geom.extend_from_slice(&list);
        let mut ib = Vec::new();
        push_u32(&mut ib, &geom);

        use wgpu::BufferUsages as U;
        let p_buf = gpu.upload("params", &params, U::UNIFORM);
        let bodies = gpu.upload("bodies", &bb, U::STORAGE | U::COPY_SRC);
        let faces = gpu.upload("faces", &fb, U::STORAGE);
        let dyn_faces = gpu.upload("face state", &db, U::STORAGE | U::COPY_SRC);
        let nodes = gpu.upload("nodes", &nb, U::STORAGE);
        let states = gpu.upload("node states", &sb, U::STORAGE | U::COPY_SRC);
        let incidence = gpu.upload("geometry integers", &ib, U::STORAGE);
        let guard = gpu.upload("guard", &[0u8; 16], U::STORAGE | U::COPY_SRC);
        let geom_verts = gpu.upload("cell vertices", &verts, U::STORAGE);
        let grid = gpu.upload(
            "grid",
            &vec![0u8; 4 * (3 * buckets + 1 + 2 * n_bodies)],
            U::STORAGE,
        );
        let hist = gpu.upload(
            "contact springs",
            &vec![0u8; 16 * MAX_PAIRS * n_bodies.max(1)],
            U::STORAGE,
        );

        use wgpu::BufferBindingType as T;
        let (ro, rw) = (
            T::Storage { read_only: true },
            T::Storage { read_only: false },
        );
        let (layout, pipes) = gpu.pipelines(
            "step.wgsl",
            SHADER,
            &[T::Uniform, rw, ro, rw, ro, rw, ro, rw, ro, rw, rw],
            &STAGES,
        )?;
        let pipelines: [wgpu::ComputePipeline; 8] = pipes
            .try_into()
            .map_err(|_| "the step pipelines were not made".to_string())?;
        let group = gpu.bind_group(
            "step",
            &layout,
            &[
                &p_buf,
                &bodies,
                &faces,
                &dyn_faces,
                &nodes,
                &states,
                &incidence,
                &guard,
                &geom_verts,
                &grid,
                &hist,
            ],
        );
        Ok(DeviceEngine {
            gpu,
            pipelines,
            group,
            bodies,
            dyn_faces,
            states,
            guard,
            _buffers: vec![p_buf, faces, nodes, incidence, geom_verts, grid, hist],
            buckets: buckets as u32,
            n_bodies,
            n_faces,
            n_nodes,
            pos0: engine.bodies.pos.clone(),
            steps: 0,
            dt,
        })
    }

    /// The adapter the engine runs on.
    pub fn adapter(&self) -> String {
        self.gpu.adapter()
    }

    /// Take `n` steps on the device (submitted in batches; nothing is read back), then check
    /// the guard: a non-finite body is an error naming it.
    pub fn step(&mut self, n: u64) -> Result<(), String> {
        const BATCH: u64 = 256;
        let mut left = n;
        while left > 0 {
            let k = left.min(BATCH);
            self.gpu.run("stepping on the device", |g| {
                let mut enc = g.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_bind_group(0, &self.group, &[]);
                    let wb = (self.n_bodies as u32).div_ceil(WORKGROUP);
                    let wf = (self.n_faces as u32).div_ceil(WORKGROUP).max(1);
                    let wm = self.buckets.div_ceil(WORKGROUP);
                    // kick_drift, grid (clear, count, scan, scatter), faces, contacts, gather.
                    let sizes = [wb, wm, wb, 1, wb, wf, wb, wb];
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
            self.steps += k;
        }
        let flag = self.gpu.download(&self.guard, 8)?;
        let first = u32::from_le_bytes([flag[0], flag[1], flag[2], flag[3]]);
        let overflow = u32::from_le_bytes([flag[4], flag[5], flag[6], flag[7]]);
        if overflow != 0 {
            return Err(format!(
                "a cell had more contact partners than the device keeps ({} candidates or \
                 {MAX_PAIRS} contacts) by step {}",
                48, self.steps
            ));
        }
        if first != 0 {
            return Err(format!(
                "the device step went unstable: body {} is no longer finite after step {}",
                first - 1,
                self.steps
            ));
        }
        Ok(())
    }

    /// Set the velocity of `body` (m/s) on the device, keeping its mass.
    pub fn set_velocity(&self, body: usize, v: V3) -> Result<(), String> {
        if body >= self.n_bodies {
            return Err(format!("no body {body} (the engine has {})", self.n_bodies));
        }
        let raw = self
            .gpu
            .download(&self.bodies, (BODY_BYTES * self.n_bodies) as u64)?;
        let at = BODY_BYTES * body + 32;
        let inv_m = f32::from_le_bytes([raw[at + 12], raw[at + 13], raw[at + 14], raw[at + 15]]);
        let bytes = f32_bytes(&[v.x as f32, v.y as f32, v.z as f32, inv_m]);
        self.gpu.queue.write_buffer(&self.bodies, at as u64, &bytes);
        Ok(())
    }

    /// Read the bodies back.
    pub fn read(&self) -> Result<DeviceBodies, String> {
        let raw = f32_values(
            &self
                .gpu
                .download(&self.bodies, (BODY_BYTES * self.n_bodies) as u64)?,
        );
        let mut out = DeviceBodies::default();
        for (k, b) in raw.chunks_exact(BODY_BYTES / 4).enumerate() {
            let v = |o: usize| V3::new(b[o] as f64, b[o + 1] as f64, b[o + 2] as f64);
            // The f64 position at upload plus the device's accumulated change.
            out.pos.push(self.pos0[k] + v(4));
            out.vel.push(v(8));
            out.angvel.push(v(12));
            out.quat
                .push(UnitQuaternion::from_quaternion(Quaternion::new(
                    b[19] as f64,
                    b[16] as f64,
                    b[17] as f64,
                    b[18] as f64,
                )));
            out.force.push(v(24));
            out.torque.push(v(28));
        }
        Ok(out)
    }

    /// Copy the device's state back into `e` (the engine it was made from): bodies, node
    /// histories, the faces' intact counts and contact flags, time and step count. The energy
    /// ledger is not kept on the device and is left as it was.
    pub fn write_back(&self, e: &mut Engine) -> Result<(), String> {
        if e.bodies.len() != self.n_bodies || e.bonds.len() != self.n_nodes {
            return Err("write_back needs the engine the device state was made from".into());
        }
        let d = self.read()?;
        e.bodies.pos = d.pos;
        e.bodies.vel = d.vel;
        e.bodies.angvel = d.angvel;
        e.bodies.quat = d.quat;
        let raw = self
            .gpu
            .download(&self.states, (STATE_BYTES * self.n_nodes) as u64)?;
        for (k, c) in raw.chunks_exact(STATE_BYTES).enumerate() {
            let (st, loaded) = state_from(c);
            e.bonds.state[k] = st;
            e.bonds.virgin[k] = !loaded;
        }
        let raw = self
            .gpu
            .download(&self.dyn_faces, (FACE_DYN_BYTES * self.n_faces) as u64)?;
        for (f, c) in raw.chunks_exact(FACE_DYN_BYTES).enumerate() {
            e.bonds.face_intact[f] = u32::from_le_bytes([c[80], c[81], c[82], c[83]]);
            e.bonds.face_contact[f] = c[84] != 0;
        }
        e.time += self.steps as f64 * self.dt;
        e.steps += self.steps;
        Ok(())
    }

    /// Bond nodes broken so far.
    pub fn broken_nodes(&self) -> Result<usize, String> {
        let raw = self
            .gpu
            .download(&self.states, (STATE_BYTES * self.n_nodes) as u64)?;
        Ok(raw
            .chunks_exact(STATE_BYTES)
            .filter(|c| c[24] & 1 != 0)
            .count())
    }

    /// Faces whose nodes have all failed and opened (where contact would act).
    pub fn faces_in_contact(&self) -> Result<usize, String> {
        let raw = self
            .gpu
            .download(&self.dyn_faces, (FACE_DYN_BYTES * self.n_faces) as u64)?;
        Ok(raw
            .chunks_exact(FACE_DYN_BYTES)
            .filter(|c| c[84] != 0)
            .count())
    }

    /// Device bytes per body (with its contact springs and grid entries), face and node of
    /// this step's arrays, and the grid's fixed part.
    pub fn bytes(&self) -> (usize, usize, usize, usize) {
        (
            BODY_BYTES + 16 * MAX_PAIRS + 8,
            FACE_BYTES + FACE_DYN_BYTES,
            NODE_BYTES + STATE_BYTES,
            4 * (3 * self.buckets as usize + 1),
        )
    }
}
