// The contact law shared by cell–wall and cell–cell contacts: a cell's overlap with a wall's
// solid, the volumetric spring with its dashpot and Coulomb friction, the stored energy and
// the tangential stiffness; after common.wgsl.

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

fn tangential_stiffness(k_v: f32, r_ref: f32) -> f32 {
    let nu = prm.poisson;
    return 2.0 * (1.0 - nu) / (2.0 - nu) * k_v * 3.14159265 * r_ref * r_ref;
}
