// The engine step on the device for bonded rocks (compiled after laws.wgsl), in f32:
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
// guard[0]: 1 + index of the first body found non-finite (0: all finite); guard[1]: contact
// slots overflowed; guard[2]: a body the discharge pass may remove (see Params.watch).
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

const MAX_PAIRS: u32 = 12u;
const SLOT: u32 = 3u;
const MAX_CANDIDATES: u32 = 48u;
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

@compute @workgroup_size(64)
fn kick_drift(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies) {
        return;
    }
    var b = bodies[k];
    if (b.vel.w == 0.0) {
        return;
    }
    let dt = prm.gravity.w;
    half_kick(&b, 0.5 * dt);
    // The change since upload in two parts: dpos holds whole multiples of POS_QUANTUM (exact
    // in f32 up to 2²⁴ quanta, 1 km), fine_moved the rest (below a quantum, so f32 keeps it to
    // ~1e-12 m). A single f32 sum growing to millimetres while a step adds micrometres
    // would drop ~1e-10 m a step, which adds up to strain between bonded cells when the host
    // reads the positions back. Each move of whole quanta is exact, so no compiler
    // rewriting can lose it (a compensated sum's correction term can be folded away).
    let fine = fine_moved(b) + b.vel.xyz * dt;
    let whole = round(fine / POS_QUANTUM) * POS_QUANTUM;
    let rest = fine - whole;
    b.dpos = vec4<f32>(b.dpos.xyz + whole, rest.x);
    var q = b.q;
    let inertia = b.inertia.xyz;
    var pi = qinv_rot(q, b.w.xyz) * inertia;
    // Sequence 1, 2, 3, 2, 1 with half, half, full, half, half steps.
    let seq_axis = array<u32, 5>(0u, 1u, 2u, 1u, 0u);
    let seq_frac = array<f32, 5>(0.5, 0.5, 1.0, 0.5, 0.5);
    // The step's rotation by its vector part (scalar part positive: under a half turn a step),
    // for the faces and for the orientation alike.
    var inc = vec3<f32>(0.0);
    for (var s = 0; s < 5; s++) {
        let a = seq_axis[s];
        let theta = seq_frac[s] * dt * pi[a] / inertia[a];
        if (theta == 0.0) {
            continue;
        }
        let r = vec4<f32>(axis(a) * sin(0.5 * theta), cos(0.5 * theta));
        pi = qinv_rot(r, pi);
        inc = small_mul(inc, r.xyz);
    }
    b.dq = vec4<f32>(inc, 0.0);
    // The orientation is q0 times the rotation since q0, accumulated from the steps' small
    // increments: multiplying an O(1) quaternion by each step's ~1e-6 rad turn in f32 would
    // lose a tenth of every turn to rounding (a drift of ~1e-7 rad a step, which the host
    // would read back as strain between bonded cells). The rotation since q0 is kept by its
    // vector part, as the displacement is: whole ROT_QUANTUMs (each move exact) plus a rest
    // below one, to which each step's change is added. (A single f32 sum growing to 1e-2
    // while a step adds 1e-5 rounds the same way step after step: 2.6e-7 rad after 1000
    // steps at 55 rad/s, growing as the square of the steps.) Past about a quarter turn the
    // rotation is folded into q0.
    let fine_q = b.qfine.xyz + turned_by(b.qacc.xyz + b.qfine.xyz, inc);
    let whole_q = round(fine_q / ROT_QUANTUM) * ROT_QUANTUM;
    var coarse = b.qacc.xyz + whole_q;
    var rest_q = fine_q - whole_q;
    let v = coarse + rest_q;
    var acc = vec4<f32>(v, sqrt(max(1.0 - dot(v, v), 0.0)));
    if (acc.w < 0.7) {
        b.q0 = normalize(qmul(b.q0, acc));
        acc = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        coarse = vec3<f32>(0.0);
        rest_q = vec3<f32>(0.0);
    }
    b.qacc = vec4<f32>(coarse, rest.z);
    b.qfine = vec4<f32>(rest_q, 0.0);
    q = normalize(qmul(b.q0, acc));
    b.q = q;
    b.w = vec4<f32>(qrot(q, pi / inertia), rest.y);
    bodies[k] = b;
}

struct Acc {
    f_i: vec3<f32>,
    t_i: vec3<f32>,
    t_j: vec3<f32>,
    energy: f32,
    dissipated: f32,
    broke: u32,
    closed: bool,
    torn: bool,
}

fn apply(acc: ptr<function, Acc>, area: f32, damping: f32, arm_i: vec3<f32>, arm_j: vec3<f32>,
         traction: vec3<f32>, energy: f32, dissipated: f32, broken: bool,
         bi: Body, bj: Body) {
    var force = traction * area;
    if (damping > 0.0 && !broken) {
        let v_rel = (bj.vel.xyz + cross(bj.w.xyz, arm_j)) - (bi.vel.xyz + cross(bi.w.xyz, arm_i));
        force += v_rel * damping;
    }
    (*acc).f_i += force;
    (*acc).t_i += cross(arm_i, force);
    (*acc).t_j -= cross(arm_j, force);
    (*acc).energy += energy * area;
    (*acc).dissipated += dissipated * area;
}

@compute @workgroup_size(64)
fn faces_stage(@builtin(global_invocation_id) id: vec3<u32>) {
    let f = id.x;
    if (f >= prm.n_faces) {
        return;
    }
    let face = faces[f];
    var d = dyn[f];
    let bi = bodies[face.i];
    let bj = bodies[face.j];
    let dt = prm.gravity.w;
    // Relative rotation: δ ← dq_iᵀ δ (Q₀ dq_j Q₀ᵀ).
    let ej = qrot(face.qref, bj.dq.xyz);
    let rel = small_mul(-bi.dq.xyz, small_mul(d.rel.xyz, ej));
    d.rel = rel;
    // Separation in i's frame: x_j − x_i gains (v_j − v_i) dt in the world; written in i's
    // new frame, dx_b ← ΔRᵀ (dx_b + R_i(t)ᵀ (v_j − v_i) dt), R_i(t)ᵀ = ΔR R_i(t+dt)ᵀ.
    let u = qrot(vec4<f32>(bi.dq.xyz, sqrt(max(1.0 - dot(bi.dq.xyz, bi.dq.xyz), 0.0))),
                 qinv_rot(bi.q, (bj.vel.xyz - bi.vel.xyz) * dt));
    let full = face.dxb0.xyz + d.delta.xyz + u;
    let delta = d.delta.xyz + u + rot_minus_id(-bi.dq.xyz, full);
    d.delta = delta;
    let dx_world = qrot(bi.q, face.dxb0.xyz + delta);
    var acc: Acc;
    acc.f_i = vec3<f32>(0.0);
    acc.t_i = vec3<f32>(0.0);
    acc.t_j = vec3<f32>(0.0);
    acc.energy = 0.0;
    acc.dissipated = 0.0;
    acc.broke = 0u;
    acc.closed = false;
    acc.torn = false;
    if ((d.contact & FACE_CONTACT) == 0u) {
        let ni = qrot(bi.q, face.normal_i.xyz);
        let nj = qrot(bj.q, face.normal_j.xyz);
        let turned = -dot(ni, nj) < 0.5;
        let torn_face = turned || (d.contact & FACE_TORN) != 0u;
        var n = ni;
        if (!turned) {
            n = normalize(ni - nj);
        }
        let l = face.normal_i.w;
        let area = face.normal_j.w;
        let kn = prm.k_n / l;
        let kt = prm.k_t / l;
        let lp = LawParams(prm.g_i, prm.g_ii, prm.viscosity, prm.law, prm.rates.x);
        for (var m = 0u; m < face.node_count; m++) {
            let k = face.node_start + m;
            let nd = nodes[k];
            let a_i = vec3<f32>(nd.anchor_i[0], nd.anchor_i[1], nd.anchor_i[2]);
            let s0 = vec3<f32>(nd.s[0], nd.s[1], nd.s[2]);
            let b = a_i + s0 - face.dxb0.xyz;
            let dv = qrot(bi.q, s0 + delta + rot_minus_id(rel, b));
            let arm_i = qrot(bi.q, a_i);
            let arm_j = arm_i + dv - dx_world;
            let u_n = dot(dv, n);
            let d_t = dv - n * u_n;
            let ut2 = dot(d_t, d_t);
            var st = states[k];
            // Mohr–Coulomb: compression raises the shear strength (the CPU's mohr_coulomb).
            let strength_t = face.strength_t + prm.bond_friction * max(-kn * u_n, 0.0);
            if ((st.flags & LOADED) == 0u && !torn_face) {
                let sp = max(kn * u_n, 0.0) / face.strength_n;
                let tt2 = kt * kt * ut2 / (strength_t * strength_t);
                if (sp * sp + tt2 < 1.0) {
                    let sigma = kn * u_n;
                    apply(&acc, area, face.damping, arm_i, arm_j, n * sigma + d_t * kt,
                          0.5 * (sigma * u_n + kt * ut2), 0.0, false, bi, bj);
                    continue;
                }
            }
            st.flags |= LOADED;
            let u_t = sqrt(ut2);
            let inp = Input(u_n, u_t, kn, kt, face.strength_n, strength_t, dt, 0.0);
            let was_broken = (st.flags & BROKEN) != 0u;
            let before = st.dissipated;
            let torn = torn_face || max(u_n, u_t) > face.slide_limit;
            var r = Out(0.0, 0.0, 0.0);
            if (!was_broken) {
                r = respond(lp, inp, &st);
            }
            var t = n * r.sigma;
            if (u_t > 0.0) {
                t += d_t * (r.tau / u_t);
            }
            var energy = r.energy;
            var dissipated = st.dissipated - before;
            if (torn && (st.flags & BROKEN) == 0u) {
                st.flags |= BROKEN;
                st.damage = 1.0;
                dissipated += energy;
                st.dissipated += energy;
                energy = 0.0;
                t = vec3<f32>(0.0);
            }
            if ((st.flags & BROKEN) != 0u) {
                if (!was_broken) {
                    // The closure's slip anchor starts at the tangential opening (body i frame).
                    let s0 = qinv_rot(bi.q, d_t);
                    st.a0 = s0.x;
                    st.a1 = s0.y;
                    st.a2 = s0.z;
                    acc.broke += 1u;
                }
                if (torn) {
                    acc.torn = true;
                    t = vec3<f32>(0.0);
                    energy = 0.0;
                } else if (u_n >= 0.0) {
                    // Open crack: nothing carried; the faces meet again where they are.
                    let s0 = qinv_rot(bi.q, d_t);
                    st.a0 = s0.x;
                    st.a1 = s0.y;
                    st.a2 = s0.z;
                    t = vec3<f32>(0.0);
                    energy = 0.0;
                } else {
                    // Closed crack: compression and Coulomb friction on a sliding anchor.
                    let s = qrot(bi.q, vec3<f32>(st.a0, st.a1, st.a2));
                    var e = d_t - s;
                    let sigma = kn * u_n;
                    let limit = prm.friction * abs(sigma);
                    var slid = 0.0;
                    let en = length(e);
                    if (kt * en > limit) {
                        var scale = 0.0;
                        if (en > 0.0) {
                            scale = limit / (kt * en);
                        }
                        let trial = e;
                        e *= scale;
                        // Friction's work τ·Δs on the step's slip (the CPU's closure::respond).
                        slid = kt * dot(e, trial - e);
                        let s1 = qinv_rot(bi.q, d_t - e);
                        st.a0 = s1.x;
                        st.a1 = s1.y;
                        st.a2 = s1.z;
                    }
                    t = n * sigma + e * kt;
                    energy = 0.5 * kn * u_n * u_n + 0.5 * kt * dot(e, e);
                    dissipated += slid;
                    acc.closed = true;
                }
            }
            states[k] = st;
            apply(&acc, area, face.damping, arm_i, arm_j, t, energy, dissipated,
                  (st.flags & BROKEN) != 0u, bi, bj);
        }
    }
    d.f_i = vec4<f32>(acc.f_i, acc.energy);
    d.t_i = vec4<f32>(acc.t_i, acc.dissipated);
    d.t_j = vec4<f32>(acc.t_j, 0.0);
    if (acc.broke > 0u) {
        d.intact = d.intact - min(acc.broke, d.intact);
    }
    if (acc.torn) {
        d.contact |= FACE_TORN;
    }
    // Contact takes over once nothing holds the crack shut, or as soon as a node is torn.
    if (d.intact == 0u && (d.contact & FACE_CONTACT) == 0u && (!acc.closed || acc.torn)) {
        d.contact |= FACE_CONTACT;
    }
    dyn[f] = d;
}

// The part of the cell inside the wall's solid {n·(x − p) < 0}: volume, centroid (relative to
// p) and cut area, by clipping each face polygon (Sutherland–Hodgman) and summing the
// tetrahedra from a point on the plane (the cap lies in the plane and adds no volume; its
// area is minus the sum of the clipped faces' area vectors, along n). Coordinates are relative
// to p, so the clip keeps f32's precision at the cell's size near the wall.
struct Overlap {
    volume: f32,
    centroid: vec3<f32>,
    area: f32,
}

fn clip_overlap(b: Body, center: vec3<f32>, n: vec3<f32>) -> Overlap {
    var o: Overlap;
    o.volume = 0.0;
    o.centroid = vec3<f32>(0.0);
    o.area = 0.0;
    let shape = u32(b.contact.w);
    let vstart = geom_u32[4u * shape];
    let fstart = geom_u32[4u * shape + 2u];
    let fcount = geom_u32[4u * shape + 3u];
    let scale = b.pos.w;
    // Apex of the tetrahedra: on the plane (the cut's own face then adds nothing), at the
    // projection of the mean of the vertices below it, which lie in the overlap (the centre's
    // projection, up to a cell's size away from a grazing contact, left the volume as the
    // difference of terms ~size/depth times larger, ~50% off at 0.2 µm deep in f32).
    var below = vec3<f32>(0.0);
    var n_below = 0.0;
    let nv = geom_u32[4u * shape + 1u];
    for (var k = 0u; k < nv; k++) {
        let x = center + qrot(b.q, geom_verts[vstart + k].xyz * scale);
        if (dot(n, x) < 0.0) {
            below += x;
            n_below += 1.0;
        }
    }
    if (n_below == 0.0) {
        return o;
    }
    let mean = below / n_below;
    let apex = mean - n * dot(n, mean);
    var area_sum = vec3<f32>(0.0);
    var moment = vec3<f32>(0.0);
    var vol = 0.0;
    // The box of the clipped faces' vertices, which holds the overlap.
    var lo = vec3<f32>(1e30);
    var hi = vec3<f32>(-1e30);
    for (var f = 0u; f < fcount; f++) {
        let fi = prm.geom_faces + 2u * (fstart + f);
        let istart = prm.geom_index + geom_u32[fi];
        let icount = geom_u32[fi + 1u];
        var count = 0u;
        var root = vec3<f32>(0.0);
        var prev = vec3<f32>(0.0);
        let first = center + qrot(b.q, geom_verts[vstart + geom_u32[istart]].xyz * scale);
        var a = first;
        var sa = dot(n, a);
        for (var k = 0u; k < icount; k++) {
            var c = first;
            if (k + 1u < icount) {
                c = center + qrot(b.q, geom_verts[vstart + geom_u32[istart + k + 1u]].xyz * scale);
            }
            let sc = dot(n, c);
            for (var emit_k = 0u; emit_k < 2u; emit_k++) {
                var x = vec3<f32>(0.0);
                var emit = false;
                if (emit_k == 0u && sa < 0.0) {
                    x = a;
                    emit = true;
                }
                if (emit_k == 1u && (sa < 0.0) != (sc < 0.0)) {
                    x = a + (c - a) * (sa / (sa - sc));
                    emit = true;
                }
                if (emit) {
                    lo = min(lo, x);
                    hi = max(hi, x);
                    if (count == 0u) {
                        root = x;
                    } else if (count >= 2u) {
                        let t = dot(root - apex, cross(prev - apex, x - apex)) / 6.0;
                        vol += t;
                        moment += t * (apex + root + prev + x) * 0.25;
                        area_sum += 0.5 * cross(prev - root, x - root);
                    }
                    prev = x;
                    count++;
                }
            }
            a = c;
            sa = sc;
        }
    }
    if (vol > 0.0) {
        o.volume = vol;
        // Kept in the box: for an overlap near f32's resolution of the cell's coordinates (a
        // cell resting on or grazing the wall) the moment over the volume is a ratio of
        // rounding errors, and a point far off turned the contact's force into a huge torque
        // (a spinning cell grazing the mantle gained hundreds of joules in one step).
        o.centroid = clamp(moment / vol, lo, hi);
        o.area = length(area_sum);
    }
    return o;
}

// The contact law of src/dem/contact/law.rs: a volumetric normal spring k_v V with a dashpot
// (clamped at zero: no attraction) and Coulomb friction on a tangential spring `ft` carried
// from the last step (turned into the present tangent plane). Returns the force on the
// second partner (for a wall: on the body) and updates `ft`.
fn contact_law(n: vec3<f32>, volume: f32, area: f32, v_rel: vec3<f32>, k_v: f32, k_t: f32,
               m_eff: f32, ft: ptr<function, vec3<f32>>) -> vec3<f32> {
    // (The elastic energy it stores is contact_energy's.)
    let dt = prm.gravity.w;
    let k_n = k_v * max(area, 1e-30);
    let f_el = k_v * volume;
    let c_n = 2.0 * prm.zeta * sqrt(m_eff * k_n);
    let vn = dot(v_rel, n);
    let f_n = max(f_el - c_n * vn, 0.0);
    let vt = v_rel - n * vn;
    let old = *ft;
    var fs = old - n * dot(old, n);
    let fsn = length(fs);
    if (fsn > 0.0) {
        fs *= length(old) / fsn;
    }
    fs -= vt * (k_t * dt);
    let c_t = 2.0 * prm.zeta * sqrt(m_eff * k_t);
    let trial = fs - vt * c_t;
    let limit = prm.friction * f_n;
    var total_t = trial;
    let tn = length(trial);
    if (tn > limit) {
        fs = select(vec3<f32>(0.0), trial * (limit / tn), tn > 0.0);
        total_t = fs;
    }
    *ft = fs;
    return n * f_n + total_t;
}

// Elastic energy of a contact (J): the normal spring's k_v V times the length `lever` (half
// the overlap's volume over its area for two cells, the depth of its centroid for a wall, as
// src/dem/contact/narrow.rs) plus the tangential spring's |f_t|²/(2 k_t).
fn contact_energy(k_v: f32, volume: f32, lever: f32, k_t: f32, ft: vec3<f32>) -> f32 {
    return k_v * volume * lever + dot(ft, ft) / (2.0 * k_t);
}

// The profile's nearest point to (r, z) and its normal into the domain, as
// src/geom/profile.rs: rounded ends, open past them, mean normals at interior vertices.
struct Near {
    point: vec2<f32>,
    normal: vec2<f32>,
}

fn seg_normal(start: u32, k: u32, sign: f32) -> vec2<f32> {
    let a = geom_verts[start + k].xy;
    let b = geom_verts[start + k + 1u].xy;
    let t = normalize(b - a);
    return sign * vec2<f32>(t.y, -t.x);
}

fn profile_nearest(start: u32, count: u32, sign: f32, x: vec2<f32>) -> Near {
    let n = count - 1u;
    var best = 1e30;
    var bk = 0u;
    var bt = 0.0;
    var bc = vec2<f32>(0.0);
    for (var k = 0u; k < n; k++) {
        let a = geom_verts[start + k].xy;
        let b = geom_verts[start + k + 1u].xy;
        let tv = b - a;
        let t = clamp(dot(x - a, tv) / dot(tv, tv), 0.0, 1.0);
        let c = a + t * tv;
        let d2 = dot(x - c, x - c);
        if (d2 < best) {
            best = d2;
            bk = k;
            bt = t;
            bc = c;
        }
    }
    let seg = seg_normal(start, bk, sign);
    var sn = seg;
    if (bt == 0.0 && bk > 0u) {
        sn = normalize(seg + seg_normal(start, bk - 1u, sign));
    } else if (bt == 1.0 && bk + 1u < n) {
        sn = normalize(seg + seg_normal(start, bk + 1u, sign));
    }
    let q = x - bc;
    let d = sqrt(best);
    let past_end = (bk == 0u && bt == 0.0) || (bk + 1u == n && bt == 1.0);
    let inside = dot(q, sn) < 0.0 && !past_end;
    var normal = seg;
    if (d > 1e-7 * (1.0 + abs(bc.x) + abs(bc.y))) {
        normal = select(1.0, -1.0, inside) * q / d;
    }
    return Near(bc, normal);
}

// Angular velocity of a wall (world), rad/s: φ̇ e_z + (ψ̇ − φ̇) a for a gyrating one, with a
// its axis; zero otherwise.
fn wall_omega(wall: Wall) -> vec3<f32> {
    if (wall.vel.w < 0.5) {
        return vec3<f32>(0.0);
    }
    let a = qrot(wall.q, vec3<f32>(0.0, 0.0, 1.0));
    return vec3<f32>(0.0, 0.0, wall.gyr.z) + a * (wall.gyr.w - wall.gyr.z);
}

// Body b against wall w: the force and torque on the body are added, and what the body does
// to the wall (force, torque about its origin, power, overlap) goes to b.wf[w] and b.wt[w]
// for walls_sum.
fn wall_contact(b: ptr<function, Body>, w: u32, force: ptr<function, vec3<f32>>,
                torque: ptr<function, vec3<f32>>, energy: ptr<function, f32>) {
    let wall = machine.walls[w];
    (*b).wf[w] = vec4<f32>(0.0);
    (*b).wt[w] = vec4<f32>(0.0);
    var n = wall.normal.xyz;
    // The centroid relative to the wall's origin (a plane's: its point), from the references
    // and the changes; for a wall of revolution, then relative to the tangent plane at the
    // profile's point nearest the centroid.
    let rel_o = (((*b).pos.xyz - wall.point.xyz) + moved(*b)) - wall.shift.xyz;
    var center = rel_o;
    if (wall.point.w > 0.5) {
        let local = qinv_rot(wall.q, center);
        let r = length(local.xy);
        var e_r = vec3<f32>(1.0, 0.0, 0.0);
        if (r > 0.0) {
            e_r = vec3<f32>(local.x / r, local.y / r, 0.0);
        }
        let near = profile_nearest(u32(wall.normal.x), u32(wall.normal.y), wall.normal.z,
                                   vec2<f32>(r, local.z));
        let p = qrot(wall.q, e_r * near.point.x + vec3<f32>(0.0, 0.0, near.point.y));
        n = qrot(wall.q, e_r * near.normal.x + vec3<f32>(0.0, 0.0, near.normal.y));
        center = center - p;
    }
    let radius = (*b).contact.z;
    if (dot(n, center) > radius) {
        (*b).ft[w] = vec4<f32>(0.0);
        return;
    }
    let g = clip_overlap(*b, center, n);
    if (g.volume <= 0.0) {
        (*b).ft[w] = vec4<f32>(0.0);
        return;
    }
    let k_v = prm.contact_kn / (*b).contact.x;
    let r_ref = (*b).contact.y;
    let k_t = tangential_stiffness(k_v, r_ref);
    let m_eff = (*b).inertia.w;
    let arm = g.centroid - center;
    // The contact point relative to the wall's origin, and the wall's material velocity there.
    let at = rel_o + arm;
    let v_wall = wall.vel.xyz + cross(wall_omega(wall), at);
    let v_rel = (*b).vel.xyz + cross((*b).w.xyz, arm) - v_wall;
    var ft = (*b).ft[w].xyz;
    let f = contact_law(n, g.volume, g.area, v_rel, k_v, k_t, m_eff, &ft);
    (*b).ft[w] = vec4<f32>(ft, dot(f, n));
    (*b).wf[w] = vec4<f32>(-f, dot(f, v_wall));
    (*b).wt[w] = vec4<f32>(-cross(at, f), g.volume);
    *energy += contact_energy(k_v, g.volume, max(-dot(n, g.centroid), 0.0), k_t, ft);
    *force += f;
    *torque += cross(arm, f);
}

// First of each step (one invocation): the hydraulics set the carried wall's velocity from the
// last evaluation's force, then every wall moves over the step (the CPU's Crusher::step, then
// Wall::advance).
@compute @workgroup_size(1)
fn walls_stage() {
    let dt = prm.gravity.w;
    let hw = machine.hyd.wall;
    if (hw < min(prm.n_walls, MAX_WALLS)) {
        let hy = machine.hyd;
        let pressure = (hy.weight - machine.walls[hw].force.z) / hy.piston_area;
        let h = hy.h0 + machine.walls[hw].shift.z;
        let relieving = pressure > hy.relief_pressure && h > -hy.travel;
        var v = clamp((hy.h_target - h) / dt, -hy.setting_rate, hy.setting_rate);
        if (relieving) {
            v = -hy.relief_rate;
        }
        machine.walls[hw].vel = vec4<f32>(0.0, 0.0, v, machine.walls[hw].vel.w);
        machine.hyd.relieving = select(0u, 1u, relieving);
    }
    for (var w = 0u; w < min(prm.n_walls, MAX_WALLS); w++) {
        var wall = machine.walls[w];
        wall.shift = vec4<f32>(wall.shift.xyz + wall.vel.xyz * dt, wall.shift.w + wall.gyr.z * dt);
        if (wall.vel.w > 0.5) {
            let phi = wall.gyr.x + wall.shift.w;
            let theta = wall.gyr.y;
            wall.q = qmul(vec4<f32>(0.0, 0.0, sin(0.5 * phi), cos(0.5 * phi)),
                          vec4<f32>(0.0, sin(0.5 * theta), 0.0, cos(0.5 * theta)));
        }
        machine.walls[w] = wall;
    }
}

var<workgroup> sum_f: array<vec4<f32>, 256>;
var<workgroup> sum_t: array<vec4<f32>, 256>;

// Sum `sum_f` and `sum_t` over the workgroup into element 0 (a tree: fixed order).
fn tree_sum(lid: u32) {
    workgroupBarrier();
    for (var half = 128u; half > 0u; half >>= 1u) {
        if (lid < half) {
            sum_f[lid] += sum_f[lid + half];
            sum_t[lid] += sum_t[lid + half];
        }
        workgroupBarrier();
    }
}

// Last of each step (one workgroup): each wall's force, torque and power, and the bodies'
// energy, summed over the bodies in a fixed order (strided partial sums, then a tree), so a
// run repeats itself; then free spin and the step's record.
@compute @workgroup_size(256)
fn walls_sum(@builtin(local_invocation_id) lid: vec3<u32>) {
    let nw = min(prm.n_walls, MAX_WALLS);
    var power = 0.0;
    for (var w = 0u; w < nw; w++) {
        var f = vec4<f32>(0.0);
        var t = vec4<f32>(0.0);
        // t.w: the normal force (the bodies' overlap in wt.w is not summed).
        for (var k = lid.x; k < prm.n_bodies; k += 256u) {
            f += bodies[k].wf[w];
            t += vec4<f32>(bodies[k].wt[w].xyz, bodies[k].ft[w].w);
        }
        sum_f[lid.x] = f;
        sum_t[lid.x] = t;
        tree_sum(lid.x);
        if (lid.x == 0u) {
            machine.walls[w].force = sum_f[0];
            machine.walls[w].torque = sum_t[0];
        }
        power += sum_f[0].w;
        workgroupBarrier();
    }
    var e = vec4<f32>(0.0);
    for (var k = lid.x; k < prm.n_bodies; k += 256u) {
        e += vec4<f32>(bodies[k].torque.w, bodies[k].dq.w, 0.0, 0.0);
    }
    sum_f[lid.x] = e;
    sum_t[lid.x] = vec4<f32>(0.0);
    tree_sum(lid.x);
    if (lid.x != 0u) {
        return;
    }
    let dt = prm.gravity.w;
    let hw = machine.hyd.wall;
    let hy = machine.hyd;
    var wall = Wall();
    var tau = 0.0;
    if (hw < nw) {
        wall = machine.walls[hw];
        // The rocks' torque about the wall's axis.
        tau = dot(wall.torque.xyz, qrot(wall.q, vec3<f32>(0.0, 0.0, 1.0)));
        if (hy.free_spin == 1u) {
            // Against bearing friction, which stops the spin but never reverses it
            // (Crusher::update_free_spin).
            let s = wall.gyr.w;
            var next = 0.0;
            if (!(s == 0.0 && abs(tau) <= hy.spin_friction)) {
                var dir = sign(tau);
                if (s != 0.0) {
                    dir = sign(s);
                }
                next = s + dt * (tau - hy.spin_friction * dir) / hy.spin_inertia;
                if (s != 0.0 && sign(next) != sign(s)) {
                    next = 0.0;
                }
            }
            machine.walls[hw].gyr.w = next;
            wall.gyr.w = next;
        }
    }
    // The record is a ring of the last steps (host reads it before it wraps).
    let k = hy.steps;
    let cap = arrayLength(&machine.record) / 3u;
    let at = 3u * (k % cap);
    machine.record[at] = vec4<f32>(wall.force.w, wall.force.z, wall.shift.w, hy.h0 + wall.shift.z);
    machine.record[at + 1u] = vec4<f32>(f32(hy.relieving), wall.gyr.w, sum_f[0].x, power);
    machine.record[at + 2u] = vec4<f32>(sum_f[0].y, tau, wall.torque.w, 0.0);
    machine.hyd.steps = k + 1u;
}

fn tangential_stiffness(k_v: f32, r_ref: f32) -> f32 {
    let nu = prm.poisson;
    return 2.0 * (1.0 - nu) / (2.0 - nu) * k_v * 3.14159265 * r_ref * r_ref;
}

// ---- broad phase: hashed grid by counting sort -------------------------------------------

fn bucket_of(x: vec3<f32>) -> u32 {
    let c = vec3<i32>(floor(x / prm.grid_cell));
    let h = (u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u);
    return h & prm.grid_mask;
}

fn m_buckets() -> u32 {
    return prm.grid_mask + 1u;
}

// Position for the grid: the reference plus the change (f32 is ample for binning).
fn grid_pos(b: Body) -> vec3<f32> {
    return b.pos.xyz + moved(b);
}

@compute @workgroup_size(64)
fn grid_clear(@builtin(global_invocation_id) id: vec3<u32>) {
    let m = m_buckets();
    if (id.x < m) {
        atomicStore(&grid[id.x], 0u);
        atomicStore(&grid[m + id.x], 0u);
    }
}

@compute @workgroup_size(64)
fn grid_count(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies) {
        return;
    }
    let m = m_buckets();
    let c = bucket_of(grid_pos(bodies[k]));
    atomicStore(&grid[3u * m + 1u + k], c);
    atomicAdd(&grid[c], 1u);
}

var<workgroup> partial: array<u32, 256>;

// Exclusive scan of the counts into starts (one workgroup: chunks, then the partial sums).
@compute @workgroup_size(256)
fn grid_scan(@builtin(local_invocation_id) lid: vec3<u32>) {
    let m = m_buckets();
    let chunk = (m + 255u) / 256u;
    let lo = lid.x * chunk;
    let hi = min(lo + chunk, m);
    var sum = 0u;
    for (var c = lo; c < hi; c++) {
        sum += atomicLoad(&grid[c]);
    }
    partial[lid.x] = sum;
    workgroupBarrier();
    if (lid.x == 0u) {
        var run = 0u;
        for (var t = 0u; t < 256u; t++) {
            let v = partial[t];
            partial[t] = run;
            run += v;
        }
        atomicStore(&grid[2u * m + m], run);
    }
    workgroupBarrier();
    var run = partial[lid.x];
    for (var c = lo; c < hi; c++) {
        atomicStore(&grid[2u * m + c], run);
        atomicStore(&grid[m + c], run);
        run += atomicLoad(&grid[c]);
    }
}

@compute @workgroup_size(64)
fn grid_scatter(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies) {
        return;
    }
    let m = m_buckets();
    let c = atomicLoad(&grid[3u * m + 1u + k]);
    let slot = atomicAdd(&grid[m + c], 1u);
    atomicStore(&grid[3u * m + 1u + prm.n_bodies + slot], k);
}

// ---- narrow phase: overlap of two convex cells --------------------------------------------

struct PairOverlap {
    volume: f32,
    centroid: vec3<f32>,
    lo: vec3<f32>,        // the box of the clipped faces' vertices, which holds the overlap
    hi: vec3<f32>,
    s_a: vec3<f32>,       // area vector of the overlap's faces on a's boundary (a → b)
}

struct Cell {
    center: vec3<f32>,    // relative to the pair's origin
    q: vec4<f32>,
    scale: f32,
    shape: u32,
}

fn cell_vertex(c: Cell, v: u32) -> vec3<f32> {
    return c.center + qrot(c.q, geom_verts[v].xyz * c.scale);
}

// Clip every face of `a` by every face plane of `b`, adding the tetrahedra (apex `apex`) of
// what is left to `acc`, and the area vectors to s_a when `is_a`.
fn clip_faces(a: Cell, b: Cell, apex: vec3<f32>, is_a: bool, acc: ptr<function, PairOverlap>) {
    let va = geom_u32[4u * a.shape];
    let fa = geom_u32[4u * a.shape + 2u];
    let nfa = geom_u32[4u * a.shape + 3u];
    let fb = geom_u32[4u * b.shape + 2u];
    let nfb = geom_u32[4u * b.shape + 3u];
    var poly: array<vec3<f32>, 40>;
    var next: array<vec3<f32>, 40>;
    for (var f = 0u; f < nfa; f++) {
        let fi = prm.geom_faces + 2u * (fa + f);
        let istart = prm.geom_index + geom_u32[fi];
        var n = min(geom_u32[fi + 1u], MAX_POLY);
        for (var k = 0u; k < n; k++) {
            poly[k] = cell_vertex(a, va + geom_u32[istart + k]);
        }
        for (var p = 0u; p < nfb && n > 0u; p++) {
            let pl = geom_verts[prm.geom_planes + fb + p];
            let normal = qrot(b.q, pl.xyz);
            let offset = dot(normal, b.center) + pl.w * b.scale;
            var m = 0u;
            for (var k = 0u; k < n; k++) {
                let x = poly[k];
                let y = poly[(k + 1u) % n];
                let sx = dot(normal, x) - offset;
                let sy = dot(normal, y) - offset;
                if (sx <= 0.0 && m < MAX_POLY) {
                    next[m] = x;
                    m++;
                }
                if ((sx <= 0.0) != (sy <= 0.0) && m < MAX_POLY) {
                    next[m] = x + (y - x) * (sx / (sx - sy));
                    m++;
                }
            }
            for (var k = 0u; k < m; k++) {
                poly[k] = next[k];
            }
            n = m;
        }
        if (n < 3u) {
            continue;
        }
        for (var k = 0u; k < n; k++) {
            (*acc).lo = min((*acc).lo, poly[k]);
            (*acc).hi = max((*acc).hi, poly[k]);
        }
        var area = vec3<f32>(0.0);
        for (var k = 1u; k + 1u < n; k++) {
            let t = dot(poly[0] - apex, cross(poly[k] - apex, poly[k + 1u] - apex)) / 6.0;
            (*acc).volume += t;
            (*acc).centroid += t * (apex + poly[0] + poly[k] + poly[k + 1u]) * 0.25;
            area += 0.5 * cross(poly[k] - poly[0], poly[k + 1u] - poly[0]);
        }
        if (is_a) {
            (*acc).s_a += area;
        }
    }
}

// Is there a face plane of `a` with every vertex of `b` on its outer side (within `tol`, so
// that cells that only touch, as Voronoi neighbours along an edge do, count as apart)?
fn separated_by_faces_of(a: Cell, b: Cell, tol: f32) -> bool {
    let fa = geom_u32[4u * a.shape + 2u];
    let nfa = geom_u32[4u * a.shape + 3u];
    let vb = geom_u32[4u * b.shape];
    let nvb = geom_u32[4u * b.shape + 1u];
    for (var p = 0u; p < nfa; p++) {
        let pl = geom_verts[prm.geom_planes + fa + p];
        let normal = qrot(a.q, pl.xyz);
        let offset = dot(normal, a.center) + pl.w * a.scale;
        var lowest = 1e30;
        for (var k = 0u; k < nvb; k++) {
            lowest = min(lowest, dot(normal, cell_vertex(b, vb + k)) - offset);
        }
        if (lowest >= -tol) {
            return true;
        }
    }
    return false;
}

struct Support {
    high: f32,           // the highest of a's vertices along the direction, m
    inside: vec3<f32>,   // the sum of a's vertices inside every face plane of b, m
    count: f32,          // how many those are
}

// Cell a's support along unit `d` and its vertices inside cell b.
fn support_and_inside(a: Cell, b: Cell, d: vec3<f32>) -> Support {
    let va = geom_u32[4u * a.shape];
    let nva = geom_u32[4u * a.shape + 1u];
    let fb = geom_u32[4u * b.shape + 2u];
    let nfb = geom_u32[4u * b.shape + 3u];
    var s: Support;
    s.high = -1e30;
    s.inside = vec3<f32>(0.0);
    s.count = 0.0;
    for (var k = 0u; k < nva; k++) {
        let x = cell_vertex(a, va + k);
        s.high = max(s.high, dot(d, x));
        // In b's frame at unit scale, where its face planes are stored.
        let xb = qinv_rot(b.q, x - b.center) / b.scale;
        var inside = true;
        for (var p = 0u; p < nfb; p++) {
            let pl = geom_verts[prm.geom_planes + fb + p];
            if (dot(pl.xyz, xb) > pl.w) {
                inside = false;
                break;
            }
        }
        if (inside) {
            s.inside += x;
            s.count += 1.0;
        }
    }
    return s;
}

// Contact of body `a` (the smaller index) with body `bb`, in coordinates relative to a's
// centroid, run once per pair (pairs_stage). Returns the force on b and the contact point
// (relative to a), or zero.
struct PairForce {
    force: vec3<f32>,
    point: vec3<f32>,
    arm_b: vec3<f32>,     // the point relative to b's centroid
    hit: bool,
    ft: vec3<f32>,
    volume: f32,
    elastic: f32,
}

fn body_center_rel(a: Body, b: Body) -> vec3<f32> {
    // Reference positions are subtracted first (exact for nearby cells in f32), then the
    // changes since upload.
    return (b.pos.xyz - a.pos.xyz) + ((b.dpos.xyz - a.dpos.xyz) + (fine_moved(b) - fine_moved(a)));
}

fn pair_force(ia: u32, ib: u32, ft_old: vec3<f32>) -> PairForce {
    var r: PairForce;
    r.force = vec3<f32>(0.0);
    r.point = vec3<f32>(0.0);
    r.arm_b = vec3<f32>(0.0);
    r.hit = false;
    r.ft = vec3<f32>(0.0);
    r.volume = 0.0;
    r.elastic = 0.0;
    let a = bodies[ia];
    let b = bodies[ib];
    let cb = body_center_rel(a, b);
    if (length(cb) > a.contact.z + b.contact.z) {
        return r;
    }
    let ca = Cell(vec3<f32>(0.0), a.q, a.pos.w, u32(a.contact.w));
    let cbc = Cell(cb, b.q, b.pos.w, u32(b.contact.w));
    // Cheap proofs of separation before clipping: a face plane of either cell with the other
    // wholly outside. A touching pair (gap within 1e-6 of the cells' size) has no overlap to
    // speak of: the CPU's clip gives it a volume at rounding level too.
    let tol = 1e-6 * (a.contact.z + b.contact.z);
    if (separated_by_faces_of(ca, cbc, tol) || separated_by_faces_of(cbc, ca, tol)) {
        return r;
    }
    // The tetrahedra's apex: the mean of the cells' vertices inside the other cell, which lies
    // in the overlap (it is convex); where no vertex is inside, the middle of the slab between
    // b's lowest and a's highest vertex along the line of centres (no slab: apart along that
    // line, the CPU's first test). In exact arithmetic any apex gives the same volume; in f32
    // a face of one cell lying (nearly) in the other's plane is clipped with rounding-level
    // signs, on each side independently, and what such a face wrongly adds is its area times
    // the apex's distance from it / 3: from the centres' midpoint a slab of the cell's own
    // size (~1e-9 m³ for 5 mm cells, which threw opened cracks apart), from inside the
    // overlap its thickness.
    let d = cb / max(length(cb), 1e-30);
    let sa = support_and_inside(ca, cbc, d);
    let sb = support_and_inside(cbc, ca, -d);
    let hi_a = sa.high;
    let lo_b = -sb.high;
    if (hi_a < lo_b) {
        return r;
    }
    var apex = d * (0.5 * (hi_a + lo_b));
    if (sa.count + sb.count > 0.0) {
        apex = (sa.inside + sb.inside) / (sa.count + sb.count);
    }
    var o: PairOverlap;
    o.volume = 0.0;
    o.centroid = vec3<f32>(0.0);
    o.s_a = vec3<f32>(0.0);
    o.lo = vec3<f32>(1e30);
    o.hi = vec3<f32>(-1e30);
    clip_faces(ca, cbc, apex, true, &o);
    clip_faces(cbc, ca, apex, false, &o);
    let area = length(o.s_a);
    if (o.volume <= 0.0 || area <= 0.0) {
        return r;
    }
    // The centroid, kept in the overlap's box: for an overlap near f32's resolution of the
    // cells' coordinates (a cell resting or grazing) the first moment over the volume is a
    // ratio of rounding errors, and a point far off would turn the contact's force into a
    // huge torque.
    let p = clamp(o.centroid / o.volume, o.lo, o.hi);
    let n = o.s_a / area;
    // The CPU's contact_params(a, Some(b)).
    let k_v = prm.contact_kn / (a.contact.x + b.contact.x);
    let ra = a.contact.y;
    let rb = b.contact.y;
    let k_t = tangential_stiffness(k_v, 2.0 * ra * rb / (ra + rb));
    let ma = a.inertia.w;
    let mb = b.inertia.w;
    var m_eff = ma * mb / (ma + mb);
    if (a.vel.w == 0.0) {
        m_eff = mb;
    }
    if (b.vel.w == 0.0) {
        m_eff = ma;
    }
    let v_rel = (b.vel.xyz + cross(b.w.xyz, p - cb)) - (a.vel.xyz + cross(a.w.xyz, p));
    var ft = ft_old;
    r.force = contact_law(n, o.volume, area, v_rel, k_v, k_t, m_eff, &ft);
    r.point = p;
    r.arm_b = p - cb;
    r.hit = true;
    r.ft = ft;
    r.volume = o.volume;
    r.elastic = contact_energy(k_v, o.volume, 0.5 * o.volume / area, k_t, ft);
    return r;
}

// Is (k, j) a bonded pair whose face still carries the bond (so no contact between them)?
fn bonded_intact(k: u32, j: u32) -> bool {
    let inc = prm.geom_incidence;
    let base = inc + prm.n_bodies + 1u;
    for (var e = geom_u32[inc + k]; e < geom_u32[inc + k + 1u]; e++) {
        let entry = geom_u32[base + e];
        let face = faces[entry >> 1u];
        let other = select(face.i, face.j, (entry & 1u) == 0u);
        if (other == j) {
            return (dyn[entry >> 1u].contact & FACE_CONTACT) == 0u;
        }
    }
    return false;
}

// The bodies near k (within bounding-sphere reach, from the 27 buckets around it), in
// ascending index so that sums over them have a fixed order: with `upper`, those of larger
// index that no intact bond joins to k (the pairs k computes); otherwise those of smaller
// index (the pairs that hold k's share). `slack` widens the reach. Returns how many.
fn neighbours(k: u32, upper: bool, slack: f32, cand: ptr<function, array<u32, 48>>) -> u32 {
    let me = bodies[k];
    let m = m_buckets();
    var nc = 0u;
    let x = grid_pos(me);
    let c0 = vec3<i32>(floor(x / prm.grid_cell));
    var seen: array<u32, 27>;
    var ns = 0u;
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let c = c0 + vec3<i32>(dx, dy, dz);
                let h = ((u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u)) & prm.grid_mask;
                // Hash collisions can map two neighbour cells to one bucket: visit it once.
                var dup = false;
                for (var t = 0u; t < ns; t++) {
                    if (seen[t] == h) {
                        dup = true;
                    }
                }
                if (dup) {
                    continue;
                }
                seen[ns] = h;
                ns++;
                let s0 = atomicLoad(&grid[2u * m + h]);
                let s1 = atomicLoad(&grid[2u * m + h + 1u]);
                for (var s = s0; s < s1; s++) {
                    let j = atomicLoad(&grid[3u * m + 1u + prm.n_bodies + s]);
                    if ((upper && j <= k) || (!upper && j >= k)) {
                        continue;
                    }
                    let other = bodies[j];
                    if (me.vel.w == 0.0 && other.vel.w == 0.0) {
                        continue;
                    }
                    let rr = slack * (me.contact.z + other.contact.z);
                    let d = body_center_rel(me, other);
                    if (dot(d, d) > rr * rr || (upper && bonded_intact(k, j))) {
                        continue;
                    }
                    if (nc < MAX_CANDIDATES) {
                        // Insert in ascending order.
                        var at = nc;
                        while (at > 0u && (*cand)[at - 1u] > j) {
                            (*cand)[at] = (*cand)[at - 1u];
                            at--;
                        }
                        (*cand)[at] = j;
                        nc++;
                    } else {
                        atomicMax(&guard[1], 1u);
                    }
                }
            }
        }
    }
    return nc;
}

// Every cell pair is computed once, by its smaller index k, with the pair's tangential spring
// in k's slots; k takes its force, torque, overlap and all of the pair's elastic energy at
// once, and leaves the partner's force and torque in the slot for contacts_stage. (Computed
// from both sides, as before, the two results could differ: the compiler may round the same
// expression differently in two places, and a face lying in the other cell's plane is then
// kept on one side and not the other, which broke Newton's third law by a slab of overlap.)
@compute @workgroup_size(64)
fn pairs_stage(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies) {
        return;
    }
    var cand: array<u32, 48>;
    let nc = neighbours(k, true, 1.0, &cand);
    // Old springs, then the touching partners into the slots.
    var old_ft: array<vec4<f32>, 12>;
    for (var t = 0u; t < MAX_PAIRS; t++) {
        old_ft[t] = hist[(k * MAX_PAIRS + t) * SLOT];
    }
    var force = vec3<f32>(0.0);
    var torque = vec3<f32>(0.0);
    var volume = 0.0;
    var energy = 0.0;
    var used = 0u;
    for (var t = 0u; t < nc; t++) {
        let j = cand[t];
        var ft = vec3<f32>(0.0);
        for (var u = 0u; u < MAX_PAIRS; u++) {
            if (bitcast<u32>(old_ft[u].w) == j + 1u) {
                ft = old_ft[u].xyz;
            }
        }
        let pf = pair_force(k, j, ft);
        if (!pf.hit) {
            continue;
        }
        if (used == MAX_PAIRS) {
            atomicMax(&guard[1], 2u);
            continue;
        }
        let s = (k * MAX_PAIRS + used) * SLOT;
        hist[s] = vec4<f32>(pf.ft, bitcast<f32>(j + 1u));
        hist[s + 1u] = vec4<f32>(pf.force, pf.volume);
        hist[s + 2u] = vec4<f32>(cross(pf.arm_b, pf.force), 0.0);
        used++;
        // Force on k (= a) is −F; the point is relative to k's centroid.
        force -= pf.force;
        torque -= cross(pf.point, pf.force);
        volume += pf.volume;
        energy += pf.elastic;
    }
    for (var t = used; t < MAX_PAIRS; t++) {
        hist[(k * MAX_PAIRS + t) * SLOT] = vec4<f32>(0.0);
    }
    // Only these two fields of body k are written here; other invocations read the others.
    bodies[k].cforce = vec4<f32>(force, volume);
    bodies[k].ctorque = vec4<f32>(torque, energy);
}

// Body k's shares of the pairs its smaller-index neighbours computed, added to its own.
@compute @workgroup_size(64)
fn contacts_stage(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies || bodies[k].vel.w == 0.0) {
        return;
    }
    // A pair in contact has its centres within reach; the slack keeps every such pair among
    // the candidates whatever the rounding of the reach test here.
    var cand: array<u32, 48>;
    let nc = neighbours(k, false, 1.01, &cand);
    var f = bodies[k].cforce;
    var torque = bodies[k].ctorque.xyz;
    for (var t = 0u; t < nc; t++) {
        let i = cand[t];
        for (var u = 0u; u < MAX_PAIRS; u++) {
            let s = (i * MAX_PAIRS + u) * SLOT;
            let p = bitcast<u32>(hist[s].w);
            if (p == 0u) {
                break;
            }
            if (p == k + 1u) {
                f += hist[s + 1u];
                torque += hist[s + 2u].xyz;
                break;
            }
        }
    }
    bodies[k].cforce = f;
    bodies[k].ctorque = vec4<f32>(torque, bodies[k].ctorque.w);
}

fn finite3(v: vec3<f32>) -> bool {
    return all(abs(v) < vec3<f32>(1e30));
}

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if (k >= prm.n_bodies) {
        return;
    }
    var b = bodies[k];
    var force = vec3<f32>(0.0);
    var torque = vec3<f32>(0.0);
    if (b.vel.w != 0.0) {
        force = prm.gravity.xyz * b.inertia.w;
    }
    let inc = prm.geom_incidence;
    let base = inc + prm.n_bodies + 1u;
    // Elastic energy of the body's share: half of each of its faces, all of the cell contacts
    // it computes (those with partners of larger index) and of its wall contacts, J.
    var elastic = 0.0;
    // Volume the body's compressed bond faces squeeze into it (the host's crumbling test).
    var squeeze = 0.0;
    for (var e = geom_u32[inc + k]; e < geom_u32[inc + k + 1u]; e++) {
        let entry = geom_u32[base + e];
        let o = dyn[entry >> 1u];
        elastic += 0.5 * o.f_i.w;
        if ((o.contact & FACE_CONTACT) == 0u) {
            let fc = faces[entry >> 1u];
            let closer = fc.normal_i.w - length(fc.dxb0.xyz + o.delta.xyz);
            squeeze += 0.5 * fc.normal_j.w * f32(fc.node_count) * max(closer, 0.0);
        }
        if ((entry & 1u) == 0u) {
            force += o.f_i.xyz;
            torque += o.t_i.xyz;
        } else {
            force -= o.f_i.xyz;
            torque += o.t_j.xyz;
        }
    }
    // Overlap volume of the body's contacts (what the crusher's crumbling reads), m³.
    var overlap = 0.0;
    for (var w = 0u; w < MAX_WALLS; w++) {
        b.wf[w] = vec4<f32>(0.0);
        b.wt[w] = vec4<f32>(0.0);
        b.ft[w].w = 0.0;
    }
    if (b.vel.w != 0.0) {
        for (var w = 0u; w < min(prm.n_walls, MAX_WALLS); w++) {
            wall_contact(&b, w, &force, &torque, &elastic);
            overlap += b.wt[w].w;
        }
        force += b.cforce.xyz;
        torque += b.ctorque.xyz;
        overlap += b.cforce.w;
    }
    // A pair's energy is with its smaller index, which may be a fixed body.
    elastic += b.ctorque.w;
    b.force = vec4<f32>(force, overlap);
    if (b.vel.w != 0.0 && prm.watch.w > 0.0) {
        // Conservative (margins for f32): flag what the discharge pass may take out.
        let x = b.pos.xyz + moved(b);
        let r = length(x.xy);
        let volume = 4.18879020 * b.contact.y * b.contact.y * b.contact.y;
        let margin = 1e-5;
        // The through-squeeze: half of the walls', half the cells' and the faces' squeeze.
        let through = 0.5 * (overlap - 0.5 * b.cforce.w + squeeze);
        if (x.z < prm.watch.x + margin || x.z > prm.watch.y - margin || r > prm.watch.z - margin
            || overlap + squeeze > 0.95 * prm.watch.w * volume
            || (prm.rates.y > 0.0 && through > 0.95 * prm.rates.y * volume)) {
            atomicMax(&guard[2], 1u);
        }
    }
    half_kick(&b, 0.5 * prm.gravity.w);
    // The body's energy for the guard (walls_sum): kinetic, gravity's potential relative to
    // the upload (−m g·Δx, exact in the change), elastic; and its magnitude for the scale.
    var kinetic = 0.0;
    var potential = 0.0;
    if (b.vel.w != 0.0) {
        let wb = qinv_rot(b.q, b.w.xyz);
        kinetic = 0.5 * b.inertia.w * dot(b.vel.xyz, b.vel.xyz)
            + 0.5 * dot(b.inertia.xyz * wb, wb);
        potential = -b.inertia.w * dot(prm.gravity.xyz, moved(b));
    }
    b.torque = vec4<f32>(torque, kinetic + potential + elastic);
    b.dq = vec4<f32>(b.dq.xyz, kinetic + abs(potential) + elastic);
    let ok = finite3(b.pos.xyz) && finite3(b.vel.xyz) && finite3(b.w.xyz) && finite3(b.q.xyz)
        && abs(b.q.w) <= 1.5;
    if (!ok) {
        atomicCompareExchangeWeak(&guard[0], 0u, k + 1u);
    }
    bodies[k] = b;
}
