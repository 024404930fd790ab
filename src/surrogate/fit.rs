//! Fitting the reduced-order crusher to DEM design points. Each point is one steady DEM run
//! (its revolution-averaged responses). At steady state the well-mixed chamber discharges
//! the feed's own sizes at the feed's rate, so
//!
//! - the residence time of each point is its hold-up over its throughput, τ = M / Q, and its
//!   power law in speed and CSS is fitted in logarithms;
//! - power, pressure and crushing force are fitted as power laws in the point's hold-up,
//!   speed and CSS above the empty machine's values;
//! - classification and breakage (K1/CSS, K2/CSS, K3, t10, dust fraction) are fitted by Nelder–Mead to the
//!   points' product PSDs, each predicted as Whiten's transfer of its feed.
//!
//! Sizes in m, masses in kg, rates in kg/s, power in W, pressure in Pa, force in N.

use super::breakage::{
    breakage_matrix, crush, fractions_of_passing, passing_masses, BreakageParams, Classes,
};
use super::model::{Model, Range, Ranges};
use super::response::{Observation, PowerLaw, Reference};
use serde::{Deserialize, Serialize};

/// One DEM design point's inputs and steady responses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemPoint {
    /// CSS, m.
    pub css_m: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// Feed rate, kg/s.
    pub feed_kg_s: f64,
    /// The feed's cumulative passing at the sieves.
    pub feed_passing: Vec<f64>,
    /// Hold-up, kg.
    pub holdup_kg: f64,
    /// Product rate, kg/s.
    pub throughput_kg_s: f64,
    /// Mantle power, W.
    pub mantle_power_w: f64,
    /// Hydrostatic pressure, Pa.
    pub pressure_pa: f64,
    /// Crushing force, N.
    pub crushing_force_n: f64,
    /// The product's cumulative passing at the sieves.
    pub product_passing: Vec<f64>,
}

/// The empty machine's responses (the y₀ of the power laws).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmptyMachine {
    /// Mantle power, W.
    pub mantle_power_w: f64,
    /// Hydrostatic pressure, Pa.
    pub pressure_pa: f64,
    /// Crushing force, N.
    pub crushing_force_n: f64,
}

/// How far the fitted model is from each design point (model − DEM).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Residence time, relative.
    pub residence_rel: f64,
    /// Mantle power, relative (absolute W where the DEM's is 0).
    pub mantle_power_rel: f64,
    /// Pressure, relative.
    pub pressure_rel: f64,
    /// Crushing force, relative.
    pub crushing_force_rel: f64,
    /// Largest difference of the product's passing fraction over the sieves.
    pub psd_max_abs: f64,
}

/// Nelder–Mead minimisation of `f` from `x0` with initial steps `step`: the simplex is
/// reflected, expanded, contracted and shrunk (the standard coefficients 1, 2, ½, ½) until
/// its values differ by less than `tol` or `iterations` pass. Returns the best point and its
/// value.
pub fn nelder_mead(
    f: impl Fn(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    tol: f64,
    iterations: usize,
) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = (0..=n)
        .map(|k| {
            let mut x = x0.to_vec();
            if k > 0 {
                x[k - 1] += step;
            }
            let v = f(&x);
            (x, v)
        })
        .collect();
    let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    for _ in 0..iterations {
        simplex.sort_by(|a, b| key(a.1).total_cmp(&key(b.1)));
        if (key(simplex[n].1) - key(simplex[0].1)).abs() < tol {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|d| simplex[..n].iter().map(|p| p.0[d]).sum::<f64>() / n as f64)
            .collect();
        let towards = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|d| centroid[d] + t * (simplex[n].0[d] - centroid[d]))
                .collect()
        };
        let xr = towards(-1.0);
        let fr = key(f(&xr));
        if fr < key(simplex[0].1) {
            let xe = towards(-2.0);
            let fe = key(f(&xe));
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < key(simplex[n - 1].1) {
            simplex[n] = (xr, fr);
        } else {
            let xc = towards(0.5);
            let fc = key(f(&xc));
            if fc < key(simplex[n].1) {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = (0..n).map(|d| best[d] + 0.5 * (p.0[d] - best[d])).collect();
                    let v = key(f(&x));
                    *p = (x, v);
                }
            }
        }
    }
    simplex.sort_by(|a, b| key(a.1).total_cmp(&key(b.1)));
    simplex.swap_remove(0)
}

/// The bounds the breakage fit keeps to, each (low, high): K1/CSS, K2/CSS − K1/CSS, K3, t10
/// and the dust fraction. The first three widen the data sheet's ranges for cone crushers (K1
/// 0.5–0.95 CSS, K2 1.7–3.5 CSS, K3 about 2.3) by about half a range each way, so that a
/// sparse DEM PSD cannot pull the fit to a degenerate curve (K3 in the thousands); t10 reaches
/// down to the coarse fragments of rocks of a few cells, and the dust fraction takes the
/// crumbled cells' fines, which a power law alone cannot put below a gap.
pub const BREAKAGE_BOUNDS: [(f64, f64); 5] =
    [(0.3, 1.5), (0.2, 4.0), (0.5, 8.0), (0.001, 0.9), (0.0, 0.5)];

/// `x` in (lo, hi) from the unbounded `t` (a logistic map), and back.
fn bounded(t: f64, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) / (1.0 + (-t).exp())
}
fn unbounded(x: f64, (lo, hi): (f64, f64)) -> f64 {
    let u = (x - lo) / (hi - lo);
    (u / (1.0 - u)).ln()
}

/// The breakage parameters of the unbounded vector θ, each within [`BREAKAGE_BOUNDS`], with
/// the dust at `dust_size_m`.
fn breakage_of(t: &[f64], dust_size_m: Option<f64>) -> BreakageParams {
    let b = BREAKAGE_BOUNDS;
    let k1 = bounded(t[0], b[0]);
    BreakageParams {
        k1_per_css: k1,
        k2_per_css: k1 + bounded(t[1], b[1]),
        k3: bounded(t[2], b[2]),
        t10: bounded(t[3], b[3]),
        dust_fraction: bounded(t[4], b[4]),
        dust_size_m,
    }
}

/// The product's passing at the sieves predicted for `p`'s feed with breakage `b`.
fn predicted_psd(classes: &Classes, p: &DemPoint, b: &BreakageParams) -> Option<Vec<f64>> {
    let m = breakage_matrix(classes, b);
    let feed = fractions_of_passing(&p.feed_passing);
    let prod = crush(classes, &m, b, p.css_m, &feed).ok()?;
    Some(passing_masses(&prod, p.feed_passing.len()))
}

/// Fit the whole model to `points` (each steady, with product) with the empty machine
/// `empty`, the sieves (m, increasing) and top size (m) of their PSDs, the chamber's
/// capacity `max_holdup_kg` and the size the DEM reports its fines at (m; `None`: the finest
/// class). Returns the model and each point's residual.
pub fn fit(
    points: &[DemPoint],
    empty: &EmptyMachine,
    sieves_m: &[f64],
    top_m: f64,
    max_holdup_kg: f64,
    dust_size_m: Option<f64>,
) -> Result<(Model, Vec<Residual>), String> {
    if points.is_empty() {
        return Err("no design points to fit".into());
    }
    if let Some(p) = points
        .iter()
        .find(|p| !(p.throughput_kg_s > 0.0 && p.holdup_kg > 0.0))
    {
        return Err(format!(
            "a design point (CSS {} mm, {} rpm, {} kg/s) has no product or no hold-up: run it \
             longer",
            p.css_m * 1e3,
            p.speed_rpm,
            p.feed_kg_s
        ));
    }
    let geo = |f: &dyn Fn(&DemPoint) -> f64| {
        (points.iter().map(|p| f(p).ln()).sum::<f64>() / points.len() as f64).exp()
    };
    let reference = Reference {
        holdup_kg: geo(&|p| p.holdup_kg),
        speed_rpm: geo(&|p| p.speed_rpm),
        css_m: geo(&|p| p.css_m),
    };
    let obs = |value: &dyn Fn(&DemPoint) -> f64| -> Vec<Observation> {
        points
            .iter()
            .map(|p| Observation {
                holdup_kg: p.holdup_kg,
                speed_rpm: p.speed_rpm,
                css_m: p.css_m,
                value: value(p),
            })
            .collect()
    };
    let residence_s = PowerLaw::fit(
        &reference,
        0.0,
        &obs(&|p| p.holdup_kg / p.throughput_kg_s),
        false,
    )
    .map_err(|e| format!("residence time: {e}"))?;
    let law = |name: &str, y0: f64, v: &dyn Fn(&DemPoint) -> f64| {
        PowerLaw::fit(&reference, y0, &obs(v), true).map_err(|e| format!("{name}: {e}"))
    };
    let mantle_power_w = law("mantle power", empty.mantle_power_w, &|p| p.mantle_power_w)?;
    let pressure_pa = law("pressure", empty.pressure_pa, &|p| p.pressure_pa)?;
    let crushing_force_n = law("crushing force", empty.crushing_force_n, &|p| {
        p.crushing_force_n
    })?;
    let classes = Classes::from_sieves(sieves_m, top_m)?;
    if let Some(p) = points.iter().find(|p| {
        p.feed_passing.len() != sieves_m.len() || p.product_passing.len() != sieves_m.len()
    }) {
        return Err(format!(
            "a design point's PSDs have {} and {} values for {} sieves",
            p.feed_passing.len(),
            p.product_passing.len(),
            sieves_m.len()
        ));
    }
    let misfit = |t: &[f64]| -> f64 {
        let b = breakage_of(t, dust_size_m);
        points
            .iter()
            .map(|p| match predicted_psd(&classes, p, &b) {
                Some(q) => q
                    .iter()
                    .zip(&p.product_passing)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>(),
                None => f64::INFINITY,
            })
            .sum()
    };
    // From the middle of the data sheet's ranges: K1 0.8 CSS, K2 2.2 CSS, K3 2.3, t10 0.2,
    // and a dust fraction of 0.05.
    let b = BREAKAGE_BOUNDS;
    let start = [
        unbounded(0.8, b[0]),
        unbounded(1.4, b[1]),
        unbounded(2.3, b[2]),
        unbounded(0.2, b[3]),
        unbounded(0.05, b[4]),
    ];
    let (t, _) = nelder_mead(misfit, &start, 0.5, 1e-14, 4000);
    let breakage = breakage_of(&t, dust_size_m);
    let range = |f: &dyn Fn(&DemPoint) -> f64| Range {
        min: points.iter().map(f).fold(f64::INFINITY, f64::min),
        max: points.iter().map(f).fold(f64::NEG_INFINITY, f64::max),
    };
    let model = Model {
        reference,
        residence_s,
        max_holdup_kg,
        breakage,
        mantle_power_w,
        pressure_pa,
        crushing_force_n,
        ranges: Ranges {
            css_m: range(&|p| p.css_m),
            speed_rpm: range(&|p| p.speed_rpm),
            feed_kg_s: range(&|p| p.feed_kg_s),
        },
        transient: Default::default(),
    };
    model.validate()?;
    let rel = |a: f64, b: f64| if b != 0.0 { (a - b) / b } else { a - b };
    let residuals = points
        .iter()
        .map(|p| {
            let r = &model.reference;
            let (m, n, c) = (p.holdup_kg, p.speed_rpm, p.css_m);
            let psd = predicted_psd(&classes, p, &model.breakage).unwrap_or_default();
            Residual {
                residence_rel: rel(
                    model.residence_s.at(r, 1.0, n, c),
                    p.holdup_kg / p.throughput_kg_s,
                ),
                mantle_power_rel: rel(model.mantle_power_w.at(r, m, n, c), p.mantle_power_w),
                pressure_rel: rel(model.pressure_pa.at(r, m, n, c), p.pressure_pa),
                crushing_force_rel: rel(model.crushing_force_n.at(r, m, n, c), p.crushing_force_n),
                psd_max_abs: psd
                    .iter()
                    .zip(&p.product_passing)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max),
            }
        })
        .collect();
    Ok((model, residuals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_the_minimum_of_rosenbrocks_valley() {
        let rosen = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(rosen, &[-1.2, 1.0], 0.5, 1e-20, 5000);
        assert!(
            v < 1e-12 && (x[0] - 1.0).abs() < 1e-5 && (x[1] - 1.0).abs() < 1e-5,
            "{x:?}"
        );
    }
}
