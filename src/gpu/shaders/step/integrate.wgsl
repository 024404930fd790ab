// The step's first half kick and drift (per body), after common.wgsl.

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
