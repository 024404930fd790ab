// The walls (planes and surfaces of revolution): the nearest profile point, a cell's contact
// with a wall, the walls' motion and hydraulics (walls_stage) and the per-wall sums with
// the step's record (walls_sum); after common.wgsl and contact_law.wgsl.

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
