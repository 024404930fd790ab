//! The FMU's fast fidelity: the reduced-order crusher of a calibration file
//! ([`crate::surrogate`]) behind the same inputs and outputs as the DEM. Inputs are held
//! over each communication step, whose exact solution the surrogate takes in one step; an
//! input outside the calibrated range gives one warning per excursion, naming the input and
//! the range. Engineering units at this boundary, as the FMU declares them.

use crate::crusher::scene::Scene;
use crate::crusher::sim::Outputs;
use crate::surrogate::calibration::{feed_passing, Calibration};
use crate::surrogate::{Inputs, Surrogate};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The calibration a scene file ships with: `NAME.calibration.json` beside `NAME.json`.
pub fn default_calibration(scene: &str) -> String {
    let stem = scene.strip_suffix(".json").unwrap_or(scene);
    format!("{stem}.calibration.json")
}

/// The reduced-order crusher as the FMU steps it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FastPlant {
    surrogate: Surrogate,
    calibration: Calibration,
    inputs: Inputs,
    /// The scene's feed at the FMU's sieves (what `feedPsd` all zeros means).
    scene_feed: Vec<f64>,
    /// Time on the plant's own clock, s.
    time_s: f64,
    /// Which inputs (CSS, speed, feed) were outside their ranges at the last check.
    outside: [bool; 3],
    /// Drive efficiency, no-load power (kW) and the scene's speed (rpm), for the motor power.
    drive: (f64, f64, f64),
}

impl FastPlant {
    /// The plant of the calibration at `path` for `scene` (with the FMU's settings applied)
    /// reporting at `sieves_mm`, with the feed's passing curve `feed_psd` (all zeros: the
    /// scene's feed).
    pub fn new(
        path: &Path,
        scene: &Scene,
        sieves_mm: &[f64],
        feed_psd: &[f64],
    ) -> Result<Self, String> {
        let calibration = Calibration::read(path).map_err(|e| format!("calibration: {e}"))?;
        let surrogate = calibration.surrogate_for(scene, sieves_mm)?;
        let scene_feed = feed_passing(scene, sieves_mm);
        let passing = if feed_psd.iter().all(|&p| p == 0.0) {
            scene_feed.clone()
        } else {
            feed_psd.to_vec()
        };
        let m = &scene.machine;
        Ok(FastPlant {
            surrogate,
            calibration,
            inputs: Inputs {
                css_m: scene.css_mm * 1e-3,
                speed_rpm: scene.eccentric_speed_rpm,
                feed_kg_s: scene.feed.rate_tph / 3.6,
                feed_passing: passing,
            },
            scene_feed,
            time_s: 0.0,
            outside: [false; 3],
            drive: (
                m.drive_efficiency,
                m.no_load_power_kw,
                scene.eccentric_speed_rpm,
            ),
        })
    }

    /// CSS, mm.
    pub fn css_mm(&self) -> f64 {
        self.inputs.css_m * 1e3
    }
    /// Eccentric speed, rpm.
    pub fn speed_rpm(&self) -> f64 {
        self.inputs.speed_rpm
    }
    /// Feed rate, t/h.
    pub fn feed_tph(&self) -> f64 {
        self.inputs.feed_kg_s * 3.6
    }
    /// Set the CSS, mm (checked against the machine by the caller).
    pub fn set_css_mm(&mut self, v: f64) {
        self.inputs.css_m = v * 1e-3;
    }
    /// Set the speed, rpm.
    pub fn set_speed_rpm(&mut self, v: f64) -> Result<(), String> {
        if !(v.is_finite() && (0.0..=3000.0).contains(&v)) {
            return Err(format!("eccentric speed must be 0 to 3000 rpm, got {v}"));
        }
        self.inputs.speed_rpm = v;
        Ok(())
    }
    /// Set the feed rate, t/h.
    pub fn set_feed_tph(&mut self, v: f64) -> Result<(), String> {
        if !(v.is_finite() && (0.0..=1.0e5).contains(&v)) {
            return Err(format!("feed rate must be 0 to 100000 t/h, got {v}"));
        }
        self.inputs.feed_kg_s = v / 3.6;
        Ok(())
    }
    /// Feed the passing curve `x` at the FMU's sieves, or the scene's feed for all zeros.
    pub fn set_feed_passing(&mut self, x: &[f64]) -> Result<(), String> {
        if x.iter().all(|&p| p == 0.0) {
            self.inputs.feed_passing = self.scene_feed.clone();
            return Ok(());
        }
        crate::crusher::feed_psd::check_passing(x)?;
        self.inputs.feed_passing = x.to_vec();
        Ok(())
    }

    /// Product since the start, kg.
    pub fn product_kg(&self) -> f64 {
        self.surrogate.state.product_kg
    }
    /// Product since the start passing each sieve, kg.
    pub fn product_passing_kg(&self) -> Vec<f64> {
        self.surrogate.state.product_passing_kg.clone()
    }
    /// Feed waiting for room, kg.
    pub fn feed_queued_kg(&self) -> f64 {
        self.surrogate.state.chamber.queued()
    }
    /// Whether the last step's feed waited for room.
    pub fn choked(&self) -> bool {
        self.surrogate.state.outputs.choked
    }

    /// The inputs outside the calibrated ranges now that were not at the last check, in
    /// words; the flags follow the inputs, so an excursion is reported once.
    fn excursions(&mut self) -> Vec<String> {
        let checks = self.calibration.model.ranges.check(&self.inputs);
        let mut said = Vec::new();
        for (k, c) in checks.into_iter().enumerate() {
            if c.outside && !self.outside[k] {
                said.push(format!(
                    "{} {:.4} {u} is outside the calibrated {:.4} to {:.4} {u}: the \
                     surrogate extrapolates",
                    c.name,
                    c.value,
                    c.min,
                    c.max,
                    u = c.unit
                ));
            }
            self.outside[k] = c.outside;
        }
        said
    }

    /// Step to `t` s on the plant's clock with the inputs held; the warnings of inputs that
    /// left their calibrated ranges.
    pub fn advance_to(&mut self, t: f64) -> Result<Vec<String>, String> {
        let said = self.excursions();
        let h = t - self.time_s;
        if h > 0.0 {
            self.surrogate.step(&self.inputs, h)?;
            self.time_s = t;
        }
        Ok(said)
    }

    /// The FMU's outputs (the motor's power) and the mantle power, kW.
    pub fn outputs(&self) -> (Outputs, f64) {
        let o = &self.surrogate.state.outputs;
        let mantle = o.mantle_power_w * 1e-3;
        let (eff, no_load, nominal) = self.drive;
        let speed = if nominal > 0.0 {
            self.inputs.speed_rpm / nominal
        } else {
            0.0
        };
        let out = Outputs {
            power_kw: mantle / eff + no_load * speed,
            pressure_mpa: o.pressure_pa * 1e-6,
            crushing_force_kn: o.crushing_force_n * 1e-3,
            throughput_tph: o.throughput_kg_s * 3.6,
            p80_mm: o.p80_m * 1e3,
            holdup_kg: o.holdup_kg,
            passing: o.psd.clone(),
        };
        (out, mantle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenes_calibration_is_named_after_it() {
        assert_eq!(
            default_calibration("lab-crusher.json"),
            "lab-crusher.calibration.json"
        );
        assert_eq!(default_calibration("/a/b/x"), "/a/b/x.calibration.json");
    }
}
