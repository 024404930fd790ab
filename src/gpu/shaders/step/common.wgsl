// The engine step on the device for bonded rocks (compiled after laws.wgsl), in f32. This
// file holds the declarations, bindings and shared helpers; each stage is a file of its own
// in this folder (joined by src/gpu/engine.rs). The kernels, in the order they run:
//   walls_stage (one)      the hydraulics set the carried wall's velocity from the last
//                          force; every wall moves over the step (shift, gyration angle);
//   kick_drift (per body)  first half kick with last step's forces, then the drift
//                          (positions; the symmetric 1-2-3-2-1 free-rotation splitting);
//   grid_* (broad phase)   a hashed grid by counting sort;
//   faces      (per face)  the face's separation, every node's law or crack closure and
//                          dashpot, summed into one force and two torques per face;
//   pairs      (per body)  cell–cell contacts with the partners of larger index, each pair
//                          once, its tangential spring and the partner's share in the
//                          body's slots;
//   contacts   (per body)  the shares the partners of smaller index left, in index order;
//   gather     (per body)  gravity, the body's faces through its CSR incidence list (no
//                          atomics, the sum order fixed) and its contacts with the walls
//                          (overlap of the clipped cell, volumetric spring, dashpot,
//                          Coulomb friction with a tangential spring per body and wall, the
//                          wall's velocity at the contact), then the second half kick and the
//                          finiteness guard;
//   walls_sum  (one group) each wall's force, torque and power summed in a fixed order; free
//                          spin; the step's record of the carried wall.
// Same equations, in the same order, as src/dem/{integrate,bond_stage,closure}.rs.
//
// Precision: no bond opening is formed from absolute positions, nor from the difference of
// two O(1) rotations. A node's opening, written in body i's frame, is
//     d_b = s + Δ + (δ − I) b,
// all small terms: s is the opening at upload (computed in f64 on the host), Δ the change of
// the face's centroid separation in i's frame since upload, δ the change of the relative
// rotation R_iᵀR_j since upload (a near-identity quaternion kept by its vector part), and
// b = Q₀ a_j the node's anchor in i's frame. Δ and δ advance every step by exact
// compositions of the step's own small increments (x_j − x_i gains (v_j − v_i) dt as the
// CPU's x += v dt gives; each body's rotation increment is the product of its five splitting
// rotations), so f32 keeps ~1e-7 of each small quantity, wherever the rock is in the machine
// and however often it has turned. The bodies' positions and orientations, which the host
// reads back at a hand-over and forms bond openings from, are kept the same way: a
// reference at upload plus the change since, the displacement in whole quanta plus a rest
// below one, the orientation as q0 times a near-identity rotation (see kick_drift).

const LOADED: u32 = 4u;
// A face's `contact` word: bit 0, contact has taken over; bit 1, the face is torn for good
// (the CPU's Bonds::face_contact and face_torn).
const FACE_CONTACT: u32 = 1u;
const FACE_TORN: u32 = 2u;
// 2⁻¹⁴ m ≈ 61 µm: the step of the coarse part of a body's displacement since upload.
const POS_QUANTUM: f32 = 6.103515625e-5;
// 2⁻²² ≈ 2.4e-7: the step of the coarse part of the vector part of a body's rotation since
// q0 (which stays below 0.72, far inside the 2²⁴ quanta f32 holds exactly).
const ROT_QUANTUM: f32 = 2.384185791015625e-7;
const MAX_WALLS: u32 = 2u;

// A wall: a plane (kind 0) or a surface of revolution about the wall frame's z axis (kind 1),
// whose profile r(z) is the polyline of `count` points from `start` in geom_verts (r, z),
// solid outside it (sign +1) or inside (−1). A wall translates (its origin moves by `shift`
// since upload) and a wall of revolution may gyrate: its rotation is R_z(φ) R_y(θ). (The full
// gyration is R_z(φ) R_y(θ) R_z(ψ − φ), but the last factor turns a surface of revolution
// into itself: it changes the wall's velocity, which uses ψ̇, never its geometry.)
struct Wall {
    point: vec4<f32>,     // plane: a point; revolution: the frame's origin (at upload). w = kind
    normal: vec4<f32>,    // plane: unit normal into the domain; revolution: start, count, sign
    q: vec4<f32>,         // the frame's rotation now (wall → world)
    shift: vec4<f32>,     // xyz: the origin's displacement since upload, m; w: φ − φ₀, rad
    vel: vec4<f32>,       // xyz: the origin's velocity, m/s; w: 1 when the wall gyrates
    gyr: vec4<f32>,       // φ₀ (rad, in [−π, π)), nutation θ (rad), φ̇ and ψ̇ (rad/s)
    force: vec4<f32>,     // force of the bodies on the wall at the last evaluation, N; w: power the wall put in, W
    torque: vec4<f32>,    // their torque about the origin (a plane's: its point), N·m; w: the
                          // contact forces along the wall's normal, summed, N
}

// The hydraulics that carry one wall (the mantle), as src/crusher/sim.rs: above the relief
// pressure it gives way down to the end of its travel, otherwise it returns to its setting at
// the setting rate; with free spin, its spin follows the rocks' torque against Coulomb
// bearing friction.
struct Hydraulics {
    wall: u32,            // the wall carried (≥ n_walls: none)
    relieving: u32,       // 1 while in relief
    steps: u32,           // steps recorded since upload
    free_spin: u32,       // 1: free spin
    h0: f32,              // the wall's offset above mid travel at upload, m
    h_target: f32,        // offset of the CSS setpoint, m
    setting_rate: f32,    // m/s
    relief_rate: f32,     // m/s
    relief_pressure: f32, // Pa
    travel: f32,          // half travel, m
    weight: f32,          // the shaft's weight, N
    piston_area: f32,     // m²
    spin_inertia: f32,    // kg·m²
    spin_friction: f32,   // bearing friction torque, N·m
    pad0: f32,
    pad1: f32,
}

// Walls, hydraulics and a ring of per-step records: the carried wall's (power W, force z N,
// φ − φ₀ rad, offset m), (relieving, ψ̇ rad/s, the bodies' energy J, every wall's power W)
// and (the energy's magnitude J, the rocks' torque about the carried wall's axis N·m, its
// normal force N, 0). The energy is kinetic + gravity's potential
// relative to the upload + elastic (bonds and contacts).
struct Machine {
    walls: array<Wall, 2>,
    hyd: Hydraulics,
    record: array<vec4<f32>>,
}

struct Params {
    gravity: vec4<f32>,   // xyz, w = dt
    k_n: f32,
    k_t: f32,
    g_i: f32,
    g_ii: f32,
    viscosity: f32,
    friction: f32,
    law: u32,
    n_bodies: u32,
    n_faces: u32,
    n_walls: u32,
    zeta: f32,            // contact dashpot ratio (from the restitution)
    geom_faces: u32,      // offset of the cell faces' (start, count) pairs in geom_u32
    geom_index: u32,      // offset of the face vertex indices in geom_u32
    geom_incidence: u32,  // offset of the incidence lists in geom_u32
    grid_mask: u32,       // hash buckets − 1 (a power of two − 1)
    geom_planes: u32,     // offset of the cell face planes in geom_verts
    grid_cell: f32,       // grid spacing, m (twice the largest bounding radius)
    contact_kn: f32,      // contact stiffness scale × k_n, Pa
    poisson: f32,
    bond_friction: f32,   // tan φ of the bonds' Mohr–Coulomb shear strength
    // What the host's discharge pass would act on (a body is flagged in guard[2] when it may):
    // outlet plane z, top z, largest radius (m), crumbling threshold (fraction of a cell's
    // volume; ≤ 0: no watch).
    watch: vec4<f32>,
    // x: fracture viscosity s_d* of the viscoplastic law, Pa·s/m; y: the crumbling threshold
    // of the through-squeeze (fraction of a cell's volume; ≤ 0: none; see gather); zw unused.
    rates: vec4<f32>,
}

struct Body {
    pos: vec4<f32>,      // xyz: position at upload (output only)
    dpos: vec4<f32>,     // xyz: change since upload, whole POS_QUANTUMs; w: fine part x (see moved)
    vel: vec4<f32>,      // xyz, w = 1/m (0: not dynamic)
    w: vec4<f32>,        // angular velocity (world), xyz; w: fine part y of the change since upload
    q: vec4<f32>,        // orientation (body → world), x y z w
    inertia: vec4<f32>,  // principal moments, xyz; w = m
    force: vec4<f32>,
    torque: vec4<f32>,
    dq: vec4<f32>,       // xyz: vector part of this step's rotation increment (body frame)
    contact: vec4<f32>,  // lever (m), volume-equivalent radius (m), bounding radius (m), shape
    ft: array<vec4<f32>, 2>, // tangential contact force held against each wall, N; w: the
                             // contact force along the wall's normal this step, N
    cforce: vec4<f32>,   // force of this step's cell contacts, N; w: their overlap volume, m³
    ctorque: vec4<f32>,  // their torque about the centroid, N·m
    wf: array<vec4<f32>, 2>, // per wall: force of this body on it, N; w: power put in, W
    wt: array<vec4<f32>, 2>, // per wall: torque on it about its origin, N·m; w: overlap, m³
    q0: vec4<f32>,       // orientation at upload (or where qacc was last folded in), x y z w
    qacc: vec4<f32>,     // xyz: vector part of the rotation since q0 (body frame; its scalar
                         // part is positive, past a quarter turn it is folded into q0), whole
                         // ROT_QUANTUMs; w: fine part z of the change since upload
    qfine: vec4<f32>,    // xyz: the rest of that vector part, below a ROT_QUANTUM; w: unused
}

struct Face {
    i: u32,
    j: u32,
    node_start: u32,
    node_count: u32,
    normal_i: vec4<f32>,  // xyz, w = reference length l
    normal_j: vec4<f32>,  // xyz, w = area per node
    strength_n: f32,
    strength_t: f32,
    slide_limit: f32,
    damping: f32,         // node dashpot, N·s/m
    qref: vec4<f32>,      // relative rotation R_iᵀR_j at upload (quaternion x y z w)
    dxb0: vec4<f32>,      // centroid separation at upload, in i's frame
}

// 80 B: each u32 sits in the padding after a vec3.
struct FaceDyn {
    delta: vec3<f32>,     // Δ: change of the centroid separation since upload, i's frame
    intact: u32,          // nodes not yet broken
    rel: vec3<f32>,       // δ: vector part of the relative rotation's change since upload
    contact: u32,         // bit 0: contact's business (every node failed); bit 1: torn
    f_i: vec4<f32>,       // force on i, xyz; w = elastic energy (J)
    t_i: vec4<f32>,       // torque on i, xyz; w = energy dissipated this step (J)
    t_j: vec4<f32>,       // torque on j, xyz; w unused
}

// Scalars, not vec3s: 24 B a node instead of 32 (nodes are most of a rock's device memory).
struct Node {
    anchor_i: array<f32, 3>,  // a_i, body i frame
    s: array<f32, 3>,         // opening at upload, body i frame
}

@group(0) @binding(0) var<uniform> prm: Params;
@group(0) @binding(1) var<storage, read_write> bodies: array<Body>;
@group(0) @binding(2) var<storage, read> faces: array<Face>;
@group(0) @binding(3) var<storage, read_write> dyn: array<FaceDyn>;
@group(0) @binding(4) var<storage, read> nodes: array<Node>;
@group(0) @binding(5) var<storage, read_write> states: array<State>;
// Read-only integers: per shape (first vertex, vertex count, first face, face count); from
// prm.geom_faces per cell face (first index, index count); from prm.geom_index the faces'
// vertex indices (counter-clockwise about the outward normal); from prm.geom_incidence the
// bodies' list starts (n_bodies + 1) and the lists (face << 1 | side).
@group(0) @binding(6) var<storage, read> geom_u32: array<u32>;
// guard[0]: 1 + index of the first body found non-finite (0: all finite); guard[1]: a bit
// for each kind of trouble, so that one never hides another (GUARD_CANDIDATES: a cell had
// more candidates than it keeps; GUARD_CONTACTS: more contacts; GUARD_LOOPS_CUT: an
// invocation ran out of loop iterations, see `flag_if_loops_cut`); guard[2]: a body the
// discharge pass may remove (see Params.watch).
// (MAX_PAIRS, MAX_CANDIDATES and the GUARD_* bits come from the host: `shader()` in engine.rs.)
@group(0) @binding(7) var<storage, read_write> guard: array<atomic<u32>>;
// Cell vertices in their body frames at unit scale, xyz; from prm.geom_planes the cell faces'
// planes (outward normal xyz, offset w at unit scale), in the faces' order.
@group(0) @binding(8) var<storage, read> geom_verts: array<vec4<f32>>;
// The broad phase's hashed grid, rebuilt every step: counts[M] | cursor[M] | starts[M + 1] |
// bucket of each body [n] | bodies sorted by bucket [n].
@group(0) @binding(9) var<storage, read_write> grid: array<atomic<u32>>;
// Cell-contact records per body (MAX_PAIRS slots of SLOT vec4, filled from the first), each
// pair held by its smaller index: [0] xyz the tangential spring, w the partner's index + 1 (as
// bits; 0 = free); [1] xyz the force on the partner, w the overlap volume; [2] xyz the
// partner's torque about its centroid.
@group(0) @binding(10) var<storage, read_write> hist: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> machine: Machine;

const SLOT: u32 = 3u;
const MAX_POLY: u32 = 40u;

// The part of a body's displacement since upload below a POS_QUANTUM, m (kept in three
// otherwise unused scalars).
fn fine_moved(b: Body) -> vec3<f32> {
    return vec3<f32>(b.dpos.w, b.w.w, b.qacc.w);
}

// A body's displacement since upload (its whole quanta and the rest), m.
fn moved(b: Body) -> vec3<f32> {
    return b.dpos.xyz + fine_moved(b);
}

fn qrot(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let u = q.xyz;
    let t = 2.0 * cross(u, v);
    return v + q.w * t + cross(u, t);
}

fn qinv_rot(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    return qrot(vec4<f32>(-q.xyz, q.w), v);
}

fn qmul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

// Product of two near-identity quaternions given by their vector parts (scalar parts from
// the unit norm): the vector part of the result, every term small, so no digits are lost.
fn small_mul(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    let wa = sqrt(max(1.0 - dot(a, a), 0.0));
    let wb = sqrt(max(1.0 - dot(b, b), 0.0));
    return wa * b + wb * a + cross(a, b);
}

// (R(v) − I) x for the near-identity rotation with vector part v, without cancellation.
fn rot_minus_id(v: vec3<f32>, x: vec3<f32>) -> vec3<f32> {
    let w = sqrt(max(1.0 - dot(v, v), 0.0));
    let t = 2.0 * cross(v, x);
    return w * t + cross(v, t);
}

// The change of the vector part v of a unit quaternion with positive scalar part when it is
// multiplied by the near-identity rotation with vector part t (scalar part taken positive):
// (v, w)(t, w_t) has vector part v + [w t + v × t + (w_t − 1) v], and the bracket is formed
// without the 1 − |t|²/2 that f32 rounds to 1 (w_t − 1 = −|t|²/(1 + w_t)).
fn turned_by(v: vec3<f32>, t: vec3<f32>) -> vec3<f32> {
    let w = sqrt(max(1.0 - dot(v, v), 0.0));
    let tt = dot(t, t);
    let wt_minus_1 = -tt / (1.0 + sqrt(max(1.0 - tt, 0.0)));
    return w * t + cross(v, t) + wt_minus_1 * v;
}

fn axis(k: u32) -> vec3<f32> {
    var e = vec3<f32>(0.0, 0.0, 0.0);
    e[k] = 1.0;
    return e;
}

// v += (h/m) F; π += h τ_body.
fn half_kick(b: ptr<function, Body>, h: f32) {
    let inv_m = (*b).vel.w;
    if (inv_m == 0.0) {
        return;
    }
    (*b).vel = vec4<f32>((*b).vel.xyz + (*b).force.xyz * (h * inv_m), inv_m);
    let q = (*b).q;
    let inertia = (*b).inertia.xyz;
    var pi = qinv_rot(q, (*b).w.xyz) * inertia;
    pi += qinv_rot(q, (*b).torque.xyz) * h;
    (*b).w = vec4<f32>(qrot(q, pi / inertia), (*b).w.w);
}

// Whether this invocation's loops can still iterate: a loop of two iterations, whose count the
// compiler cannot know (it is `prm.n_bodies`, capped), run to its end. Some drivers end every
// loop of an invocation once all of its loops together have iterated a fixed number of times
// (llvmpipe, lavapipe's compiler: 65,535 iterations an invocation, shared by all its loops),
// with no error: a cell with many candidates then leaves the rest of them, and a clip its
// last faces, undone. Called after an invocation's loops, this loop stops short only if the
// budget is spent, and then guard[1] says so (GUARD_LOOPS_CUT), so whatever was cut is known.
fn flag_if_loops_cut() {
    let want = min(prm.n_bodies, 2u);
    var done = 0u;
    loop {
        done++;
        if (done >= want) {
            break;
        }
    }
    if (done < want) {
        atomicOr(&guard[1], GUARD_LOOPS_CUT);
    }
}
