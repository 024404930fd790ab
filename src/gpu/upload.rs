//! Putting an engine on the device: the step's constants, the bodies, bonded faces and nodes
//! as the typed records of [`super::layout`], the cell geometry as integers and vertices, the
//! machine buffer, the contact springs, and the bind group over them all.

use super::bond_laws::device_state;
use super::context::{f32_bytes, Gpu};
use super::engine::{Watch, MAX_PAIRS};
use super::layout;
use super::walls::{self, Hydraulics};
use crate::dem::bondlaw::device_law_id;
use crate::dem::contact::keys::{wall_key, ContactKey};
use crate::dem::contact::restitution::damping_ratio_for;
use crate::dem::contact::LEVER_RATIO;
use crate::dem::state::Motion;
use crate::dem::Engine;
use crate::geom::V3;
use nalgebra::UnitQuaternion;

/// The buffers of one upload.
pub(super) struct Loaded {
    pub(super) buckets: u32,
    pub(super) group: wgpu::BindGroup,
    pub(super) bodies: wgpu::Buffer,
    pub(super) dyn_faces: wgpu::Buffer,
    pub(super) states: wgpu::Buffer,
    pub(super) guard: wgpu::Buffer,
    pub(super) hist: wgpu::Buffer,
    pub(super) machine: wgpu::Buffer,
    pub(super) _buffers: Vec<wgpu::Buffer>,
    pub(super) n_bodies: usize,
    pub(super) n_faces: usize,
    pub(super) n_nodes: usize,
    pub(super) n_walls: usize,
    /// The wall the hydraulics carry under free spin (its spin speed comes from the records).
    pub(super) free_spin_wall: Option<usize>,
    /// Positions at upload (f64); the device adds its accumulated change.
    pub(super) pos0: Vec<V3>,
    /// Orientations at upload (f64); the device composes its accumulated rotation.
    pub(super) quat0: Vec<UnitQuaternion<f64>>,
    /// Relative energy gain that counts as an instability (the engine's).
    pub(super) energy_tolerance: f64,
    /// The critical time step of the bodies uploaded, s (for the messages).
    pub(super) dt_crit: f64,
}

pub(super) fn v4(v: &V3, w: f64) -> [f32; 4] {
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

/// Upload `engine` (prepared first if it is not) into fresh buffers bound for `layout`.
pub(super) fn load(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    engine: &mut Engine,
    hyd: Option<&Hydraulics>,
    watch: Option<&Watch>,
) -> Result<Loaded, String> {
    if engine.bodies.is_empty() {
        return Err("the device step needs at least one body".into());
    }
    if !engine.is_ready() {
        engine.prepare().map_err(|e| e.to_string())?;
    }
    let b = &engine.bodies;
    let law = device_law_id(&engine.config.law)?;
    let m = &engine.material;
    let (k_n, k_t) = m.bond_stiffness();
    let dt = engine.dt();
    let g = engine.config.gravity;
    let n_bodies = b.len();
    let bonds = &engine.bonds;
    let n_faces = bonds.face_count();
    let n_nodes = bonds.len();

    let mut params = layout::Params {
        gravity: v4(&g, dt),
        k_n: k_n as f32,
        k_t: k_t as f32,
        g_i: m.fracture_energy_i as f32,
        g_ii: m.g_ii() as f32,
        viscosity: m.viscosity as f32,
        friction: m.friction as f32,
        law,
        n_bodies: n_bodies as u32,
        n_faces: n_faces as u32,
        n_walls: engine.walls.len() as u32,
        zeta: damping_ratio_for(m.restitution) as f32,
        contact_kn: (m.contact_stiffness_scale * k_n) as f32,
        poisson: m.poisson_ratio as f32,
        bond_friction: m.bond_friction_tan() as f32,
        watch: watch.map_or([0.0; 4], |w| {
            [w.outlet_z, w.top_z, w.max_r, w.crumble].map(|x| x as f32)
        }),
        rates: [
            m.fracture_viscosity as f32,
            watch.map_or(0.0, |w| w.crumble_stress) as f32,
            0.0,
            0.0,
        ],
        ..layout::Params::default()
    };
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
    params.geom_faces = geom_faces;
    // Profiles after the vertices and the face planes (whose count is known).
    let n_planes: usize = shapes.iter().map(|sh| sh.poly.faces.len()).sum();
    let (machine_bytes, profile_rows) =
        walls::pack(&engine.walls, hyd, verts.len() / 16 + n_planes)?;
    let rmax = (0..n_bodies)
        .map(|i| shapes[b.shape[i] as usize].radius * b.scale[i])
        .fold(0.0, f64::max);
    let buckets = (2 * n_bodies).next_power_of_two().max(1024);
    params.geom_index = geom_index;
    params.geom_incidence = geom_incidence;
    params.grid_mask = (buckets - 1) as u32;
    params.geom_planes = (verts.len() / 16) as u32;
    params.grid_cell = (2.0 * rmax).max(1e-6) as f32;
    // The cell face planes follow the vertices, in the faces' order, then the profiles.
    for sh in shapes {
        for f in &sh.poly.faces {
            push4(&mut verts, v4(&f.normal, f.offset));
        }
    }
    for r in profile_rows {
        push4(&mut verts, r);
    }

    let history: std::collections::HashMap<u64, V3> =
        engine.contact_history().iter().copied().collect();
    let q4 = |q: &UnitQuaternion<f64>| {
        let c = q.coords;
        [c.x as f32, c.y as f32, c.z as f32, c.w as f32]
    };
    let mut bb = Vec::with_capacity(n_bodies);
    for i in 0..n_bodies {
        let dynamic = b.motion[i] == Motion::Dynamic;
        let inv_m = if dynamic { 1.0 / b.mass[i] } else { 0.0 };
        // What the contact constants need (as the CPU's contact_params).
        let sh = &shapes[b.shape[i] as usize];
        let lever = LEVER_RATIO * sh.lever_radius() * b.scale[i];
        // The springs held against the walls; the rest is the step's scratch.
        let ft = |w: usize| {
            let f = history
                .get(&wall_key(w, i as u32))
                .copied()
                .unwrap_or_default();
            v4(&f, 0.0)
        };
        bb.push(layout::Body {
            pos: v4(&b.pos[i], b.scale[i]),
            vel: v4(&b.vel[i], inv_m),
            w: v4(&b.angvel[i], 0.0),
            q: q4(&b.quat[i]),
            inertia: v4(&b.inertia[i], b.mass[i]),
            force: v4(&b.force[i], 0.0),
            torque: v4(&b.torque[i], 0.0),
            contact: [
                lever as f32,
                (sh.r_eq * b.scale[i]) as f32,
                (sh.radius * b.scale[i]) as f32,
                b.shape[i] as f32,
            ],
            ft: [ft(0), ft(1)],
            // The orientation at upload and the rotation since (none yet).
            q0: q4(&b.quat[i]),
            ..layout::Body::default()
        });
    }

    let zeta = m.bond_damping_ratio;
    let mut fb = Vec::with_capacity(n_faces);
    let mut db = Vec::with_capacity(n_faces);
    for f in 0..n_faces {
        let (i, j) = bonds.face_bodies[f];
        let (start, count) = bonds.face_nodes[f];
        let k_node = k_n * bonds.face_node_area[f] / bonds.face_length[f];
        let m_eff = b.effective_mass(i as usize, j as usize);
        let damping = if zeta > 0.0 && m_eff.is_finite() {
            2.0 * zeta * (m_eff * k_node).sqrt()
        } else {
            0.0
        };
        let (qi, qj) = (b.quat[i as usize], b.quat[j as usize]);
        let dx = b.pos[j as usize] - b.pos[i as usize];
        fb.push(layout::Face {
            i,
            j,
            node_start: start,
            node_count: count,
            normal_i: v4(&bonds.face_normal_i[f], bonds.face_length[f]),
            normal_j: v4(&bonds.face_normal_j[f], bonds.face_node_area[f]),
            strength_n: bonds.face_strength_n[f] as f32,
            strength_t: bonds.face_strength_t[f] as f32,
            slide_limit: (0.25 * bonds.face_area[f].sqrt()) as f32,
            damping: damping as f32,
            qref: q4(&(qi.inverse() * qj)),
            dxb0: v4(&qi.inverse_transform_vector(&dx), 0.0),
        });
        let torn = bonds.face_torn.get(f).copied().unwrap_or(false);
        let mut contact = 0;
        if bonds.face_contact[f] {
            contact |= layout::FACE_CONTACT;
        }
        if torn {
            contact |= layout::FACE_TORN;
        }
        db.push(layout::FaceDyn {
            intact: bonds.face_intact[f],
            contact,
            ..layout::FaceDyn::default()
        });
    }

    let mut nb = Vec::with_capacity(n_nodes);
    let mut sb = Vec::with_capacity(n_nodes);
    for k in 0..n_nodes {
        // The node's opening now, in f64, written in i's frame (small: it is what f32
        // must not compute from the O(1) quantities it comes from).
        let (i, j) = bonds.node_bodies(k);
        let d0 =
            (b.pos[j] - b.pos[i]) + b.quat[j] * bonds.anchor_j[k] - b.quat[i] * bonds.anchor_i[k];
        let s0 = b.quat[i].inverse_transform_vector(&d0);
        let v3 = |v: &V3| [v.x as f32, v.y as f32, v.z as f32];
        nb.push(layout::Node {
            anchor_i: v3(&bonds.anchor_i[k]),
            s: v3(&s0),
        });
        sb.push(device_state(&bonds.state[k], !bonds.virgin[k]));
    }

    // CSR incidence: per body its faces, in face order, as the CPU gathers them.
    let (count, list) = bonds.incidence(n_bodies);
    geom.extend_from_slice(&count);
    geom.extend_from_slice(&list);
    let mut ib = Vec::new();
    push_u32(&mut ib, &geom);

    use wgpu::BufferUsages as U;
    let p_buf = gpu.upload("params", bytemuck::bytes_of(&params), U::UNIFORM)?;
    let bodies = gpu.upload(
        "bodies",
        bytemuck::cast_slice(&bb),
        U::STORAGE | U::COPY_SRC,
    )?;
    // A scene without bonds still binds one (unused) element of each bond array.
    fn one_at_least<T: Default>(v: &mut Vec<T>) {
        if v.is_empty() {
            v.push(T::default());
        }
    }
    one_at_least(&mut fb);
    one_at_least(&mut db);
    one_at_least(&mut nb);
    one_at_least(&mut sb);
    let faces = gpu.upload("faces", bytemuck::cast_slice(&fb), U::STORAGE)?;
    let dyn_faces = gpu.upload(
        "face state",
        bytemuck::cast_slice(&db),
        U::STORAGE | U::COPY_SRC,
    )?;
    let nodes = gpu.upload("nodes", bytemuck::cast_slice(&nb), U::STORAGE)?;
    let states = gpu.upload(
        "node states",
        bytemuck::cast_slice(&sb),
        U::STORAGE | U::COPY_SRC,
    )?;
    let incidence = gpu.upload("geometry integers", &ib, U::STORAGE)?;
    let guard = gpu.upload("guard", &[0u8; 16], U::STORAGE | U::COPY_SRC)?;
    let geom_verts = gpu.upload("cell vertices", &verts, U::STORAGE)?;
    let grid = gpu.upload(
        "grid",
        &vec![0u8; 4 * (3 * buckets + 1 + 2 * n_bodies)],
        U::STORAGE,
    )?;
    let hist = gpu.upload(
        "contact springs",
        bytemuck::cast_slice(&pair_springs(engine.contact_history(), n_bodies)),
        U::STORAGE | U::COPY_SRC,
    )?;
    let machine = gpu.upload("machine", &machine_bytes, U::STORAGE | U::COPY_SRC)?;

    let group = gpu.bind_group(
        "step",
        layout,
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
            &machine,
        ],
    );
    let free_spin_wall = hyd.filter(|h| h.free_spin.is_some()).map(|h| h.wall);
    Ok(Loaded {
        group,
        bodies,
        dyn_faces,
        states,
        guard,
        hist,
        machine,
        _buffers: vec![p_buf, faces, nodes, incidence, geom_verts, grid],
        buckets: buckets as u32,
        n_bodies,
        n_faces,
        n_nodes,
        n_walls: engine.walls.len(),
        free_spin_wall,
        pos0: engine.bodies.pos.clone(),
        quat0: engine.bodies.quat.clone(),
        energy_tolerance: engine.config.energy_tolerance,
        dt_crit: engine.critical_time_step().0,
    })
}

/// The cell-contact springs of `history` in the device's slots: per body MAX_PAIRS slots,
/// each pair in its smaller index's (spring xyz, partner + 1 as bits; the rest of the slot is
/// the step's output).
fn pair_springs(history: &[(u64, V3)], n_bodies: usize) -> Vec<layout::ContactSlot> {
    let mut slots = vec![layout::ContactSlot::default(); MAX_PAIRS * n_bodies.max(1)];
    let mut used = vec![0usize; n_bodies];
    for &(key, ft) in history {
        if let ContactKey::Pair(i, j) = ContactKey::of(key) {
            let (lo, hi) = (i.min(j) as usize, i.max(j));
            if lo < n_bodies && used[lo] < MAX_PAIRS {
                let partner = f32::from_bits(hi + 1);
                slots[lo * MAX_PAIRS + used[lo]].spring =
                    [ft.x as f32, ft.y as f32, ft.z as f32, partner];
                used[lo] += 1;
            }
        }
    }
    slots
}
