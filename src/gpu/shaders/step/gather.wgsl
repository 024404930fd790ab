// The gather (per body): gravity, the body's faces through its CSR incidence list, its wall
// contacts, the second half kick and the finiteness guard; after common.wgsl.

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
