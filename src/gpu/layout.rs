//! The device's buffer records as Rust structs: each mirrors the WGSL struct of the same name
//! in `shaders/` field for field (`#[repr(C)]`, plain old data through bytemuck), so the host
//! packs and reads them by field name, never by byte offset. A vec4<f32> is `[f32; 4]`, a
//! vec3<f32> followed by a u32 is `[f32; 3]` and the u32 (WGSL puts the u32 in the vec3's
//! padding). The test below checks every struct's size and field offsets against the shader's
//! own layout, as naga reflects it. Bytes go to the device in the host's byte order, which is
//! little-endian on every target wgpu runs on here (x86_64, aarch64).

use bytemuck::{Pod, Zeroable};

/// `Params` of shaders/step/common.wgsl: the step's constants (uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Params {
    /// Gravity xyz (m/s²), w: the time step (s).
    pub gravity: [f32; 4],
    /// Normal bond stiffness, Pa.
    pub k_n: f32,
    /// Tangential bond stiffness, Pa.
    pub k_t: f32,
    /// Mode I fracture energy, J/m².
    pub g_i: f32,
    /// Mode II fracture energy, J/m².
    pub g_ii: f32,
    /// Crack viscosity, Pa·s/m.
    pub viscosity: f32,
    /// Contact friction coefficient.
    pub friction: f32,
    /// The bond law's device id.
    pub law: u32,
    /// Bodies.
    pub n_bodies: u32,
    /// Bonded faces.
    pub n_faces: u32,
    /// Walls.
    pub n_walls: u32,
    /// Contact dashpot ratio.
    pub zeta: f32,
    /// Offset of the cell faces' (start, count) pairs in the geometry integers.
    pub geom_faces: u32,
    /// Offset of the face vertex indices in the geometry integers.
    pub geom_index: u32,
    /// Offset of the incidence lists in the geometry integers.
    pub geom_incidence: u32,
    /// Hash buckets − 1.
    pub grid_mask: u32,
    /// Offset of the cell face planes in the vertex array.
    pub geom_planes: u32,
    /// Grid spacing, m.
    pub grid_cell: f32,
    /// Contact stiffness scale × k_n, Pa.
    pub contact_kn: f32,
    /// Poisson's ratio.
    pub poisson: f32,
    /// tan φ of the bonds' shear strength.
    pub bond_friction: f32,
    /// The discharge watch: outlet z (m), top z (m), largest radius (m), crumbling overlap.
    pub watch: [f32; 4],
    /// x: fracture viscosity (Pa·s/m); y: the through-squeeze crumbling threshold; zw unused.
    pub rates: [f32; 4],
}

/// `Body` of shaders/step/common.wgsl: one cell (see the shader for each field's meaning).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Body {
    /// Position at upload xyz (m); w: scale.
    pub pos: [f32; 4],
    /// Change since upload in whole position quanta; w: its fine part x.
    pub dpos: [f32; 4],
    /// Velocity (m/s); w: 1/m (0: not dynamic).
    pub vel: [f32; 4],
    /// Angular velocity (world, rad/s); w: the fine part y of the change since upload.
    pub w: [f32; 4],
    /// Orientation (body → world), x y z w.
    pub q: [f32; 4],
    /// Principal moments (kg·m²); w: mass (kg).
    pub inertia: [f32; 4],
    /// Force (N); w: the overlap volume of the body's contacts (m³).
    pub force: [f32; 4],
    /// Torque (N·m).
    pub torque: [f32; 4],
    /// Vector part of this step's rotation increment (body frame).
    pub dq: [f32; 4],
    /// Lever (m), volume-equivalent radius (m), bounding radius (m), shape index.
    pub contact: [f32; 4],
    /// Tangential contact force held against each wall (N); w: the normal force this step.
    pub ft: [[f32; 4]; 2],
    /// Force of this step's cell contacts (N); w: their overlap volume (m³).
    pub cforce: [f32; 4],
    /// Their torque about the centroid, N·m.
    pub ctorque: [f32; 4],
    /// Per wall: the body's force on it (N); w: power put in (W).
    pub wf: [[f32; 4]; 2],
    /// Per wall: its torque about the wall's origin (N·m); w: overlap (m³).
    pub wt: [[f32; 4]; 2],
    /// Orientation at upload (or where the rotation was last folded in), x y z w.
    pub q0: [f32; 4],
    /// Rotation since q0 in whole quanta; w: the fine part z of the change since upload.
    pub qacc: [f32; 4],
    /// The rest of that rotation below a quantum.
    pub qfine: [f32; 4],
}

/// `Face` of shaders/step/common.wgsl: a bonded face's constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Face {
    /// First body.
    pub i: u32,
    /// Second body.
    pub j: u32,
    /// First node.
    pub node_start: u32,
    /// Nodes.
    pub node_count: u32,
    /// Normal in i's frame; w: reference length (m).
    pub normal_i: [f32; 4],
    /// Normal in j's frame; w: area per node (m²).
    pub normal_j: [f32; 4],
    /// Tensile strength, Pa.
    pub strength_n: f32,
    /// Shear strength, Pa.
    pub strength_t: f32,
    /// Slide limit, m.
    pub slide_limit: f32,
    /// Node dashpot, N·s/m.
    pub damping: f32,
    /// Relative rotation at upload (quaternion x y z w).
    pub qref: [f32; 4],
    /// Centroid separation at upload in i's frame, m.
    pub dxb0: [f32; 4],
}

/// `FaceDyn` of shaders/step/common.wgsl: a bonded face's state.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct FaceDyn {
    /// Change of the centroid separation since upload, i's frame, m.
    pub delta: [f32; 3],
    /// Nodes not yet broken.
    pub intact: u32,
    /// Vector part of the relative rotation's change since upload.
    pub rel: [f32; 3],
    /// Bit 0: contact's business (every node failed); bit 1: torn.
    pub contact: u32,
    /// Force on i (N); w: elastic energy (J).
    pub f_i: [f32; 4],
    /// Torque on i (N·m); w: energy dissipated this step (J).
    pub t_i: [f32; 4],
    /// Torque on j (N·m).
    pub t_j: [f32; 4],
}

/// `FaceDyn::contact` bit: every node failed, contact acts across the face.
pub const FACE_CONTACT: u32 = 1;
/// `FaceDyn::contact` bit: the face is torn.
pub const FACE_TORN: u32 = 2;

/// `Node` of shaders/step/common.wgsl: a bond node's constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Node {
    /// Anchor in body i's frame, m.
    pub anchor_i: [f32; 3],
    /// Opening at upload in body i's frame, m.
    pub s: [f32; 3],
}

/// `State` of laws.wgsl: a bond node's history.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct State {
    /// Damage.
    pub damage: f32,
    /// Largest effective opening, m.
    pub kappa: f32,
    /// The law's history slots.
    pub a0: f32,
    /// The law's history slots.
    pub a1: f32,
    /// The law's history slots.
    pub a2: f32,
    /// Energy dissipated, J/m².
    pub dissipated: f32,
    /// Bit 0 broken, bit 1 coarse, bit 2 loaded past onset.
    pub flags: u32,
}

/// One cell-contact slot of the `hist` buffer (three vec4 a slot, MAX_PAIRS slots a body):
/// the tangential spring xyz (N) and the partner + 1 as bits; then the step's outputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ContactSlot {
    /// Spring xyz, N; w: the partner's index + 1, as bits (0: free slot).
    pub spring: [f32; 4],
    /// The step's output: force and overlap volume.
    pub force: [f32; 4],
    /// The step's output: the partner's torque.
    pub torque: [f32; 4],
}

/// `Wall` of shaders/step/common.wgsl: a plane or a surface of revolution, its pose and what
/// the bodies did to it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Wall {
    /// Plane: a point; revolution: the frame's origin at upload (m); w: kind (0 plane).
    pub point: [f32; 4],
    /// Plane: the unit normal into the domain; revolution: profile start, count, solid sign.
    pub normal: [f32; 4],
    /// The frame's rotation now (wall → world), x y z w.
    pub q: [f32; 4],
    /// The origin's shift since upload (m); w: φ − φ₀ (rad).
    pub shift: [f32; 4],
    /// The origin's velocity (m/s); w: 1 when the wall gyrates.
    pub vel: [f32; 4],
    /// φ₀ (rad), nutation θ (rad), φ̇ and ψ̇ (rad/s).
    pub gyr: [f32; 4],
    /// Force of the bodies on the wall (N); w: the power the wall put in (W).
    pub force: [f32; 4],
    /// Their torque about the origin (N·m); w: the contact forces along the normal (N).
    pub torque: [f32; 4],
}

/// `Hydraulics` of shaders/step/common.wgsl: the hydraulics that carry one wall.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Hydraulics {
    /// The wall carried (≥ the walls' count: none).
    pub wall: u32,
    /// 1 while in relief.
    pub relieving: u32,
    /// Steps recorded since upload.
    pub steps: u32,
    /// 1: free spin.
    pub free_spin: u32,
    /// The wall's offset above mid travel at upload, m.
    pub h0: f32,
    /// Offset of the CSS setpoint, m.
    pub h_target: f32,
    /// Setting rate, m/s.
    pub setting_rate: f32,
    /// Relief rate, m/s.
    pub relief_rate: f32,
    /// Relief pressure, Pa.
    pub relief_pressure: f32,
    /// Half travel, m.
    pub travel: f32,
    /// The shaft's weight, N.
    pub weight: f32,
    /// Piston area, m².
    pub piston_area: f32,
    /// Spin inertia, kg·m².
    pub spin_inertia: f32,
    /// Bearing friction torque, N·m.
    pub spin_friction: f32,
    /// Padding.
    pub pad0: f32,
    /// Padding.
    pub pad1: f32,
}

/// The fixed part of `Machine` of shaders/step/common.wgsl (the per-step records follow it).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct MachineHeader {
    /// The walls.
    pub walls: [Wall; 2],
    /// The hydraulics.
    pub hyd: Hydraulics,
}

/// One step's record in `Machine::record` (three vec4): the carried wall's power (W), force z
/// (N), φ − φ₀ (rad), offset (m); relieving, ψ̇ (rad/s), the bodies' energy (J), every wall's
/// power (W); the energy's magnitude (J), the rocks' torque about the wall's axis (N·m), its
/// normal force (N), unused.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Record {
    /// Power, force z, φ − φ₀, offset.
    pub wall: [f32; 4],
    /// Relieving, ψ̇, energy, every wall's power.
    pub state: [f32; 4],
    /// Energy magnitude, axial torque, normal force, unused.
    pub sums: [f32; 4],
}

/// Records from device bytes (which need not be aligned for the type).
pub fn records<T: Pod>(bytes: &[u8]) -> Vec<T> {
    bytes
        .chunks_exact(std::mem::size_of::<T>())
        .map(bytemuck::pod_read_unaligned)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// Each field's name and offset, as Rust lays the struct out.
    macro_rules! fields {
        ($t:ty { $($f:ident),* $(,)? }) => {
            (stringify!($t), size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
        };
    }

    /// The WGSL struct `name` of `module`: its size and its members' names and offsets.
    fn reflected(module: &naga::Module, name: &str) -> Option<(usize, Vec<(String, usize)>)> {
        module.types.iter().find_map(|(_, ty)| match &ty.inner {
            naga::TypeInner::Struct { members, span } if ty.name.as_deref() == Some(name) => {
                Some((
                    *span as usize,
                    members
                        .iter()
                        .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                        .collect(),
                ))
            }
            _ => None,
        })
    }

    #[test]
    fn every_record_matches_the_shaders_own_layout() -> Result<(), String> {
        let source = super::super::engine::shader();
        let module =
            naga::front::wgsl::parse_str(&source).map_err(|e| e.emit_to_string(&source))?;
        let structs = [
            fields!(Params {
                gravity,
                k_n,
                k_t,
                g_i,
                g_ii,
                viscosity,
                friction,
                law,
                n_bodies,
                n_faces,
                n_walls,
                zeta,
                geom_faces,
                geom_index,
                geom_incidence,
                grid_mask,
                geom_planes,
                grid_cell,
                contact_kn,
                poisson,
                bond_friction,
                watch,
                rates
            }),
            fields!(Body {
                pos,
                dpos,
                vel,
                w,
                q,
                inertia,
                force,
                torque,
                dq,
                contact,
                ft,
                cforce,
                ctorque,
                wf,
                wt,
                q0,
                qacc,
                qfine
            }),
            fields!(Face {
                i,
                j,
                node_start,
                node_count,
                normal_i,
                normal_j,
                strength_n,
                strength_t,
                slide_limit,
                damping,
                qref,
                dxb0
            }),
            fields!(FaceDyn {
                delta,
                intact,
                rel,
                contact,
                f_i,
                t_i,
                t_j
            }),
            fields!(Node { anchor_i, s }),
            fields!(State {
                damage,
                kappa,
                a0,
                a1,
                a2,
                dissipated,
                flags
            }),
        ];
        for (name, size, rust) in structs {
            let (span, wgsl) = reflected(&module, name).ok_or(format!("no struct {name}"))?;
            assert_eq!(size, span, "{name}: Rust {size} B, WGSL {span} B");
            let rust: Vec<(String, usize)> =
                rust.into_iter().map(|(n, o)| (n.to_string(), o)).collect();
            assert_eq!(rust, wgsl, "{name}: fields and offsets");
        }
        // The machine: its header, then the runtime-sized records (three vec4 each).
        let (_, machine) = reflected(&module, "Machine").ok_or("no struct Machine")?;
        let header = fields!(MachineHeader { walls, hyd });
        let mut expected: Vec<(String, usize)> = header
            .2
            .into_iter()
            .map(|(n, o)| (n.to_string(), o))
            .collect();
        expected.push(("record".into(), header.1));
        assert_eq!(machine, expected, "Machine: fields and offsets");
        assert_eq!(size_of::<Record>(), 48);
        // The contact slots are a vec4 array in the shader: three vec4 a slot.
        assert_eq!(size_of::<ContactSlot>(), 48);
        Ok(())
    }
}
