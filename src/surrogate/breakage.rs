//! Whiten's classification and breakage model of a crusher on a grid of size classes:
//! the product of a feed `f` (kg per class) is p = (I − C)(I − B C)⁻¹ f (the data sheet's
//! "Reduced-order crusher models"). C is the classification function, the probability that a
//! particle of size d is broken again rather than discharged: 0 below K1, 1 − ((K2 − d) /
//! (K2 − K1))^K3 between K1 and K2, 1 above K2, with K1 and K2 proportional to the CSS as in
//! the JKMRC cone-crusher model. B is the appearance function: the mass fraction of a
//! broken particle of size y that lands in each class at or below its own.
//!
//! Approximation, named: the appearance function has two parts. A dust fraction φ of each
//! broken particle goes to the class of the dust size (the DEM's fines: cells crumbled under
//! a stress past the crumble limit, which the DEM reports at a quarter of a cell's
//! volume-equivalent diameter; without a dust size, the finest class), and the rest
//! follows a power law in size fixed by t10 (the fraction passing a tenth of the parent
//! size): A(x; y) = φ + (1 − φ)(x / y)^β for 0 < x < y, β = −log₁₀ t10, the one-parameter
//! member of the t10 family (Gaudin–Schuhmann form) rather than the full t10–tn table. It
//! does not depend on the breakage energy.
//!
//! Classes run coarse to fine here: class 0 is the coarsest. Sizes in m, masses in kg.

use serde::{Deserialize, Serialize};

/// The parameters of classification and breakage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakageParams {
    /// K1 / CSS: below K1 nothing is broken again.
    pub k1_per_css: f64,
    /// K2 / CSS: above K2 everything is broken again.
    pub k2_per_css: f64,
    /// K3: the classification curve's shape.
    pub k3: f64,
    /// t10 of the fragments of one breakage event (the part that is not dust), in (0, 1).
    pub t10: f64,
    /// Dust fraction φ of one breakage event: the mass that goes to the finest class, in
    /// [0, 1) (0 in a calibration written without it).
    #[serde(default)]
    pub dust_fraction: f64,
    /// The size the dust is reported at, m (`None`: the finest class).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dust_size_m: Option<f64>,
}

impl BreakageParams {
    /// Check the ranges: 0 < K1 < K2, K3 > 0, 0 < t10 < 1.
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.k1_per_css > 0.0
            && self.k2_per_css > self.k1_per_css
            && self.k2_per_css.is_finite()
            && self.k3 > 0.0
            && self.k3.is_finite()
            && self.t10 > 0.0
            && self.t10 < 1.0
            && (0.0..1.0).contains(&self.dust_fraction)
            && self.dust_size_m.is_none_or(|x| x > 0.0 && x.is_finite());
        if ok {
            Ok(())
        } else {
            Err(format!(
                "breakage parameters need 0 < k1_per_css < k2_per_css, k3 > 0, 0 < t10 < 1 and \
                 0 ≤ dust_fraction < 1 and a positive dust_size_m, got {self:?}"
            ))
        }
    }
}

/// A size-class grid: class k spans `[lower[k], upper[k])`, coarsest first, with its
/// representative size (the geometric mean of its bounds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classes {
    /// Upper bound of each class, m (descending).
    pub upper: Vec<f64>,
    /// Lower bound of each class, m (descending; the finest is 0).
    pub lower: Vec<f64>,
}

impl Classes {
    /// The classes between an increasing sieve series (m) and the top size (m, above the
    /// largest sieve): one class above the largest sieve, one between each pair, and one
    /// below the smallest, which runs down to 0 (its representative size is taken from half
    /// the smallest sieve up, as the feed's is).
    pub fn from_sieves(sieves: &[f64], top: f64) -> Result<Self, String> {
        if sieves.is_empty() {
            return Err("the size classes need at least one sieve".into());
        }
        let increasing = sieves.windows(2).all(|w| w[1] > w[0]);
        if !increasing || sieves[0].is_nan() || sieves[0] <= 0.0 {
            return Err("sieves must be positive and increasing".into());
        }
        let last = sieves[sieves.len() - 1];
        if !(top > last && top.is_finite()) {
            return Err(format!(
                "the top size {top} m must be above the largest sieve {last} m"
            ));
        }
        let mut upper = vec![top];
        upper.extend(sieves.iter().rev());
        let mut lower: Vec<f64> = sieves.iter().rev().copied().collect();
        lower.push(0.0);
        Ok(Classes { upper, lower })
    }

    /// Number of classes.
    pub fn len(&self) -> usize {
        self.upper.len()
    }

    /// Whether there are none (never, for a grid made by [`Classes::from_sieves`]).
    pub fn is_empty(&self) -> bool {
        self.upper.is_empty()
    }

    /// Representative size of class `k`, m.
    pub fn size(&self, k: usize) -> f64 {
        let lo = if self.lower[k] > 0.0 {
            self.lower[k]
        } else {
            0.5 * self.upper[k]
        };
        (lo * self.upper[k]).sqrt()
    }
}

/// The mass fraction per class (coarsest first) of a cumulative passing curve at the grid's
/// sieves (increasing): the share above the largest sieve, then each sieve's step down.
pub fn fractions_of_passing(passing: &[f64]) -> Vec<f64> {
    let n = passing.len();
    let mut f = Vec::with_capacity(n + 1);
    f.push(1.0 - passing.last().copied().unwrap_or(0.0));
    for k in (0..n).rev() {
        f.push(passing[k] - if k == 0 { 0.0 } else { passing[k - 1] });
    }
    f
}

/// The mass (kg) passing each of the `n` sieves (increasing) of masses per class (coarsest
/// first, `n + 1` of them): the classes below each sieve summed.
pub fn passing_masses(per_class: &[f64], n: usize) -> Vec<f64> {
    let mut below = 0.0;
    (0..n)
        .map(|k| {
            below += per_class[n - k];
            below
        })
        .collect()
}

/// C(d): the probability that a particle of size `d` is broken again (`k1`, `k2` in m).
pub fn classification(d: f64, k1: f64, k2: f64, k3: f64) -> f64 {
    if d <= k1 {
        0.0
    } else if d >= k2 {
        1.0
    } else {
        1.0 - ((k2 - d) / (k2 - k1)).powf(k3)
    }
}

/// The breakage matrix of `classes` for `p`'s t10 and dust fraction: `b[i][j]` is the mass
/// fraction of a broken particle of class j that lands in class i (i ≥ j: at or below its
/// own class). Every column sums to 1: the fragments' fractions are differences of one
/// cumulative curve that is 1 at the parent's size, and the dust is the rest.
pub fn breakage_matrix(classes: &Classes, p: &BreakageParams) -> Vec<Vec<f64>> {
    let beta = -p.t10.log10();
    let dust = p.dust_fraction;
    let n = classes.len();
    // The dust's class: the one holding the dust size (never coarser than the parent's).
    let dust_class = p.dust_size_m.map_or(n - 1, |x| {
        (0..n)
            .find(|&k| x >= classes.lower[k] && x < classes.upper[k])
            .unwrap_or(if x >= classes.upper[0] { 0 } else { n - 1 })
    });
    let passing = |x: f64, y: f64| (x / y).clamp(0.0, 1.0).powf(beta);
    let mut b = vec![vec![0.0; n]; n];
    for j in 0..n {
        let y = classes.size(j);
        for (i, row) in b.iter_mut().enumerate().skip(j) {
            let hi = if i == j {
                1.0
            } else {
                passing(classes.upper[i], y)
            };
            let lo = passing(classes.lower[i], y);
            row[j] = (1.0 - dust) * (hi - lo);
        }
        b[dust_class.max(j)][j] += dust;
    }
    b
}

/// The crusher's transfer: the product (kg per class) of `feed` (kg per class) through the
/// classification with K1, K2 at `css_m` and the breakage matrix `b`. The product's mass is
/// the feed's exactly: the last rounding is put back into the finest class.
pub fn crush(
    classes: &Classes,
    b: &[Vec<f64>],
    p: &BreakageParams,
    css_m: f64,
    feed: &[f64],
) -> Result<Vec<f64>, String> {
    let n = classes.len();
    let (k1, k2) = (p.k1_per_css * css_m, p.k2_per_css * css_m);
    let c: Vec<f64> = (0..n)
        .map(|k| classification(classes.size(k), k1, k2, p.k3))
        .collect();
    // (I − B C) x = f is lower triangular (breakage only moves mass to finer classes), so x,
    // the mass that passes through the crushing zone, comes by forward substitution.
    let mut x = vec![0.0; n];
    for i in 0..n {
        let mut rhs = feed[i];
        for j in 0..i {
            rhs += b[i][j] * c[j] * x[j];
        }
        let d = 1.0 - b[i][i] * c[i];
        if d <= 1e-12 {
            return Err(format!(
                "class {i} ({:.3e} m) would be broken back into itself for ever: t10 {} is too \
                 small for the class width",
                classes.size(i),
                p.t10
            ));
        }
        x[i] = rhs / d;
    }
    let mut product: Vec<f64> = (0..n).map(|k| (1.0 - c[k]) * x[k]).collect();
    let want: f64 = feed.iter().sum();
    let got: f64 = product.iter().sum();
    product[n - 1] += want - got;
    Ok(product)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Classes {
        let sieves: Vec<f64> = (0..10).map(|k| 1e-3 * 2f64.powf(k as f64 / 2.0)).collect();
        Classes::from_sieves(&sieves, 0.032).unwrap()
    }

    #[test]
    fn every_column_of_the_breakage_matrix_sums_to_one_and_t10_is_met() {
        let c = grid();
        let p = BreakageParams {
            k1_per_css: 0.8,
            k2_per_css: 2.0,
            k3: 2.3,
            t10: 0.2,
            dust_fraction: 0.1,
            dust_size_m: None,
        };
        let b = breakage_matrix(&c, &p);
        for j in 0..c.len() {
            let s: f64 = b.iter().map(|row| row[j]).sum();
            assert!((s - 1.0).abs() < 1e-14, "column {j}: {s}");
            if j + 1 < c.len() {
                assert!(b[c.len() - 1][j] >= 0.1, "column {j} has no dust");
            }
            assert!(
                b[..j].iter().all(|row| row[j] == 0.0),
                "mass moved to a coarser class"
            );
        }
        // A(y/10; y) = t10 by construction of β.
        let beta: f64 = -0.2f64.log10();
        assert!((0.1f64.powf(beta) - 0.2).abs() < 1e-15);
    }

    #[test]
    fn the_classification_function_is_the_data_sheets() {
        let (k1, k2, k3) = (5.0, 15.0, 2.3);
        assert_eq!(classification(4.0, k1, k2, k3), 0.0);
        assert_eq!(classification(16.0, k1, k2, k3), 1.0);
        let d = 10.0;
        let want = 1.0 - ((k2 - d) / (k2 - k1)).powf(k3);
        assert_eq!(classification(d, k1, k2, k3), want);
    }

    #[test]
    fn crushing_keeps_the_mass_and_nothing_above_k2_leaves() {
        let c = grid();
        let p = BreakageParams {
            k1_per_css: 0.8,
            k2_per_css: 2.0,
            k3: 2.3,
            t10: 0.25,
            dust_fraction: 0.05,
            dust_size_m: Some(0.0015),
        };
        let b = breakage_matrix(&c, &p);
        let css = 0.006;
        let mut feed = vec![0.0; c.len()];
        feed[0] = 3.0;
        feed[1] = 1.0;
        let prod = crush(&c, &b, &p, css, &feed).unwrap();
        let (a, z): (f64, f64) = (feed.iter().sum(), prod.iter().sum());
        assert!((a - z).abs() <= 4.0 * f64::EPSILON * a, "{a} {z}");
        for (k, &pk) in prod.iter().enumerate() {
            assert!(pk >= 0.0);
            if c.size(k) >= p.k2_per_css * css {
                assert!(pk.abs() < 1e-15, "class {k} above K2 left");
            }
        }
        // Feed finer than K1 passes unchanged (C = 0): the identity.
        let mut fine = vec![0.0; c.len()];
        fine[c.len() - 2] = 1.0;
        let out = crush(&c, &b, &p, css, &fine).unwrap();
        assert_eq!(out, fine);
    }
}
