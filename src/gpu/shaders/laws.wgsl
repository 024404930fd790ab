// Bond laws on the device, in f32: the same five laws as src/dem/bondlaw (brittle, linear
// softening, SDA linear, SDA exponential, viscoplastic), line for line, for one node's
// effective (mixed-mode) opening. Openings come in as small relative quantities (u_n, u_t in
// metres, never absolute positions), so f32 keeps about 7 significant digits of each.
//
// Functions only, no bindings: `bond_laws.wgsl` (the law stage on its own) and the files of
// `step/` (the engine step) are each compiled after this file.

// The law ids `LAW_BRITTLE`, `LAW_LINEAR_SOFTENING`, ... are not written here: they are
// generated from the Rust registry (src/dem/bondlaw/mod.rs, `wgsl_law_constants`) and put
// before this file wherever it is compiled.

const BROKEN: u32 = 1u;
const COARSE: u32 = 2u;
// Fraction of G left in the exponential tail when the node is declared broken (sda.rs).
const EXP_TAIL: f32 = 1e-4;

// What the laws need of the material.
struct LawParams {
    g_i: f32,
    g_ii: f32,
    viscosity: f32,
    law: u32,
    fracture_viscosity: f32, // s_d* of the rate-dependent fracture energy (viscoplastic)
}

struct Input {
    u_n: f32,
    u_t: f32,
    kn: f32,
    kt: f32,
    strength_n: f32,
    strength_t: f32,
    dt: f32,
    pad: f32,
}

struct State {
    damage: f32,
    kappa: f32,
    a0: f32,
    a1: f32,
    a2: f32,
    dissipated: f32,
    flags: u32,
}

struct Out {
    sigma: f32,
    tau: f32,
    energy: f32,
}

struct Effective {
    kn: f32,
    kt: f32,
    delta: f32,
    delta_0: f32,
    has_onset: bool,
    g_c: f32,
    share: f32, // shear share β of the elastic energy
}

fn effective(p: LawParams, inp: Input) -> Effective {
    var e: Effective;
    e.kn = inp.kn;
    e.kt = inp.kt;
    let un = max(inp.u_n, 0.0);
    let ut = inp.u_t;
    e.delta = sqrt(un * un + (e.kt / e.kn) * ut * ut);
    let sig = e.kn * un;
    let tau = e.kt * ut;
    let rs = sig / inp.strength_n;
    let rt = tau / inp.strength_t;
    let ratio = sqrt(rs * rs + rt * rt);
    e.has_onset = ratio > 0.0;
    e.delta_0 = select(0.0, e.delta / ratio, e.has_onset);
    let en = e.kn * un * un;
    let et = e.kt * ut * ut;
    let beta = select(0.0, et / (en + et), en + et > 0.0);
    e.g_c = 1.0 / ((1.0 - beta) / p.g_i + beta / p.g_ii);
    e.share = beta;
    return e;
}

// (σ/σ̄)² + (τ/τ̄)² < 1, in the ratio form (the multiplied-out form of the CPU overflows f32).
fn below_onset(inp: Input) -> bool {
    let sp = max(inp.kn * inp.u_n, 0.0) / inp.strength_n;
    let tt = inp.kt * inp.u_t / inp.strength_t;
    return sp * sp + tt * tt < 1.0;
}

fn elastic(inp: Input) -> Out {
    let sigma = inp.kn * inp.u_n;
    let tau = inp.kt * inp.u_t;
    return Out(sigma, tau, 0.5 * (sigma * inp.u_n + tau * inp.u_t));
}

fn none() -> Out {
    return Out(0.0, 0.0, 0.0);
}

fn brittle(p: LawParams, inp: Input, st: ptr<function, State>) -> Out {
    if (below_onset(inp)) {
        return elastic(inp);
    }
    let e = effective(p, inp);
    let un = max(inp.u_n, 0.0);
    (*st).dissipated += 0.5 * e.kn * un * un + 0.5 * e.kt * inp.u_t * inp.u_t;
    (*st).damage = 1.0;
    (*st).flags |= BROKEN;
    return none();
}

fn linear_softening(p: LawParams, inp: Input, st: ptr<function, State>) -> Out {
    if ((*st).kappa == 0.0 && below_onset(inp)) {
        return elastic(inp);
    }
    let e = effective(p, inp);
    let un = max(inp.u_n, 0.0);
    let tension_part = 0.5 * e.kn * un * un + 0.5 * e.kt * inp.u_t * inp.u_t;
    // The envelope of the mode mix at onset (a0 = δ_0, a1 = G_c, a2 = τ̄_0), and the opening
    // that drives D with its shear part scaled by w = τ̄_0/τ̄(σ) (the CPU's linear_softening).
    var d0 = e.delta_0;
    var g_c = e.g_c;
    var delta = e.delta;
    if ((*st).kappa > 0.0) {
        d0 = (*st).a0;
        g_c = (*st).a1;
        if (inp.strength_t > 0.0 && (*st).a2 != inp.strength_t) {
            let ut = (*st).a2 / inp.strength_t * inp.u_t;
            delta = sqrt(un * un + (e.kt / e.kn) * ut * ut);
        }
    }
    var psi_ratio = 1.0;
    if (delta > 0.0) {
        psi_ratio = tension_part / (0.5 * e.kn * delta * delta);
    }
    var df = 2.0 * g_c / (e.kn * d0);
    if (df <= d0) {
        df = d0;
        if (delta >= d0) {
            (*st).flags |= COARSE;
        }
    }
    if (delta > (*st).kappa) {
        let kappa_prev = (*st).kappa;
        if (kappa_prev == 0.0) {
            (*st).a0 = d0;
            (*st).a1 = g_c;
            (*st).a2 = inp.strength_t;
        }
        (*st).kappa = delta;
        if ((*st).kappa >= df) {
            (*st).dissipated += (1.0 - (*st).damage) * tension_part;
            (*st).damage = 1.0;
            (*st).flags |= BROKEN;
            return none();
        }
        if ((*st).kappa > d0) {
            let k = (*st).kappa;
            let d = clamp(df * (k - d0) / (k * (df - d0)), 0.0, 1.0);
            if (d > (*st).damage) {
                let kp = max(kappa_prev, d0);
                let psi0 = 0.25 * e.kn * (kp * kp + k * k) * psi_ratio;
                (*st).dissipated += psi0 * (d - (*st).damage);
                (*st).damage = d;
            }
        }
    }
    let keep = 1.0 - (*st).damage;
    let sigma = select(e.kn * inp.u_n, keep * e.kn * inp.u_n, inp.u_n > 0.0);
    let tau = keep * e.kt * inp.u_t;
    let full = 0.5 * e.kn * inp.u_n * inp.u_n + 0.5 * e.kt * inp.u_t * inp.u_t;
    return Out(sigma, tau, full - (*st).damage * tension_part);
}

// Softening of the strong-discontinuity laws: exponential or linear.
fn s_traction(expo: bool, t0: f32, g: f32, beta: f32) -> f32 {
    if (expo) {
        return t0 * exp(-t0 * beta / g);
    }
    return max(t0 - t0 * t0 / (2.0 * g) * beta, 0.0);
}

fn s_slope(expo: bool, t0: f32, g: f32, beta: f32) -> f32 {
    if (expo) {
        return -t0 / g * s_traction(true, t0, g, beta);
    }
    // Zero where the linear traction is spent (sda.rs `Linear::slope`).
    return select(0.0, -t0 * t0 / (2.0 * g), beta < 2.0 * g / t0);
}

// ∂s/∂G at fixed β (sda.rs `traction_dg`).
fn s_traction_dg(expo: bool, t0: f32, g: f32, beta: f32) -> f32 {
    let s = s_traction(expo, t0, g, beta);
    if (expo) {
        return s * t0 * beta / (g * g);
    }
    return select(0.0, t0 * t0 * beta / (2.0 * g * g), s > 0.0);
}

// The step's fracture energy and its slope dG/dΔβ (sda.rs `Toughness::at`):
// G = G_c (1 + s_d* max(β̇_max, Δβ/Δt) / T_0)².
fn toughness(g_c: f32, s_star: f32, t0: f32, rate_max: f32, dt: f32, d_beta: f32) -> vec2<f32> {
    if (s_star == 0.0) {
        return vec2<f32>(g_c, 0.0);
    }
    let own = select(0.0, d_beta / dt, dt > 0.0);
    let f = 1.0 + s_star * max(own, rate_max) / t0;
    let slope = select(0.0, 2.0 * g_c * f * s_star / (t0 * dt), own > rate_max);
    return vec2<f32>(g_c * f * f, slope);
}

fn s_beta_end(expo: bool, t0: f32, g: f32) -> f32 {
    if (expo) {
        return -log(EXP_TAIL) * g / t0;
    }
    return 2.0 * g / t0;
}

fn s_work(expo: bool, t0: f32, g: f32, b0: f32, b1: f32) -> f32 {
    if (expo) {
        return g * (exp(-t0 * b0 / g) - exp(-t0 * b1 / g));
    }
    let end = s_beta_end(false, t0, g);
    let c0 = min(b0, end);
    let c1 = min(b1, end);
    return 0.5 * (s_traction(false, t0, g, c0) + s_traction(false, t0, g, c1)) * (c1 - c0);
}

fn sda_fail(e: Effective, st: ptr<function, State>, alpha: f32) -> Out {
    if (e.delta > alpha) {
        let d = e.delta - alpha;
        (*st).dissipated += 0.5 * e.kn * d * d;
    }
    (*st).damage = 1.0;
    (*st).flags |= BROKEN;
    return none();
}

fn sda(p: LawParams, inp: Input, st: ptr<function, State>, expo: bool, viscosity: f32,
       s_star: f32) -> Out {
    let e = effective(p, inp);
    // The onset direction's envelope: kappa = 1 + its shear share (the CPU's respond_with and
    // envelope_of_share).
    if ((*st).kappa == 0.0 && e.has_onset && e.delta >= e.delta_0) {
        (*st).kappa = 1.0 + e.share;
    }
    var t0 = select(inp.strength_n, e.kn * e.delta_0, e.has_onset);
    var g_c = e.g_c;
    if ((*st).kappa > 0.0) {
        let b = (*st).kappa - 1.0;
        let sn = inp.strength_n;
        let stt = inp.strength_t;
        t0 = 1.0 / sqrt((1.0 - b) / (sn * sn) + (e.kt / e.kn) * b / (stt * stt));
        g_c = 1.0 / ((1.0 - b) / p.g_i + b / p.g_ii);
    }
    let rate_max = (*st).a2;
    var g = toughness(g_c, s_star, t0, rate_max, inp.dt, 0.0).x;
    let k = e.kn;
    let alpha0 = (*st).a0;
    let beta0 = (*st).a1;
    let eta = select(0.0, viscosity / inp.dt, inp.dt > 0.0);
    let trial = k * (e.delta - alpha0);
    var d_beta = 0.0;
    if (trial > s_traction(expo, t0, g, beta0)) {
        if (k + s_slope(expo, t0, g, beta0) + eta <= 0.0) {
            (*st).flags |= COARSE;
            return sda_fail(e, st, alpha0);
        }
        for (var it = 0; it < 50; it++) {
            let b = beta0 + d_beta;
            let gt = toughness(g_c, s_star, t0, rate_max, inp.dt, d_beta);
            g = gt.x;
            let r = trial - k * d_beta - s_traction(expo, t0, g, b) - eta * d_beta;
            let dr = -k - s_slope(expo, t0, g, b) - s_traction_dg(expo, t0, g, b) * gt.y - eta;
            let step = -r / dr;
            d_beta = max(d_beta + step, 0.0);
            if (abs(step) <= 1e-7 * max(beta0 + d_beta, 1e-30)) {
                break;
            }
        }
        g = toughness(g_c, s_star, t0, rate_max, inp.dt, d_beta).x;
        (*st).dissipated += s_work(expo, t0, g, beta0, beta0 + d_beta) + eta * d_beta * d_beta;
        (*st).a0 = alpha0 + d_beta;
        (*st).a1 = beta0 + d_beta;
    }
    if (inp.dt > 0.0) {
        (*st).a2 = max(rate_max, d_beta / inp.dt);
    }
    let alpha = (*st).a0;
    let beta = (*st).a1;
    let end = s_beta_end(expo, t0, g);
    (*st).damage = min(beta / end, 1.0);
    if (beta >= end) {
        return sda_fail(e, st, alpha);
    }
    let t = max(k * (e.delta - alpha), 0.0);
    let ratio = select(1.0, t / (k * e.delta), e.delta > 0.0);
    let closing = min(inp.u_n, 0.0);
    let sigma = ratio * e.kn * max(inp.u_n, 0.0) + e.kn * closing;
    let tau = ratio * e.kt * inp.u_t;
    var stored = 0.0;
    if (e.delta > alpha) {
        stored = 0.5 * k * (e.delta - alpha) * (e.delta - alpha);
    }
    return Out(sigma, tau, stored + 0.5 * e.kn * closing * closing);
}

fn respond(p: LawParams, inp: Input, st: ptr<function, State>) -> Out {
    if (((*st).flags & BROKEN) != 0u) {
        return none();
    }
    switch p.law {
        case LAW_BRITTLE: { return brittle(p, inp, st); }
        case LAW_LINEAR_SOFTENING: { return linear_softening(p, inp, st); }
        case LAW_SDA_LINEAR: { return sda(p, inp, st, false, 0.0, 0.0); }
        case LAW_SDA_EXPONENTIAL: { return sda(p, inp, st, true, 0.0, 0.0); }
        case LAW_VISCOPLASTIC: { return sda(p, inp, st, false, p.viscosity, p.fracture_viscosity); }
        // The host refuses a law without a device version by name, so no other id arrives.
        default: { return none(); }
    }
}

