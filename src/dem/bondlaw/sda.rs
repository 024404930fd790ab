//! The strong-discontinuity kernel shared by the `sda-*` and `viscoplastic` laws (eqs 13–26),
//! adapted to a bond node in effective (mixed-mode) quantities.
//!
//! The effective opening δ splits into a bulk part and a displacement jump α (eq. 13). The bulk
//! carries T = K(δ − α), K = k_n / l. The jump opens when T reaches the crack's traction
//! s(β) = T_0 + q(β) (eq. 20, q the softening of eq. 21 or 23), with Δα = Δβ. With viscosity
//! the crack must also overcome s_d β̇, β̇ ≈ Δβ/Δt (eqs 24–26). The update is a return mapping:
//! solve T_trial − KΔβ = s(β + Δβ) + s_d Δβ/Δt for Δβ ≥ 0 by Newton's method (one step for
//! linear softening; the nested Newton of eq. 23 for exponential). Energy: the bulk stores
//! ½K(δ − α)² and the crack dissipates ∫T dα. Unloading is elastic about the permanent jump α:
//! the crack closes back along the bulk's own slope, never through the origin.

use super::mixed::{effective, envelope_of_share, g_c_of_share, Effective};
use super::{BondInput, BondMaterial, BondOutput};
use crate::dem::bonds::NodeState;

/// The crack's traction as a function of the softening variable β (m).
pub trait Softening {
    /// Traction s(β) on the crack, Pa.
    fn traction(&self, beta: f64) -> f64;
    /// ds/dβ, Pa/m.
    fn slope(&self, beta: f64) -> f64;
    /// ∂s/∂G at fixed β, Pa·m²/J (how the traction rises with the fracture energy).
    fn traction_dg(&self, beta: f64) -> f64;
    /// ∫ s dβ from b0 to b1, J/m².
    fn work(&self, b0: f64, b1: f64) -> f64;
    /// β at which the crack can carry nothing more (or a negligible tail), m.
    fn beta_end(&self) -> f64;
}

/// Linear softening (eqs 21–22): s = T_0 + k_s β with k_s = −T_0²/(2G).
pub struct Linear {
    /// Peak traction, Pa.
    pub t0: f64,
    /// Fracture energy, J/m².
    pub g: f64,
}

impl Linear {
    /// The softening modulus k_s = −T_0²/(2G), Pa/m.
    fn k_s(&self) -> f64 {
        -self.t0 * self.t0 / (2.0 * self.g)
    }
}

impl Softening for Linear {
    fn traction(&self, beta: f64) -> f64 {
        (self.t0 + self.k_s() * beta).max(0.0)
    }
    fn slope(&self, beta: f64) -> f64 {
        // Zero where the traction is spent, as the clamp above makes it: with k_s there, the
        // return mapping's Newton steps went back and forth across β_end for a node loaded
        // far past it and ended where they began, so the jump did not open and the node kept
        // its bulk's strain (staying intact, or failing with that strain booked as dissipated).
        if beta < self.beta_end() {
            self.k_s()
        } else {
            0.0
        }
    }
    fn traction_dg(&self, beta: f64) -> f64 {
        if self.traction(beta) > 0.0 {
            self.t0 * self.t0 * beta / (2.0 * self.g * self.g)
        } else {
            0.0
        }
    }
    fn work(&self, b0: f64, b1: f64) -> f64 {
        let (b0, b1) = (b0.min(self.beta_end()), b1.min(self.beta_end()));
        0.5 * (self.traction(b0) + self.traction(b1)) * (b1 - b0)
    }
    fn beta_end(&self) -> f64 {
        2.0 * self.g / self.t0
    }
}

/// Exponential softening (eq. 23): s = T_0 exp(−T_0 β / G).
pub struct Exponential {
    /// Peak traction, Pa.
    pub t0: f64,
    /// Fracture energy, J/m².
    pub g: f64,
}

/// Fraction of G left in the exponential tail when the node is declared broken.
pub const EXP_TAIL: f64 = 1e-4;

impl Softening for Exponential {
    fn traction(&self, beta: f64) -> f64 {
        self.t0 * (-self.t0 * beta / self.g).exp()
    }
    fn slope(&self, beta: f64) -> f64 {
        -self.t0 / self.g * self.traction(beta)
    }
    fn traction_dg(&self, beta: f64) -> f64 {
        self.traction(beta) * self.t0 * beta / (self.g * self.g)
    }
    fn work(&self, b0: f64, b1: f64) -> f64 {
        self.g * ((-self.t0 * b0 / self.g).exp() - (-self.t0 * b1 / self.g).exp())
    }
    fn beta_end(&self) -> f64 {
        -(EXP_TAIL.ln()) * self.g / self.t0
    }
}

/// The common entry of the strong-discontinuity laws: nothing for a broken node, otherwise the
/// return-mapping update with the crack traction `soft(T_0, G)`, the crack viscosity
/// `viscosity` (s_d, Pa·s/m) and the fracture viscosity `fracture_viscosity` (s_d*, Pa·s/m;
/// see [`Toughness`]). T_0 and G_c are those of the loading direction at onset: the node's
/// `kappa` keeps 1 + its shear share β from the first step it meets the onset criterion (0
/// before), and [`envelope_of_share`] forms them from it at each step's strengths. Taken from
/// each step's own direction instead, they moved when the mix turned while the crack opened,
/// and the crack's work was no longer G_c.
pub fn respond_with<S: Softening>(
    m: &BondMaterial,
    input: &BondInput,
    st: &mut NodeState,
    viscosity: f64,
    fracture_viscosity: f64,
    soft: impl Fn(f64, f64) -> S,
) -> BondOutput {
    if st.broken {
        return BondOutput::default();
    }
    let e = effective(m, input);
    if st.kappa == 0.0 && e.delta_0.is_finite() && e.delta >= e.delta_0 {
        st.kappa = 1.0 + e.share;
    }
    let (t0, g_c) = if st.kappa > 0.0 {
        envelope_of_share(m, input, st.kappa - 1.0)
    } else if e.delta_0.is_finite() {
        (e.kn * e.delta_0, e.g_c)
    } else {
        // Unloaded nodes (δ = 0) have no onset; any T_0 will do since nothing can yield.
        (input.strength_n, e.g_c)
    };
    let tough = Toughness {
        g_c,
        s_star: fracture_viscosity,
        t0,
        rate_max: st.aux[2],
        dt: input.dt,
    };
    update(&e, input, st, |g| soft(t0, g), &tough, viscosity)
}

/// The quasi-static fracture energy G_c (J/m²) a strong-discontinuity node owes: that of the
/// shear share its `kappa` keeps from onset (`None` before onset). The rate-dependent part
/// (s_d*) and the viscous work (s_d) come on top of it.
pub fn onset_fracture_energy(m: &BondMaterial, st: &NodeState) -> Option<f64> {
    (st.kappa > 0.0).then(|| g_c_of_share(m, st.kappa - 1.0))
}

/// The crack's fracture energy in one step: G = G_c (1 + s_d* β̇ / T_0)² (σ̄ → σ̄ + s_d* β̇ in
/// eq. 22), with β̇ the larger of the fastest opening of earlier steps and this step's own
/// Δβ/Δt, which the return mapping solves for together with Δβ. As the running maximum, the
/// toughness never falls back: a crack opened fast and then held does not fail because its
/// quasi-static β_end lies behind it.
pub struct Toughness {
    /// Quasi-static mixed-mode fracture energy G_c, J/m².
    pub g_c: f64,
    /// Fracture viscosity s_d*, Pa·s/m (0: G = G_c).
    pub s_star: f64,
    /// Peak traction T_0, Pa.
    pub t0: f64,
    /// Fastest crack opening β̇ of earlier steps, m/s.
    pub rate_max: f64,
    /// Time step, s.
    pub dt: f64,
}

impl Toughness {
    /// (G, dG/dΔβ) for this step's increment `d_beta` (m): J/m² and J/m³.
    pub fn at(&self, d_beta: f64) -> (f64, f64) {
        if self.s_star == 0.0 {
            return (self.g_c, 0.0);
        }
        let own = if self.dt > 0.0 { d_beta / self.dt } else { 0.0 };
        let f = 1.0 + self.s_star * own.max(self.rate_max) / self.t0;
        let slope = if own > self.rate_max {
            2.0 * self.g_c * f * self.s_star / (self.t0 * self.dt)
        } else {
            0.0
        };
        (self.g_c * f * f, slope)
    }
}

/// One return-mapping update. `e` is the node's effective state, `soft(G)` the crack's
/// softening at fracture energy G, `tough` the step's fracture energy, `viscosity` s_d
/// (Pa·s/m) and `dt` the step (s). History: `aux[0]` = α, `aux[1]` = β, `aux[2]` = the
/// largest β̇ of any step so far (m/s). Returns the tractions; sets `broken` and `coarse` as
/// the engine expects.
pub fn update<S: Softening>(
    e: &Effective,
    input: &BondInput,
    st: &mut NodeState,
    soft: impl Fn(f64) -> S,
    tough: &Toughness,
    viscosity: f64,
) -> BondOutput {
    let k = e.kn;
    let (alpha, beta) = (st.aux[0], st.aux[1]);
    let eta = if input.dt > 0.0 {
        viscosity / input.dt
    } else {
        0.0
    };
    let trial = k * (e.delta - alpha);
    let mut d_beta = 0.0;
    let s = soft(tough.at(0.0).0);
    if trial > s.traction(beta) {
        if k + s.slope(beta) + eta <= 0.0 {
            // Snap-back: the cell is too coarse for this fracture energy. Fail at once,
            // releasing what the node stores (it cannot dissipate its G).
            st.coarse = true;
            return fail(e, input, st, alpha);
        }
        // Newton on r(Δβ) = trial − KΔβ − s(β + Δβ; G(Δβ)) − ηΔβ (linear and rate-independent:
        // exact in one step). r falls strictly (s rises with G), so the root is unique.
        for _ in 0..50 {
            let (g, dg) = tough.at(d_beta);
            let s = soft(g);
            let b = beta + d_beta;
            let r = trial - k * d_beta - s.traction(b) - eta * d_beta;
            let dr = -k - s.slope(b) - s.traction_dg(b) * dg - eta;
            let step = -r / dr;
            d_beta = (d_beta + step).max(0.0);
            if step.abs() <= 1e-13 * (beta + d_beta).max(1e-30) {
                break;
            }
        }
        let s = soft(tough.at(d_beta).0);
        st.dissipated += s.work(beta, beta + d_beta) + eta * d_beta * d_beta;
        st.aux[0] = alpha + d_beta;
        st.aux[1] = beta + d_beta;
    }
    if input.dt > 0.0 {
        st.aux[2] = st.aux[2].max(d_beta / input.dt);
    }
    let s = soft(tough.at(d_beta).0);
    let (alpha, beta) = (st.aux[0], st.aux[1]);
    st.damage = (beta / s.beta_end()).min(1.0);
    if beta >= s.beta_end() {
        return fail(e, input, st, alpha);
    }
    // Bulk traction about the permanent jump; the crack carries no tension once closed past α.
    let t = (k * (e.delta - alpha)).max(0.0);
    let ratio = if e.delta > 0.0 {
        t / (k * e.delta)
    } else {
        1.0
    };
    let closing = input.u_n.min(0.0);
    let sigma = ratio * e.kn * input.u_n.max(0.0) + e.kn * closing;
    let tau = ratio * e.kt * input.u_t;
    let stored = if e.delta > alpha {
        0.5 * k * (e.delta - alpha).powi(2)
    } else {
        0.0
    };
    BondOutput {
        sigma,
        tau,
        energy: stored + 0.5 * e.kn * closing * closing,
    }
}

/// The node breaks: the bulk's stored tension and shear energy is released.
fn fail(e: &Effective, _input: &BondInput, st: &mut NodeState, alpha: f64) -> BondOutput {
    if e.delta > alpha {
        st.dissipated += 0.5 * e.kn * (e.delta - alpha).powi(2);
    }
    st.damage = 1.0;
    st.broken = true;
    BondOutput::default()
}
