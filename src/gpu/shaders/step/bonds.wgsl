// The bond stage (per face): separation, every node's law or crack closure and dashpot,
// one force and two torques per face; after common.wgsl and laws.wgsl.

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
