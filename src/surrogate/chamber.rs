//! The chamber of the reduced-order crusher: its hold-up as a state, per feed size class,
//! filled by the feed and emptied by the discharge. The chamber is a cascade of `k` equal
//! well-mixed stages (k = 1: the first-order level model of the dynamic cone-crusher models,
//! whose outflow is the hold-up over a residence time τ set by CSS and speed; k > 1: the
//! tanks-in-series residence-time distribution, an Erlang distribution of mean τ and variance
//! τ²/k, for rock that must pass several nips before it can leave). The stages share τ
//! equally, so the steady hold-up is fτ whatever k is, and k is fitted to the DEM's step
//! runs (`super::transient`). The chamber holds at most `max_kg`; feed that finds it full
//! waits in a queue, as the DEM's feeder does.
//!
//! With the feed rate and τ held over a step of length h, stage i of each class obeys
//! dm_i/dt = (m_{i−1} − m_i)/τ_s (m_0/τ_s the feed f), τ_s = τ/k, whose exact solution is
//! m_i(h) = Σ_{j≤i} m_j e^(−s) s^(i−j)/(i−j)! + f τ_s P(i, s), s = h/τ_s, with P(i, s) the
//! Erlang distribution function of order i. The discharge is then what came in less what
//! stayed, so fed = discharged + Δ(hold-up) + Δ(queue) holds to the rounding of one
//! subtraction. Masses in kg, rates in kg/s, times in s.
//!
//! Approximation, named: the chamber's content keeps the feed's sizes; breakage is applied to
//! the stream as it is discharged ([`super::breakage::crush`]), so the PSD of the hold-up
//! itself is not modelled.

use serde::{Deserialize, Serialize};

/// The most stages a chamber may have.
pub const MAX_STAGES: usize = 16;

/// The chamber's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chamber {
    /// Hold-up per stage (the feed's stage first) and size class (the feed's classes,
    /// coarsest first), kg.
    pub stages_kg: Vec<Vec<f64>>,
    /// Feed waiting for room, per size class, kg.
    pub queued_kg: Vec<f64>,
}

/// What one step moved, kg per class.
#[derive(Clone, Debug, PartialEq)]
pub struct Flow {
    /// Feed offered this step (the new feed and the queue), kg per class.
    pub offered_kg: Vec<f64>,
    /// Feed taken into the chamber, kg per class.
    pub admitted_kg: Vec<f64>,
    /// Rock discharged through the gap, kg per class (before breakage).
    pub discharged_kg: Vec<f64>,
}

/// P(i, s) = 1 − e^(−s) Σ_{n<i} s^n/n!, the Erlang distribution function of order i ≥ 1 at
/// s ≥ 0, without cancellation: by its tail series e^(−s) Σ_{n≥i} s^n/n! where s is small
/// beside i, by the complement otherwise.
fn erlang_cdf(i: usize, s: f64) -> f64 {
    if s <= 0.0 {
        return 0.0;
    }
    if s < 0.5 * i as f64 + 1.0 {
        // Tail terms fall by s/(n+1) < 1 from the first.
        let mut term = (-s).exp();
        for n in 1..=i {
            term *= s / n as f64;
        }
        let (mut sum, mut n) = (0.0f64, i);
        while term > 1e-18 * sum.max(f64::MIN_POSITIVE) {
            sum += term;
            n += 1;
            term *= s / n as f64;
        }
        sum.min(1.0)
    } else {
        let mut term = (-s).exp();
        let mut head = 0.0;
        for n in 0..i {
            if n > 0 {
                term *= s / n as f64;
            }
            head += term;
        }
        (1.0 - head).clamp(0.0, 1.0)
    }
}

impl Chamber {
    /// An empty chamber of `n` classes in `stages` stages (1 to [`MAX_STAGES`]).
    pub fn empty(n: usize, stages: usize) -> Self {
        Chamber {
            stages_kg: vec![vec![0.0; n]; stages.clamp(1, MAX_STAGES)],
            queued_kg: vec![0.0; n],
        }
    }

    /// Hold-up of class `k`, kg (all stages).
    pub fn class_holdup(&self, k: usize) -> f64 {
        self.stages_kg.iter().map(|st| st[k]).sum()
    }

    /// Total hold-up, kg.
    pub fn holdup(&self) -> f64 {
        self.stages_kg.iter().flatten().sum()
    }

    /// Total queue, kg.
    pub fn queued(&self) -> f64 {
        self.queued_kg.iter().sum()
    }

    /// Advance by `h` s with feed `feed_kg_s` (kg/s per class) and residence time `tau_s`
    /// (infinite: nothing moves), holding at most `max_kg`. The queue is offered first, then
    /// the new feed; what the chamber cannot take at its limit stays queued.
    pub fn step(&mut self, feed_kg_s: &[f64], tau_s: f64, max_kg: f64, h: f64) -> Flow {
        let n = self.queued_kg.len();
        let k = self.stages_kg.len();
        let offered: Vec<f64> = (0..n)
            .map(|c| self.queued_kg[c] + feed_kg_s[c] * h)
            .collect();
        // propagate[d] = e^(−s) s^d/d!: what a stage passes d stages on over the step;
        // fill[i] = τ_s P(i+1, s)/h: stage i's share of what was admitted at a steady rate.
        let (propagate, fill) = if tau_s.is_finite() {
            let ts = tau_s / k as f64;
            let s = h / ts;
            let mut p = vec![(-s).exp(); k];
            for d in 1..k {
                p[d] = p[d - 1] * s / d as f64;
            }
            let f: Vec<f64> = (0..k).map(|i| ts * erlang_cdf(i + 1, s) / h).collect();
            (p, f)
        } else {
            let mut p = vec![0.0; k];
            p[0] = 1.0;
            let mut f = vec![0.0; k];
            f[0] = 1.0;
            (p, f)
        };
        // What each class's hold-up leaves in each stage at the end of the step, before the
        // admitted feed: held[c][i].
        let m = &self.stages_kg;
        let held: Vec<Vec<f64>> = (0..n)
            .map(|c| {
                (0..k)
                    .map(|i| (0..=i).map(|j| m[j][c] * propagate[i - j]).sum())
                    .collect()
            })
            .collect();
        let stays_of_m0: f64 = held.iter().map(|h| h.iter().sum::<f64>()).sum();
        let fill_total: f64 = fill.iter().sum();
        let full: f64 = offered.iter().sum();
        let end_if_all = full * fill_total + stays_of_m0;
        // At the limit, each class is admitted in the same proportion of its offer.
        let share = if end_if_all > max_kg && full > 0.0 {
            ((max_kg - stays_of_m0) / (full * fill_total)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut flow = Flow {
            offered_kg: offered.clone(),
            admitted_kg: vec![0.0; n],
            discharged_kg: vec![0.0; n],
        };
        for (c, (&offer, mut after)) in offered.iter().zip(held).enumerate() {
            let a = offer * share;
            let before = self.class_holdup(c);
            for (i, x) in after.iter_mut().enumerate() {
                *x += a * fill[i];
            }
            let end: f64 = after.iter().sum();
            for (i, x) in after.into_iter().enumerate() {
                self.stages_kg[i][c] = x;
            }
            flow.admitted_kg[c] = a;
            flow.discharged_kg[c] = a + before - end;
            self.queued_kg[c] = offer - a;
        }
        flow
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_holdup_follows_the_exact_first_order_solution_and_keeps_the_mass() {
        let mut c = Chamber::empty(2, 1);
        let (f, tau, h) = ([0.3, 0.1], 2.0, 0.05);
        let mut fed = 0.0;
        let mut out = 0.0;
        for _ in 0..400 {
            let flow = c.step(&f, tau, 1e9, h);
            fed += flow.admitted_kg.iter().sum::<f64>();
            out += flow.discharged_kg.iter().sum::<f64>();
        }
        let t = 400.0 * h;
        // M(t) = Fτ(1 − e^(−t/τ)) from empty.
        let want = 0.4 * tau * (1.0 - (-t / tau).exp());
        assert!((c.holdup() - want).abs() < 1e-12 * want, "{}", c.holdup());
        assert!((fed - (out + c.holdup())).abs() < 1e-12 * fed);
        assert_eq!(c.queued(), 0.0);
    }

    #[test]
    fn the_erlang_function_matches_its_closed_forms_on_both_branches() {
        for s in [1e-6f64, 0.01, 0.3, 1.2, 2.0, 5.0, 40.0] {
            let p1 = 1.0 - (-s).exp();
            let p2 = 1.0 - (-s).exp() * (1.0 + s);
            assert!((erlang_cdf(1, s) - p1).abs() <= 1e-15 + 1e-12 * p1, "{s}");
            assert!((erlang_cdf(2, s) - p2).abs() <= 1e-15 + 1e-10 * p2, "{s}");
        }
        // Small s: P(i, s) ≈ s^i / i!, which the complement would lose to cancellation.
        let s: f64 = 1e-4;
        assert!((erlang_cdf(3, s) / (s.powi(3) / 6.0) - 1.0).abs() < 1e-3);
    }

    /// The cascade's exact steps against a fine Runge–Kutta integration of the same ODEs.
    #[test]
    fn a_cascade_follows_its_odes_and_settles_at_the_feed_times_tau() {
        let (k, tau, f, h) = (4, 1.2, 0.5, 0.25);
        let mut c = Chamber::empty(1, k);
        let mut m = vec![0.0; k];
        let rhs = |m: &[f64]| -> Vec<f64> {
            let ts = tau / k as f64;
            (0..k)
                .map(|i| (if i == 0 { f } else { m[i - 1] / ts }) - m[i] / ts)
                .collect()
        };
        let mut out = 0.0;
        for step in 1..=80 {
            let flow = c.step(&[f], tau, 1e9, h);
            out += flow.discharged_kg[0];
            let dt = h / 200.0;
            for _ in 0..200 {
                let add = |a: &[f64], b: &[f64], w: f64| -> Vec<f64> {
                    a.iter().zip(b).map(|(x, y)| x + w * y).collect()
                };
                let k1 = rhs(&m);
                let k2 = rhs(&add(&m, &k1, dt / 2.0));
                let k3 = rhs(&add(&m, &k2, dt / 2.0));
                let k4 = rhs(&add(&m, &k3, dt));
                for i in 0..k {
                    m[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            for (i, (stage, want)) in c.stages_kg.iter().zip(&m).enumerate() {
                assert!((stage[0] - want).abs() < 1e-10, "step {step} stage {i}");
            }
        }
        // Steady: the hold-up is fτ whatever the number of stages; nothing lost.
        assert!(
            (c.holdup() - f * tau).abs() < 1e-9 * f * tau,
            "{}",
            c.holdup()
        );
        assert!((80.0 * h * f - (out + c.holdup())).abs() < 1e-12);
    }

    /// A pulse through k stages leaves with the Erlang residence-time distribution: mean τ,
    /// variance τ²/k.
    #[test]
    fn a_pulse_leaves_with_mean_tau_and_variance_tau_squared_over_k() {
        for k in [1, 3, 6] {
            let (tau, h) = (2.0, 0.002);
            let mut c = Chamber::empty(1, k);
            let (mut mass, mut t1, mut t2) = (0.0, 0.0, 0.0);
            for i in 0..40_000 {
                // The pulse comes in over the first step (mean time h/2) and step i's
                // discharge leaves at (i + 1/2) h on average: a residence of i h.
                let t = i as f64 * h;
                let feed = if i == 0 { 1.0 / h } else { 0.0 };
                let d = c.step(&[feed], tau, 1e9, h).discharged_kg[0];
                mass += d;
                t1 += d * t;
                t2 += d * t * t;
            }
            let mean = t1 / mass;
            let var = t2 / mass - mean * mean;
            assert!((mass - 1.0).abs() < 1e-6, "k {k}: {mass}");
            assert!((mean - tau).abs() < 2e-3 * tau, "k {k}: mean {mean}");
            let want = tau * tau / k as f64;
            assert!(
                (var - want).abs() < 5e-3 * want,
                "k {k}: variance {var} against {want}"
            );
        }
    }

    #[test]
    fn a_full_chamber_queues_the_feed_and_keeps_every_kilogram() {
        let mut c = Chamber::empty(1, 1);
        // Steady hold-up Fτ = 10 kg against a limit of 4 kg.
        let mut offered_new = 0.0;
        let mut out = 0.0;
        for _ in 0..200 {
            let flow = c.step(&[1.0], 10.0, 4.0, 0.1);
            offered_new += 0.1;
            out += flow.discharged_kg[0];
            assert!(c.holdup() <= 4.0 + 1e-12);
        }
        assert!((c.holdup() - 4.0).abs() < 1e-9, "{}", c.holdup());
        assert!(c.queued() > 0.0);
        let balance = offered_new - (out + c.holdup() + c.queued());
        assert!(balance.abs() < 1e-12, "{balance}");
        // At the limit the discharge is the limit over τ.
        let flow = c.step(&[1.0], 10.0, 4.0, 0.1);
        assert!((flow.discharged_kg[0] / 0.1 - 0.4).abs() < 1e-3);
    }
}
