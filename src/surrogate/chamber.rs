//! The chamber of the reduced-order crusher: its hold-up as a state, per feed size class,
//! filled by the feed and emptied by the discharge. The chamber is well mixed (a first-order
//! level model: the discharge is the hold-up over a residence time τ set by CSS and speed,
//! the form of the dynamic cone-crusher models with a chamber-level state), and it holds at
//! most `max_kg`; feed that finds it full waits in a queue, as the DEM's feeder does.
//!
//! With the feed rate and τ held over a step of length h, each class obeys
//! dm/dt = f − m/τ, whose exact solution is m(h) = fτ + (m − fτ) e^(−h/τ); the discharge is
//! then what came in less what stayed, so fed = discharged + Δ(hold-up) + Δ(queue) holds to
//! the rounding of one subtraction. Masses in kg, rates in kg/s, times in s.
//!
//! Approximation, named: the chamber's content keeps the feed's sizes; breakage is applied to
//! the stream as it is discharged ([`super::breakage::crush`]), so the PSD of the hold-up
//! itself is not modelled.

use serde::{Deserialize, Serialize};

/// The chamber's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chamber {
    /// Hold-up per size class, kg (the feed's classes, coarsest first).
    pub holdup_kg: Vec<f64>,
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

impl Chamber {
    /// An empty chamber of `n` classes.
    pub fn empty(n: usize) -> Self {
        Chamber {
            holdup_kg: vec![0.0; n],
            queued_kg: vec![0.0; n],
        }
    }

    /// Total hold-up, kg.
    pub fn holdup(&self) -> f64 {
        self.holdup_kg.iter().sum()
    }

    /// Total queue, kg.
    pub fn queued(&self) -> f64 {
        self.queued_kg.iter().sum()
    }

    /// Advance by `h` s with feed `feed_kg_s` (kg/s per class) and residence time `tau_s`
    /// (infinite: nothing leaves), holding at most `max_kg`. The queue is offered first, then the new feed; what the
    /// chamber cannot take at its limit stays queued.
    pub fn step(&mut self, feed_kg_s: &[f64], tau_s: f64, max_kg: f64, h: f64) -> Flow {
        let n = self.holdup_kg.len();
        let offered: Vec<f64> = (0..n)
            .map(|k| self.queued_kg[k] + feed_kg_s[k] * h)
            .collect();
        // e = e^(−h/τ) and 1 − e without cancellation; an infinite τ (a stopped eccentric)
        // discharges nothing.
        let one_minus_e = -(-h / tau_s).exp_m1();
        let e = 1.0 - one_minus_e;
        // The hold-up at the end of the step from what is admitted at a steady rate over it:
        // m' = (a/h)τ(1 − e) + m e, which tends to a + m as τ grows without bound.
        let after = |admit: f64| {
            if tau_s.is_finite() {
                admit / h * tau_s * one_minus_e
            } else {
                admit
            }
        };
        let m0 = self.holdup();
        let full: f64 = offered.iter().sum();
        let end_if_all = after(full) + m0 * e;
        // At the limit, each class is admitted in the same proportion of its offer.
        let share = if end_if_all > max_kg && full > 0.0 {
            ((max_kg - m0 * e) / after(full)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut flow = Flow {
            offered_kg: offered.clone(),
            admitted_kg: vec![0.0; n],
            discharged_kg: vec![0.0; n],
        };
        for (k, &offer) in offered.iter().enumerate() {
            let a = offer * share;
            let m = self.holdup_kg[k];
            let m_end = after(a) + m * e;
            flow.admitted_kg[k] = a;
            flow.discharged_kg[k] = a + m - m_end;
            self.holdup_kg[k] = m_end;
            self.queued_kg[k] = offer - a;
        }
        flow
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_holdup_follows_the_exact_first_order_solution_and_keeps_the_mass() {
        let mut c = Chamber::empty(2);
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
    fn a_full_chamber_queues_the_feed_and_keeps_every_kilogram() {
        let mut c = Chamber::empty(1);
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
