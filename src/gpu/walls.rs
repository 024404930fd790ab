//! The device's machine buffer (`Machine` in `shaders/step/common.wgsl`): the walls with their pose
//! and motion, the hydraulics that carry one of them (the crusher's mantle), and a record per
//! step of that wall's sensors. Packing on upload, unpacking on read-back.
//!
//! On the device a wall's pose is its pose at upload (f64 on the host, rounded once) plus
//! what it has moved since, kept small: the origin's shift and the eccentric angle's change,
//! so f32 resolves each step's motion (a mantle moves ~0.1 µm per step, below f32's
//! resolution of an absolute position in a 0.5 m machine).

use super::layout::{self, records, MachineHeader, Record};
use crate::dem::walls::{Wall, WallShape};
use crate::geom::profile::{Profile, Solid};
use crate::geom::V3;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::mem::{offset_of, size_of};

/// Walls the device step takes.
pub const MAX_WALLS: usize = 2;
/// Bytes before the per-step records.
pub const HEADER_BYTES: usize = size_of::<MachineHeader>();
/// Byte offset of the hydraulics' setpoint in the machine buffer.
pub const TARGET_OFFSET: usize =
    offset_of!(MachineHeader, hyd) + offset_of!(layout::Hydraulics, h_target);

/// Byte offset of wall `k`'s gyration row (φ₀, θ, φ̇, ψ̇) in the machine buffer.
pub fn gyration_offset(k: usize) -> usize {
    offset_of!(MachineHeader, walls) + k * size_of::<layout::Wall>() + offset_of!(layout::Wall, gyr)
}
/// Steps the ring of records holds: the last ones taken.
pub const RECORD_STEPS: usize = 4096;
/// Bytes of one step's record.
pub const RECORD_BYTES: usize = size_of::<Record>();
/// Bytes of the whole machine buffer.
pub const MACHINE_BYTES: usize = HEADER_BYTES + RECORD_STEPS * RECORD_BYTES;

/// The hydraulics that carry a wall (the crusher's mantle): the same law as
/// `Crusher::step`, run on the device every step from the last evaluation's force.
#[derive(Clone, Debug, PartialEq)]
pub struct Hydraulics {
    /// Index of the wall carried.
    pub wall: usize,
    /// Its offset above mid travel now, m.
    pub offset: f64,
    /// Offset of the setpoint, m.
    pub target: f64,
    /// Setting rate, m/s.
    pub setting_rate: f64,
    /// Relief rate, m/s.
    pub relief_rate: f64,
    /// Relief pressure, Pa.
    pub relief_pressure: f64,
    /// Half travel, m.
    pub travel: f64,
    /// Weight of the shaft on the piston, N.
    pub weight: f64,
    /// Piston area, m².
    pub piston_area: f64,
    /// In relief now.
    pub relieving: bool,
    /// Free spin: (inertia kg·m², bearing friction torque N·m); `None` for prescribed spin.
    pub free_spin: Option<(f64, f64)>,
}

/// One step's record of the carried wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Power the wall put into the bodies, W.
    pub power: f64,
    /// z force of the bodies on the wall, N.
    pub force_z: f64,
    /// Offset above mid travel after the step, m.
    pub offset: f64,
    /// In relief during the step.
    pub relieving: bool,
    /// Spin speed after the step (relative to the ground), rad/s.
    pub spin_speed: f64,
    /// The bodies' energy after the step: kinetic, gravity's potential relative to the
    /// upload, elastic (bonds and contacts), J.
    pub energy: f64,
    /// Its magnitude (kinetic + |potential| + elastic), J.
    pub energy_scale: f64,
    /// Power every wall put in at the step, W.
    pub wall_power: f64,
    /// The rocks' torque about the carried wall's axis at the step, N·m.
    pub axial_torque: f64,
    /// The carried wall's contact forces along its normal, summed, at the step, N.
    pub normal_force: f64,
}

/// What the machine buffer holds after some steps.
#[derive(Clone, Debug, Default)]
pub struct MachineState {
    /// Per wall: the origin's shift since upload, m.
    pub shift: Vec<V3>,
    /// Per wall: the origin's velocity now, m/s.
    pub velocity: Vec<V3>,
    /// Per wall: force of the bodies on it at the last evaluation, N.
    pub force: Vec<V3>,
    /// Per wall: their torque about its origin, N·m.
    pub torque: Vec<V3>,
    /// Per wall: the contact forces along its normal, summed, N.
    pub normal_force: Vec<f64>,
    /// Per wall: the power it put in, W.
    pub power: Vec<f64>,
    /// Per wall: spin speed now, rad/s.
    pub spin_speed: Vec<f64>,
    /// Hydraulics in relief now.
    pub relieving: bool,
    /// Steps taken since upload (as the device counted them).
    pub steps: u64,
    /// The records of the last of those steps (at most [`RECORD_STEPS`]), in order.
    pub records: Vec<StepRecord>,
}

fn v4(v: &V3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

/// The angle `a` in [−π, π).
fn wrapped(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Whether the device step can move `w`; the error says why not.
pub fn supported(w: &Wall) -> Result<(), String> {
    if w.gyration.is_some() && !matches!(w.shape, WallShape::Revolution(_)) {
        return Err(format!(
            "wall '{}': the device step gyrates only walls of revolution",
            w.name
        ));
    }
    Ok(())
}

/// The profile's sign as the shader takes it (+1: solid outside).
fn solid_sign(p: &Profile) -> f64 {
    match p.solid {
        Solid::Outside => 1.0,
        Solid::Inside => -1.0,
    }
}

/// Pack the walls (with their profiles at `profile_rows`, vec4 index, in the vertex buffer;
/// returned as rows to append there) and the hydraulics into the machine buffer's header.
pub fn pack(
    walls: &[Wall],
    hyd: Option<&Hydraulics>,
    first_profile_row: usize,
) -> Result<(Vec<u8>, Vec<[f32; 4]>), String> {
    if walls.len() > MAX_WALLS {
        return Err(format!(
            "the device step takes at most {MAX_WALLS} walls, this engine has {}",
            walls.len()
        ));
    }
    let mut header = MachineHeader::default();
    let mut rows = Vec::new();
    for (k, d) in header.walls.iter_mut().enumerate() {
        d.normal = [0.0, 0.0, 1.0, 0.0];
        d.q = [0.0, 0.0, 0.0, 1.0];
        if let Some(w) = walls.get(k) {
            supported(w)?;
            match &w.shape {
                WallShape::HalfSpace { point, normal } => {
                    d.point = v4(&(w.origin + w.rotation * point), 0.0);
                    d.normal = v4(&(w.rotation * normal), 0.0);
                }
                WallShape::Revolution(p) => {
                    let start = first_profile_row + rows.len();
                    d.point = v4(&w.origin, 1.0);
                    d.normal = [
                        start as f32,
                        p.points.len() as f32,
                        solid_sign(p) as f32,
                        0.0,
                    ];
                    rows.extend(
                        p.points
                            .iter()
                            .map(|q| [q[0] as f32, q[1] as f32, 0.0, 0.0]),
                    );
                    let rot = match &w.gyration {
                        // The geometry's rotation R_z(φ) R_y(θ) (see the shader's Wall).
                        Some(g) => {
                            let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), g.phase);
                            let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), g.nutation);
                            (rz * ry).into_inner()
                        }
                        None => w.rotation,
                    };
                    let q = UnitQuaternion::from_matrix(&rot).coords;
                    d.q = [q.x as f32, q.y as f32, q.z as f32, q.w as f32];
                }
            }
            d.vel = v4(&w.velocity, if w.gyration.is_some() { 1.0 } else { 0.0 });
            if let Some(g) = &w.gyration {
                d.gyr = [
                    wrapped(g.phase) as f32,
                    g.nutation as f32,
                    g.eccentric_speed as f32,
                    g.spin_speed as f32,
                ];
            }
            d.force = v4(&w.force, w.power);
            d.torque = v4(&w.torque, w.normal_force);
        }
    }
    header.hyd = match hyd {
        Some(h) => {
            if h.wall >= walls.len() {
                return Err(format!(
                    "the hydraulics carry wall {}, which is not there",
                    h.wall
                ));
            }
            let (inertia, friction) = h.free_spin.unwrap_or((1.0, 0.0));
            layout::Hydraulics {
                wall: h.wall as u32,
                relieving: u32::from(h.relieving),
                steps: 0,
                free_spin: u32::from(h.free_spin.is_some()),
                h0: h.offset as f32,
                h_target: h.target as f32,
                setting_rate: h.setting_rate as f32,
                relief_rate: h.relief_rate as f32,
                relief_pressure: h.relief_pressure as f32,
                travel: h.travel as f32,
                weight: h.weight as f32,
                piston_area: h.piston_area as f32,
                spin_inertia: inertia as f32,
                spin_friction: friction as f32,
                pad0: 0.0,
                pad1: 0.0,
            }
        }
        None => layout::Hydraulics {
            wall: u32::MAX,
            ..layout::Hydraulics::default()
        },
    };
    let mut out = bytemuck::bytes_of(&header).to_vec();
    out.resize(MACHINE_BYTES, 0);
    Ok((out, rows))
}

/// Unpack the machine buffer of `n_walls` walls.
pub fn unpack(raw: &[u8], n_walls: usize) -> Result<MachineState, String> {
    if raw.len() < HEADER_BYTES {
        return Err("the machine buffer came back short".into());
    }
    let header: MachineHeader = bytemuck::pod_read_unaligned(&raw[..HEADER_BYTES]);
    let v = |x: &[f32; 4]| V3::new(x[0] as f64, x[1] as f64, x[2] as f64);
    let mut s = MachineState::default();
    for w in header.walls.iter().take(n_walls.min(MAX_WALLS)) {
        s.shift.push(v(&w.shift));
        s.velocity.push(v(&w.vel));
        s.spin_speed.push(w.gyr[3] as f64);
        s.force.push(v(&w.force));
        s.power.push(w.force[3] as f64);
        s.torque.push(v(&w.torque));
        s.normal_force.push(w.torque[3] as f64);
    }
    s.relieving = header.hyd.relieving != 0;
    s.steps = header.hyd.steps as u64;
    let kept = (s.steps as usize).min(RECORD_STEPS);
    if raw.len() < HEADER_BYTES + RECORD_BYTES * kept {
        return Err("the machine buffer's records came back short".into());
    }
    let ring: Vec<Record> = records(&raw[HEADER_BYTES..]);
    let first = s.steps as usize - kept;
    for k in first..s.steps as usize {
        let r = &ring[k % RECORD_STEPS];
        s.records.push(StepRecord {
            power: r.wall[0] as f64,
            force_z: r.wall[1] as f64,
            offset: r.wall[3] as f64,
            relieving: r.state[0] != 0.0,
            spin_speed: r.state[1] as f64,
            energy: r.state[2] as f64,
            wall_power: r.state[3] as f64,
            energy_scale: r.sums[0] as f64,
            axial_torque: r.sums[1] as f64,
            normal_force: r.sums[2] as f64,
        });
    }
    Ok(s)
}

/// Move the host's walls by what the device did over `steps` more steps of `dt` (the pose in
/// f64, the eccentric angle and spin advanced step by step as `Wall::advance` does; the
/// origin by the device's shift beyond `shift_before`), and take the device's last forces.
/// Under free spin, wall `free_spin_wall` takes each step's spin speed from `records` (those
/// of the last of these steps).
pub fn advance_host(
    walls: &mut [Wall],
    s: &MachineState,
    shift_before: &[V3],
    records: &[StepRecord],
    steps: u64,
    dt: f64,
    free_spin_wall: Option<usize>,
) {
    for (k, w) in walls.iter_mut().enumerate().take(MAX_WALLS) {
        w.origin += s.shift[k] - shift_before.get(k).copied().unwrap_or_default();
        w.velocity = s.velocity[k];
        w.force = s.force[k];
        w.torque = s.torque[k];
        w.normal_force = s.normal_force[k];
        w.power = s.power[k];
        let free_spin = free_spin_wall == Some(k);
        let first_recorded = (steps as usize).saturating_sub(records.len());
        if let Some(g) = &mut w.gyration {
            for n in 0..steps as usize {
                g.phase += g.eccentric_speed * dt;
                g.spin += g.spin_speed * dt;
                if free_spin && n >= first_recorded {
                    g.spin_speed = records[n - first_recorded].spin_speed;
                }
            }
            if free_spin {
                g.spin_speed = s.spin_speed[k];
            }
            w.rotation = g.rotation();
        }
    }
}
