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
