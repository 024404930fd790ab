//! The reduced-order crusher's responses as functions of its state and inputs: power,
//! pressure, crushing force and the chamber's residence time, each a power law in the
//! hold-up M, the eccentric speed N and the CSS about a reference operating point,
//!
//!   y = y₀ + c (M / M_ref)^a (N / N_ref)^b (CSS / CSS_ref)^g,
//!
//! with y₀ the response of the empty machine. Approximation, named: the form is the simplest
//! that is monotone in each argument and is fitted by linear least squares in logarithms; the
//! dynamic cone-crusher models with a chamber-level state make power and pressure rise with
//! the level in the same way, and Whiten–Andersen-type models make them fall as the CSS
//! opens. It is an interpolation of the DEM between its design points, no more.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The reference operating point the power laws are written about.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Hold-up, kg.
    pub holdup_kg: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// Closed-side setting, m.
    pub css_m: f64,
}

/// One response's power law (units of y₀ and c: those of the response, SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerLaw {
    /// y₀: the empty machine's value.
    pub empty: f64,
    /// c: the rise above y₀ at the reference point.
    pub coefficient: f64,
    /// a: exponent of the hold-up.
    pub holdup_exponent: f64,
    /// b: exponent of the speed.
    pub speed_exponent: f64,
    /// g: exponent of the CSS.
    pub css_exponent: f64,
}

/// One observation for a fit: hold-up (kg), speed (rpm), CSS (m) and the response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Hold-up, kg.
    pub holdup_kg: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// CSS, m.
    pub css_m: f64,
    /// The response, SI.
    pub value: f64,
}

impl PowerLaw {
    /// The response at hold-up `m` (kg), speed `n` (rpm) and CSS `css` (m). An empty
    /// chamber (m = 0) gives y₀ whatever a is.
    pub fn at(&self, r: &Reference, m: f64, n: f64, css: f64) -> f64 {
        if m <= 0.0 && self.holdup_exponent > 0.0 {
            return self.empty;
        }
        let x = (m / r.holdup_kg).max(0.0);
        self.empty
            + self.coefficient
                * x.powf(self.holdup_exponent)
                * (n / r.speed_rpm).powf(self.speed_exponent)
                * (css / r.css_m).powf(self.css_exponent)
    }

    /// Least-squares fit of c, a, b, g in logarithms to `obs` above `empty`. An exponent
    /// whose argument does not vary among the observations is held at 0 (it cannot be
    /// told), and `fit_holdup` false holds a at 0 (the residence time's law). Observations at
    /// or below y₀ are refused: a power law cannot pass through them.
    pub fn fit(
        r: &Reference,
        empty: f64,
        obs: &[Observation],
        fit_holdup: bool,
    ) -> Result<Self, String> {
        if obs.is_empty() {
            return Err("no observations to fit".into());
        }
        if let Some(o) = obs
            .iter()
            .find(|o| !o.value.is_finite() || o.value <= empty)
        {
            return Err(format!(
                "an observation ({o:?}) is not above the empty machine's {empty}"
            ));
        }
        let logs = |f: &dyn Fn(&Observation) -> f64| -> Vec<f64> { obs.iter().map(f).collect() };
        let lm = logs(&|o| (o.holdup_kg / r.holdup_kg).ln());
        let ln = logs(&|o| (o.speed_rpm / r.speed_rpm).ln());
        let lc = logs(&|o| (o.css_m / r.css_m).ln());
        let varies = |v: &[f64]| v.iter().any(|x| (x - v[0]).abs() > 1e-9);
        let mut cols: Vec<(usize, &Vec<f64>)> = Vec::new();
        if fit_holdup && varies(&lm) {
            cols.push((0, &lm));
        }
        if varies(&ln) {
            cols.push((1, &ln));
        }
        if varies(&lc) {
            cols.push((2, &lc));
        }
        if obs.len() < cols.len() + 1 {
            return Err(format!(
                "{} observations cannot fit {} parameters",
                obs.len(),
                cols.len() + 1
            ));
        }
        let a = DMatrix::from_fn(obs.len(), cols.len() + 1, |i, j| {
            if j == 0 {
                1.0
            } else {
                cols[j - 1].1[i]
            }
        });
        let y = DVector::from_iterator(obs.len(), obs.iter().map(|o| (o.value - empty).ln()));
        let sol = a
            .clone()
            .svd(true, true)
            .solve(&y, 1e-12)
            .map_err(|e| format!("the least-squares fit failed: {e}"))?;
        let mut exps = [0.0; 3];
        for (j, (which, _)) in cols.iter().enumerate() {
            exps[*which] = sol[j + 1];
        }
        Ok(PowerLaw {
            empty,
            coefficient: sol[0].exp(),
            holdup_exponent: exps[0],
            speed_exponent: exps[1],
            css_exponent: exps[2],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_recovers_the_power_law_it_was_given() {
        let r = Reference {
            holdup_kg: 10.0,
            speed_rpm: 600.0,
            css_m: 0.007,
        };
        let truth = PowerLaw {
            empty: 0.5,
            coefficient: 3.0,
            holdup_exponent: 1.2,
            speed_exponent: 0.8,
            css_exponent: -0.6,
        };
        let mut obs = Vec::new();
        for m in [5.0, 10.0, 20.0] {
            for n in [400.0, 600.0, 800.0] {
                for c in [0.005, 0.007, 0.009] {
                    obs.push(Observation {
                        holdup_kg: m,
                        speed_rpm: n,
                        css_m: c,
                        value: truth.at(&r, m, n, c),
                    });
                }
            }
        }
        let fit = PowerLaw::fit(&r, 0.5, &obs, true).unwrap();
        for (a, b) in [
            (fit.coefficient, truth.coefficient),
            (fit.holdup_exponent, truth.holdup_exponent),
            (fit.speed_exponent, truth.speed_exponent),
            (fit.css_exponent, truth.css_exponent),
        ] {
            assert!((a - b).abs() < 1e-10, "{a} against {b}");
        }
        // A speed that never varies cannot be told: its exponent is held at 0.
        let one_speed: Vec<Observation> = obs
            .iter()
            .copied()
            .filter(|o| o.speed_rpm == 600.0)
            .collect();
        let f = PowerLaw::fit(&r, 0.5, &one_speed, true).unwrap();
        assert_eq!(f.speed_exponent, 0.0);
        assert!((f.css_exponent - truth.css_exponent).abs() < 1e-10);
        // A value at the empty machine's is refused.
        let mut bad = obs.clone();
        bad[0].value = 0.5;
        assert!(PowerLaw::fit(&r, 0.5, &bad, true).is_err());
        assert_eq!(truth.at(&r, 0.0, 600.0, 0.007), 0.5);
    }
}
