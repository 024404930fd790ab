//! Machine responses averaged over whole eccentric revolutions: power draw, hydrostatic
//! pressure, throughput, product PSD and P80, hold-up. A revolution closes each time the
//! eccentric angle passes another 2π (with the eccentric stopped, each simulated second
//! counts as one window). SI units inside.

use super::discharge::Product;
use super::psd::{passing, percentile};
use serde::Serialize;

/// One closed revolution.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Revolution {
    /// Revolution number (0 = first).
    pub index: usize,
    /// Start and end of the window, s.
    pub t_start: f64,
    /// End of the window, s.
    pub t_end: f64,
    /// Mean power the mantle put into the rock, W.
    pub power_w: f64,
    /// Mean hydrostatic pressure, Pa.
    pub pressure_pa: f64,
    /// Highest hydrostatic pressure of any step in the window, Pa (0 in files written before
    /// it was kept).
    #[serde(default)]
    pub pressure_peak_pa: f64,
    /// Time the hydraulics spent in relief in the window, s.
    #[serde(default)]
    pub relief_s: f64,
    /// Mean crushing force: the sum of the mantle's contact forces along its surface normal,
    /// N.
    #[serde(default)]
    pub crushing_force_n: f64,
    /// Product mass rate, kg/s.
    pub throughput_kg_s: f64,
    /// Product mass in the window, kg.
    pub product_kg: f64,
    /// Cumulative passing fraction of this window's product at each sieve.
    pub passing: Vec<f64>,
    /// P80 of this window's product, m (`None` without product).
    pub p80_m: Option<f64>,
    /// Hold-up mass at the end, kg.
    pub holdup_kg: f64,
    /// Cells in the machine at the end.
    pub cells: usize,
    /// The feed was choked at the end.
    pub choked: bool,
    /// CSS at the end, m.
    pub css_m: f64,
}

/// Accumulates the present window.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Sensors {
    /// Closed revolutions.
    pub revolutions: Vec<Revolution>,
    /// Sieve series, m.
    pub sieves: Vec<f64>,
    t_start: f64,
    energy: f64,
    pressure_int: f64,
    #[serde(default)]
    crushing_int: f64,
    #[serde(default)]
    pressure_peak: f64,
    #[serde(default)]
    relief_time: f64,
    duration: f64,
    product: Vec<(f64, f64)>,
    /// Eccentric angle at the start of the window, rad.
    phase_start: f64,
    /// Power at the last sample, W.
    pub last_power: f64,
}

/// State at the end of a window, from the machine.
pub struct WindowEnd {
    /// Time, s.
    pub t: f64,
    /// Hold-up, kg.
    pub holdup_kg: f64,
    /// Cells.
    pub cells: usize,
    /// Choked.
    pub choked: bool,
    /// CSS, m.
    pub css_m: f64,
}

impl Sensors {
    /// Sensors with a sieve series (m), starting at time `t` and eccentric angle `phase`.
    pub fn new(sieves: Vec<f64>, t: f64, phase: f64) -> Self {
        Sensors {
            sieves,
            t_start: t,
            phase_start: phase,
            ..Default::default()
        }
    }

    /// Add one step of `dt` seconds with mantle power `power` (W), piston pressure
    /// `pressure` (Pa) and crushing force `crushing` (N); `relieving`: the hydraulics were in
    /// relief over the step.
    pub fn sample(&mut self, dt: f64, power: f64, pressure: f64, crushing: f64, relieving: bool) {
        self.energy += power * dt;
        self.pressure_int += pressure * dt;
        self.crushing_int += crushing * dt;
        self.pressure_peak = self.pressure_peak.max(pressure);
        if relieving {
            self.relief_time += dt;
        }
        self.duration += dt;
        self.last_power = power;
    }

    /// Highest hydrostatic pressure of any step so far, closed revolutions and the open
    /// window together, Pa.
    pub fn pressure_peak(&self) -> f64 {
        self.revolutions
            .iter()
            .map(|r| r.pressure_peak_pa)
            .fold(self.pressure_peak, f64::max)
    }

    /// Time spent in relief so far, closed revolutions and the open window together, s.
    pub fn relief_time(&self) -> f64 {
        self.relief_time + self.revolutions.iter().map(|r| r.relief_s).sum::<f64>()
    }

    /// Mean mantle power over the revolution in progress so far, W; the last closed
    /// revolution's right after one closes (0 before the first step). Steady where the
    /// step's own power (`last_power`) jumps with every pinch.
    pub fn window_power(&self) -> f64 {
        if self.duration > 0.0 {
            self.energy / self.duration
        } else {
            self.revolutions.last().map_or(0.0, |r| r.power_w)
        }
    }

    /// Record product particles.
    pub fn add_product(&mut self, p: &[Product]) {
        self.product.extend(p.iter().map(|x| (x.sieve, x.mass)));
    }

    /// Close the window if the eccentric angle `phase` has turned a whole revolution since it
    /// opened (or, with the eccentric stopped, a second has passed).
    /// `end` is asked for only when the window closes.
    pub fn maybe_close(&mut self, phase: f64, end: impl FnOnce() -> WindowEnd) -> bool {
        let turned = phase - self.phase_start >= 2.0 * std::f64::consts::PI;
        let idle_second = phase == self.phase_start && self.duration >= 1.0;
        if !(turned || idle_second) {
            return false;
        }
        let end = end();
        let d = self.duration.max(f64::MIN_POSITIVE);
        // (0.0 + : a float sum of nothing is −0; a window without product reads 0.)
        let product_kg: f64 = 0.0 + self.product.iter().map(|p| p.1).sum::<f64>();
        self.revolutions.push(Revolution {
            index: self.revolutions.len(),
            t_start: self.t_start,
            t_end: end.t,
            power_w: self.energy / d,
            pressure_pa: self.pressure_int / d,
            pressure_peak_pa: self.pressure_peak,
            relief_s: self.relief_time,
            crushing_force_n: self.crushing_int / d,
            throughput_kg_s: product_kg / d,
            product_kg,
            passing: passing(&self.product, &self.sieves),
            p80_m: percentile(&self.product, 0.8),
            holdup_kg: end.holdup_kg,
            cells: end.cells,
            choked: end.choked,
            css_m: end.css_m,
        });
        self.t_start = end.t;
        self.phase_start = if turned {
            self.phase_start + 2.0 * std::f64::consts::PI
        } else {
            phase
        };
        self.energy = 0.0;
        self.pressure_int = 0.0;
        self.crushing_int = 0.0;
        self.pressure_peak = 0.0;
        self.relief_time = 0.0;
        self.duration = 0.0;
        self.product.clear();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end(t: f64) -> WindowEnd {
        WindowEnd {
            t,
            holdup_kg: 0.0,
            cells: 0,
            choked: false,
            css_m: 0.0,
        }
    }

    /// The window's power is the time-weighted mean of the steps' powers (worked by hand),
    /// and the closed revolution's power once it closes; each window keeps its own peak
    /// pressure and time in relief, and the run's add the open window to the closed ones.
    #[test]
    fn the_windows_keep_their_mean_power_peak_pressure_and_time_in_relief() {
        let mut s = Sensors::new(vec![0.01], 0.0, 0.0);
        assert_eq!(s.window_power(), 0.0);
        // 1 kW for 0.1 s, then 4 kW for 0.3 s: (100 + 1200) J / 0.4 s = 3250 W.
        s.sample(0.1, 1000.0, 0.0, 0.0, false);
        s.sample(0.3, 4000.0, 0.0, 0.0, false);
        assert!((s.window_power() - 3250.0).abs() < 1e-9);
        assert_eq!(s.last_power, 4000.0);
        assert!(s.maybe_close(2.0 * std::f64::consts::PI, || end(0.4)));
        assert!((s.revolutions[0].power_w - 3250.0).abs() < 1e-9);
        assert!((s.window_power() - 3250.0).abs() < 1e-9);
        s.sample(0.2, 500.0, 0.0, 0.0, false);
        assert!((s.window_power() - 500.0).abs() < 1e-9);
        // The peak pressure and the time in relief are each window's own, and the run's
        // combine the closed windows with the open one.
        s.sample(0.1, 0.0, 3e6, 0.0, true);
        s.sample(0.1, 0.0, 1e6, 0.0, false);
        assert!(s.maybe_close(4.0 * std::f64::consts::PI, || end(0.8)));
        s.sample(0.05, 0.0, 2e6, 0.0, true);
        assert_eq!(s.revolutions[0].pressure_peak_pa, 0.0);
        assert_eq!(
            (s.revolutions[0].relief_s, s.revolutions[1].relief_s),
            (0.0, 0.1)
        );
        assert_eq!(s.revolutions[1].pressure_peak_pa, 3e6);
        assert_eq!(s.pressure_peak(), 3e6);
        assert!((s.relief_time() - 0.15).abs() < 1e-15);
        // The windows had no product: their throughput is 0, not −0.
        assert!(s.revolutions[0].throughput_kg_s.is_sign_positive());
        assert!(s.revolutions[0].passing[0].is_sign_positive());
    }
}
