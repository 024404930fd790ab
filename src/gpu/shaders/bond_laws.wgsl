// The bond-law stage on its own (compiled after laws.wgsl). `respond_nodes` updates every
// node once (one engine step); `respond_curves` drives each invocation's node through a whole
// opening path (the traction–separation curves the tests compare with the CPU laws).

struct Material {
    k_n: f32,
    k_t: f32,
    g_i: f32,
    g_ii: f32,
    viscosity: f32,
    law: u32,
    n: u32,      // nodes (respond_nodes) or curves (respond_curves)
    steps: u32,  // points per curve (respond_curves)
    fracture_viscosity: f32,
    pad0: f32,
    pad1: f32,
    pad2: f32,
}

@group(0) @binding(0) var<uniform> mat: Material;
@group(0) @binding(1) var<storage, read> inputs: array<Input>;
@group(0) @binding(2) var<storage, read_write> states: array<State>;
@group(0) @binding(3) var<storage, read_write> outs: array<Out>;
// respond_curves: (u_n, u_t) per curve and point, curve-major.
@group(0) @binding(4) var<storage, read> path: array<vec2<f32>>;

fn law_params() -> LawParams {
    return LawParams(mat.g_i, mat.g_ii, mat.viscosity, mat.law, mat.fracture_viscosity);
}

@compute @workgroup_size(64)
fn respond_nodes(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= mat.n) {
        return;
    }
    var st = states[i];
    outs[i] = respond(law_params(), inputs[i], &st);
    states[i] = st;
}

@compute @workgroup_size(64)
fn respond_curves(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if (c >= mat.n) {
        return;
    }
    var st = states[c];
    var inp = inputs[c];
    for (var s = 0u; s < mat.steps; s++) {
        let u = path[c * mat.steps + s];
        inp.u_n = u.x;
        inp.u_t = u.y;
        outs[c * mat.steps + s] = respond(law_params(), inp, &st);
    }
    states[c] = st;
}
