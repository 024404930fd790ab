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
fn neighbours(k: u32, upper: bool, slack: f32, cand: ptr<function, array<u32, MAX_CANDIDATES>>) -> u32 {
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
                        atomicOr(&guard[1], GUARD_CANDIDATES);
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
    var cand: array<u32, MAX_CANDIDATES>;
    let nc = neighbours(k, true, 1.0, &cand);
    // Old springs, then the touching partners into the slots.
    var old_ft: array<vec4<f32>, MAX_PAIRS>;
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
            atomicOr(&guard[1], GUARD_CONTACTS);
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
    flag_if_loops_cut();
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
    var cand: array<u32, MAX_CANDIDATES>;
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
    flag_if_loops_cut();
    bodies[k].cforce = f;
    bodies[k].ctorque = vec4<f32>(torque, bodies[k].ctorque.w);
}
