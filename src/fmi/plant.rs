//! What the FMU steps: the DEM crusher or the reduced-order one (`fidelity`), behind one set of
//! calls, so that the state machine, the variables and the state functions are the same for
//! both.

use super::fast::FastPlant;
use crate::crusher::sim::{Crusher, Outputs};
use serde::{Deserialize, Serialize};

/// The FMU's plant.
#[derive(Clone, Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)]
pub enum Plant {
    /// The DEM crusher.
    Dem(Crusher),
    /// The reduced-order crusher of a calibration.
    Fast(FastPlant),
}

impl Plant {
    /// CSS, mm.
    pub fn css_mm(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.css_mm(),
            Plant::Fast(f) => f.css_mm(),
        }
    }
    /// Eccentric speed, rpm.
    pub fn speed_rpm(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.speed_rpm(),
            Plant::Fast(f) => f.speed_rpm(),
        }
    }
    /// Feed rate, t/h.
    pub fn feed_tph(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.feed_tph(),
            Plant::Fast(f) => f.feed_tph(),
        }
    }
    /// Set the CSS, mm (the DEM checks it against the mantle's travel).
    pub fn set_css_mm(&mut self, v: f64) -> Result<(), String> {
        match self {
            Plant::Dem(c) => c.set_css_mm(v),
            Plant::Fast(f) => {
                f.set_css_mm(v);
                Ok(())
            }
        }
    }
    /// Set the eccentric speed, rpm.
    pub fn set_speed_rpm(&mut self, v: f64) -> Result<(), String> {
        match self {
            Plant::Dem(c) => c.set_speed_rpm(v),
            Plant::Fast(f) => f.set_speed_rpm(v),
        }
    }
    /// Set the feed rate, t/h.
    pub fn set_feed_tph(&mut self, v: f64) -> Result<(), String> {
        match self {
            Plant::Dem(c) => c.set_feed_tph(v),
            Plant::Fast(f) => f.set_feed_tph(v),
        }
    }
    /// Feed the passing curve `x` at `sieves_mm` (all zeros: the scene's own feed).
    pub fn set_feed_passing(&mut self, sieves_mm: &[f64], x: &[f64]) -> Result<(), String> {
        match self {
            Plant::Dem(c) if x.iter().all(|&p| p == 0.0) => {
                c.reset_feed_sizes();
                Ok(())
            }
            Plant::Dem(c) => c.set_feed_passing(sieves_mm, x),
            Plant::Fast(f) => f.set_feed_passing(x),
        }
    }
    /// Product since the start, kg.
    pub fn product_kg(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.product_kg,
            Plant::Fast(f) => f.product_kg(),
        }
    }
    /// Product since the start passing each sieve, kg.
    pub fn product_passing_kg(&self) -> Vec<f64> {
        match self {
            Plant::Dem(c) => c.product_passing_kg(),
            Plant::Fast(f) => f.product_passing_kg(),
        }
    }
    /// Feed not yet in the chamber, kg.
    pub fn feed_queued_kg(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.feed_queued_kg(),
            Plant::Fast(f) => f.feed_queued_kg(),
        }
    }
    /// Rock that left other than by the outlet, kg (none in the reduced-order crusher).
    pub fn lost_kg(&self) -> f64 {
        match self {
            Plant::Dem(c) => c.lost_kg,
            Plant::Fast(_) => 0.0,
        }
    }
    /// Whether the feed is choked.
    pub fn choked(&self) -> bool {
        match self {
            Plant::Dem(c) => c.choked(),
            Plant::Fast(f) => f.choked(),
        }
    }
    /// Step to `t` s on the plant's clock; the warnings the step gives.
    pub fn advance_to(&mut self, t: f64) -> Result<Vec<String>, String> {
        match self {
            Plant::Dem(c) => c.advance_to(t).map(|_| Vec::new()),
            Plant::Fast(f) => f.advance_to(t),
        }
    }
    /// The FMU's outputs (the motor's power; the hold-up at the end of the step) and the
    /// mantle power, kW.
    pub fn outputs(&self) -> (Outputs, f64) {
        match self {
            Plant::Dem(c) => {
                let mut o = c.outputs();
                let mantle = o.power_kw;
                o.power_kw = c.motor_power_kw(o.power_kw);
                // The hold-up is the chamber's at the end of the step (as declared), not the
                // revolution's.
                o.holdup_kg = c.holdup_kg();
                (o, mantle)
            }
            Plant::Fast(f) => f.outputs(),
        }
    }
    /// The DEM crusher, where it is one.
    pub fn dem(&self) -> Option<&Crusher> {
        match self {
            Plant::Dem(c) => Some(c),
            Plant::Fast(_) => None,
        }
    }
    /// The DEM crusher, mutable, where it is one.
    pub fn dem_mut(&mut self) -> Option<&mut Crusher> {
        match self {
            Plant::Dem(c) => Some(c),
            Plant::Fast(_) => None,
        }
    }
}
