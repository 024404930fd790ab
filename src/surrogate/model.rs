//! The reduced-order crusher: a calibration (what was fitted to the scene's DEM), a grid of
//! size classes from the sieves asked for, and a state (the chamber, the product so far)
//! that is cloned, serialized and restored whole. [`Surrogate::step`] advances it by one
//! communication step with the inputs held. Inside SI; speed in rpm as at the FMU.

use super::breakage::{
    breakage_matrix, crush, fractions_of_passing, passing_masses, BreakageParams, Classes,
};
use super::chamber::Chamber;
use super::response::{PowerLaw, Reference};
use serde::{Deserialize, Serialize};

/// The range of one input over the calibration's design points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Range {
    /// Whether `x` lies in the range (with a relative slack of 1e-9 for round trips).
    pub fn contains(&self, x: f64) -> bool {
        let slack = 1e-9 * self.max.abs().max(self.min.abs());
        x >= self.min - slack && x <= self.max + slack
    }
}

/// The inputs' ranges the calibration covers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ranges {
    /// CSS, m.
    pub css_m: Range,
    /// Eccentric speed, rpm.
    pub speed_rpm: Range,
    /// Feed rate, kg/s.
    pub feed_kg_s: Range,
}

/// One input against its calibrated range, in the FMU's name and units (mm, rpm, t/h).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Check {
    /// The input's name in modelDescription.xml.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// The calibrated range's ends.
    pub min: f64,
    /// The calibrated range's ends.
    pub max: f64,
    /// The unit.
    pub unit: &'static str,
    /// Whether the value lies outside the range.
    pub outside: bool,
}

impl Ranges {
    /// The CSS, speed and feed of `i` against their ranges.
    pub fn check(&self, i: &Inputs) -> [Check; 3] {
        let one = |name, x: f64, r: Range, scale: f64, unit| Check {
            name,
            value: x * scale,
            min: r.min * scale,
            max: r.max * scale,
            unit,
            outside: !r.contains(x),
        };
        [
            one("css", i.css_m, self.css_m, 1e3, "mm"),
            one("eccentricSpeed", i.speed_rpm, self.speed_rpm, 1.0, "rpm"),
            one("feedRate", i.feed_kg_s, self.feed_kg_s, 3.6, "t/h"),
        ]
    }
}

/// What the surrogate was fitted to be: every parameter of the reduced-order crusher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// The operating point the power laws are written about.
    pub reference: Reference,
    /// Residence time τ of the chamber, s (its hold-up exponent is 0, its y₀ 0).
    pub residence_s: PowerLaw,
    /// The most the chamber holds, kg (the DEM's largest hold-up, choked or not).
    pub max_holdup_kg: f64,
    /// Classification and breakage.
    pub breakage: BreakageParams,
    /// Mantle power, W.
    pub mantle_power_w: PowerLaw,
    /// Hydrostatic pressure, Pa.
    pub pressure_pa: PowerLaw,
    /// Crushing force, N.
    pub crushing_force_n: PowerLaw,
    /// The inputs' calibrated ranges.
    pub ranges: Ranges,
    /// The transient beyond the steady fit (`super::transient`); a calibration without it
    /// has one well-mixed stage and a CSS that moves at once.
    #[serde(default)]
    pub transient: Transient,
}

/// How the crusher moves between steady states: the stages of its chamber, fitted to the
/// DEM's step runs, and the rate its CSS moves at, the DEM machine's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transient {
    /// Equal well-mixed stages the residence time is split into (1 to
    /// [`super::chamber::MAX_STAGES`]).
    pub stages: usize,
    /// The rate the CSS moves at toward a new setting, m/s (`None`: at once), from the DEM
    /// machine's setting rate and the mantle's offset per mm of CSS.
    pub css_rate_m_s: Option<f64>,
}

impl Default for Transient {
    fn default() -> Self {
        Transient {
            stages: 1,
            css_rate_m_s: None,
        }
    }
}

impl Model {
    /// Check that every parameter is usable.
    pub fn validate(&self) -> Result<(), String> {
        self.breakage.validate()?;
        let r = &self.reference;
        if !(r.holdup_kg > 0.0 && r.speed_rpm > 0.0 && r.css_m > 0.0) {
            return Err(format!("the reference point must be positive, got {r:?}"));
        }
        if !(self.max_holdup_kg > 0.0 && self.max_holdup_kg.is_finite()) {
            return Err(format!(
                "max_holdup_kg must be positive, got {}",
                self.max_holdup_kg
            ));
        }
        let c = self.residence_s.coefficient;
        if self.residence_s.holdup_exponent != 0.0 || c.is_nan() || c <= 0.0 {
            return Err(
                "the residence time needs a positive coefficient and no hold-up exponent".into(),
            );
        }
        let t = &self.transient;
        if !(1..=super::chamber::MAX_STAGES).contains(&t.stages) {
            return Err(format!(
                "transient.stages must be 1 to {}, got {}",
                super::chamber::MAX_STAGES,
                t.stages
            ));
        }
        if let Some(r) = t.css_rate_m_s {
            if !(r > 0.0 && r.is_finite()) {
                return Err(format!("transient.css_rate_m_s must be positive, got {r}"));
            }
        }
        Ok(())
    }
}

/// The inputs over one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// CSS, m.
    pub css_m: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// Feed rate, kg/s.
    pub feed_kg_s: f64,
    /// The feed's cumulative passing fraction at each sieve (increasing sieves).
    pub feed_passing: Vec<f64>,
}

/// The outputs after a step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// Mantle power, W.
    pub mantle_power_w: f64,
    /// Hydrostatic pressure, Pa.
    pub pressure_pa: f64,
    /// Crushing force, N.
    pub crushing_force_n: f64,
    /// Product rate over the step, kg/s.
    pub throughput_kg_s: f64,
    /// 80 % passing size of the step's product, m (0 without product).
    pub p80_m: f64,
    /// Cumulative passing of the step's product at each sieve (zeros without product).
    pub psd: Vec<f64>,
    /// Hold-up at the end of the step, kg.
    pub holdup_kg: f64,
    /// CSS at the end of the step, m (moving toward the input at the CSS rate).
    #[serde(default)]
    pub css_m: f64,
    /// Feed waiting for room, kg.
    pub queued_kg: f64,
    /// Feed waited for room during the step.
    pub choked: bool,
}

/// The whole state: restoring it and stepping again repeats the steps exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Simulated time, s.
    pub time_s: f64,
    /// The chamber.
    pub chamber: Chamber,
    /// The CSS the mantle stands at, m (`None` before the first step: it starts at the
    /// first step's input).
    #[serde(default)]
    pub css_m: Option<f64>,
    /// Feed offered since the start, kg.
    pub fed_kg: f64,
    /// Product since the start, kg.
    pub product_kg: f64,
    /// Product since the start passing each sieve, kg.
    pub product_passing_kg: Vec<f64>,
    /// The last step's outputs.
    pub outputs: Outputs,
}

impl State {
    /// Fed less product, hold-up and queue, kg: 0 to rounding.
    pub fn mass_balance_error_kg(&self) -> f64 {
        self.fed_kg - (self.product_kg + self.chamber.holdup() + self.chamber.queued())
    }
}

/// The reduced-order crusher.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Surrogate {
    /// The fitted parameters.
    pub model: Model,
    /// Sieves of the PSD and of the feed's passing curve, m (increasing).
    pub sieves_m: Vec<f64>,
    /// The size classes (coarsest first).
    pub classes: Classes,
    breakage: Vec<Vec<f64>>,
    /// The state.
    pub state: State,
}

impl Surrogate {
    /// An empty crusher of `model` reporting at `sieves_m` (m), with feed up to `top_m`.
    pub fn new(model: Model, sieves_m: &[f64], top_m: f64) -> Result<Self, String> {
        model.validate()?;
        let classes = Classes::from_sieves(sieves_m, top_m)?;
        let breakage = breakage_matrix(&classes, &model.breakage);
        let n = classes.len();
        let stages = model.transient.stages;
        Ok(Surrogate {
            model,
            sieves_m: sieves_m.to_vec(),
            breakage,
            state: State {
                time_s: 0.0,
                chamber: Chamber::empty(n, stages),
                css_m: None,
                fed_kg: 0.0,
                product_kg: 0.0,
                product_passing_kg: vec![0.0; sieves_m.len()],
                outputs: Outputs {
                    psd: vec![0.0; sieves_m.len()],
                    ..Outputs::default()
                },
            },
            classes,
        })
    }

    /// The feed's mass fraction per class (coarsest first) from its cumulative passing at
    /// the sieves.
    fn feed_fractions(&self, passing: &[f64]) -> Result<Vec<f64>, String> {
        let n = self.sieves_m.len();
        if passing.len() != n {
            return Err(format!(
                "the feed's passing curve has {} values for {n} sieves",
                passing.len()
            ));
        }
        crate::crusher::feed_psd::check_passing(passing)?;
        Ok(fractions_of_passing(passing))
    }

    /// Advance by `time_s` s in steps of `step_s` (their number rounded, at least one) with
    /// `inputs` held; returns the number of steps.
    pub fn run(&mut self, inputs: &Inputs, time_s: f64, step_s: f64) -> Result<u64, String> {
        let steps = (time_s / step_s).round().max(1.0) as u64;
        for _ in 0..steps {
            self.step(inputs, step_s)?;
        }
        Ok(steps)
    }

    /// Advance by `h` s with `inputs` held.
    pub fn step(&mut self, inputs: &Inputs, h: f64) -> Result<&Outputs, String> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!("the step must be positive, got {h} s"));
        }
        if !(inputs.css_m > 0.0 && inputs.speed_rpm >= 0.0 && inputs.feed_kg_s >= 0.0) {
            return Err(format!("inputs out of range: {inputs:?}"));
        }
        let fractions = self.feed_fractions(&inputs.feed_passing)?;
        let feed: Vec<f64> = fractions.iter().map(|x| x * inputs.feed_kg_s).collect();
        let m = &self.model;
        let from = self.state.css_m.unwrap_or(inputs.css_m);
        let (css_mean, css_end) = css_motion(from, inputs.css_m, m.transient.css_rate_m_s, h);
        let tau = if inputs.speed_rpm > 0.0 {
            m.residence_s
                .at(&m.reference, 1.0, inputs.speed_rpm, css_mean)
        } else {
            f64::INFINITY
        };
        let before = self.state.chamber.queued();
        let flow = self.state.chamber.step(&feed, tau, m.max_holdup_kg, h);
        let discharged: f64 = flow.discharged_kg.iter().sum();
        let product = crush(
            &self.classes,
            &self.breakage,
            &m.breakage,
            css_mean,
            &flow.discharged_kg,
        )?;
        // Cumulative passing at the sieves, finest class upward.
        let n = self.sieves_m.len();
        let passing_kg = passing_masses(&product, n);
        let st = &mut self.state;
        st.time_s += h;
        st.css_m = Some(css_end);
        st.fed_kg += inputs.feed_kg_s * h;
        st.product_kg += discharged;
        for (total, x) in st.product_passing_kg.iter_mut().zip(&passing_kg) {
            *total += x;
        }
        let holdup = st.chamber.holdup();
        let (speed, css) = (inputs.speed_rpm, css_end);
        let psd: Vec<f64> = if discharged > 0.0 {
            passing_kg
                .iter()
                .map(|x| (x / discharged).min(1.0))
                .collect()
        } else {
            vec![0.0; n]
        };
        st.outputs = Outputs {
            mantle_power_w: m.mantle_power_w.at(&m.reference, holdup, speed, css),
            pressure_pa: m.pressure_pa.at(&m.reference, holdup, speed, css),
            crushing_force_n: m.crushing_force_n.at(&m.reference, holdup, speed, css),
            throughput_kg_s: discharged / h,
            p80_m: if discharged > 0.0 {
                p80(&self.sieves_m, &psd, self.classes.upper[0])
            } else {
                0.0
            },
            psd,
            holdup_kg: holdup,
            css_m: css_end,
            queued_kg: st.chamber.queued(),
            choked: before > 0.0 || st.chamber.queued() > 0.0,
        };
        Ok(&self.state.outputs)
    }
}

/// The mean and the end of the CSS (m) over a step of `h` s that moves it from `from` toward
/// `to` at `rate` (m/s; `None`: at once). Approximation, named: the chamber's residence
/// time and classification over the step are taken at the mean CSS.
fn css_motion(from: f64, to: f64, rate: Option<f64>, h: f64) -> (f64, f64) {
    let Some(r) = rate else {
        return (to, to);
    };
    let gap = to - from;
    let reach = gap.abs() / r;
    if reach <= h {
        // A ramp over `reach`, then held at `to`.
        let mean = to - 0.5 * gap * reach / h;
        (mean, to)
    } else {
        let moved = gap.signum() * r * h;
        (from + 0.5 * moved, from + moved)
    }
}

/// The size (m) that 80 % passes, interpolated linearly in log size between the sieves (and
/// up to `top` above the largest; from half the smallest sieve below it).
fn p80(sieves: &[f64], psd: &[f64], top: f64) -> f64 {
    let mut x0 = 0.5 * sieves[0];
    let mut y0 = 0.0;
    for (&x, &y) in sieves
        .iter()
        .chain([top].iter())
        .zip(psd.iter().chain([1.0].iter()))
    {
        if y >= 0.8 {
            if y <= y0 {
                return x;
            }
            let t = (0.8 - y0) / (y - y0);
            return (x0.ln() + t * (x.ln() - x0.ln())).exp();
        }
        x0 = x;
        y0 = y;
    }
    top
}
