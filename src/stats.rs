//! The standard error of a mean taken over a correlated series: the revolutions of a run.
//!
//! One revolution's power, throughput or PSD is not independent of the next (the chamber's
//! bed carries over), so `s/√n` understates the uncertainty of their mean. The estimator
//! here sums the series' autocovariances into the variance of the weighted mean,
//!
//! Var(m) = Σₖ γₖ Σᵢ aᵢ aᵢ₊ₖ (k = −K … K), aᵢ = wᵢ / Σw,
//!
//! with γₖ estimated from the residuals about the mean (1/n normalisation) and the sum cut at
//! the first lag whose autocovariance is not positive, K = that lag − 1 (an initial-positive
//! truncation, after Geyer 1992: later lags are mostly noise). For equal weights this is the
//! textbook `γ₀/n · (1 + 2 Σ (1 − k/n) ρₖ)`. The residuals' mean being estimated shrinks the
//! γₖ by about 1/n; the variance is scaled by n/(n − 1), which makes it exact for independent
//! samples of equal weight. The approximation: stationarity over the averaged revolutions
//! (the summary's `steady` flag says whether the hold-up was), and the truncation, which
//! underestimates a strongly correlated series' variance when n is only a few times its
//! correlation length, and overstates an independent one's by a few per cent (the first lags'
//! positive noise is counted).

/// A mean with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The weighted mean.
    pub mean: f64,
    /// Its standard error; `None` with fewer than two weighted samples.
    pub se: Option<f64>,
    /// Samples with a positive weight (the ones the estimate rests on).
    pub n: usize,
}

/// The weighted mean of the series `x` (in order) with weights `w` and its standard error by
/// the autocovariance sum of the module's doc. Samples of zero (or negative, or non-finite)
/// weight, and non-finite values, are left out. Without any weighted sample the mean is 0
/// and there is no error.
pub fn weighted_mean(x: &[f64], w: &[f64]) -> Estimate {
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(w)
        .filter(|(x, w)| x.is_finite() && w.is_finite() && **w > 0.0)
        .map(|(x, w)| (*x, *w))
        .collect();
    let n = pairs.len();
    let total: f64 = pairs.iter().map(|p| p.1).sum();
    if n == 0 || total <= 0.0 {
        return Estimate {
            mean: 0.0,
            se: None,
            n,
        };
    }
    let a: Vec<f64> = pairs.iter().map(|p| p.1 / total).collect();
    let mean: f64 = pairs.iter().zip(&a).map(|(p, a)| a * p.0).sum();
    if n < 2 {
        return Estimate { mean, se: None, n };
    }
    let r: Vec<f64> = pairs.iter().map(|p| p.0 - mean).collect();
    let gamma = |k: usize| r.iter().zip(&r[k..]).map(|(x, y)| x * y).sum::<f64>() / n as f64;
    let overlap = |k: usize| a.iter().zip(&a[k..]).map(|(x, y)| x * y).sum::<f64>();
    let mut var = gamma(0) * overlap(0);
    for k in 1..n {
        let g = gamma(k);
        if g <= 0.0 {
            break;
        }
        var += 2.0 * g * overlap(k);
    }
    let var = var.max(0.0) * n as f64 / (n - 1) as f64;
    Estimate {
        mean,
        se: Some(var.sqrt()),
        n,
    }
}

/// The mean of independent replicates, each one run's response on its own random stream, and
/// its standard error s/√n, s the sample standard deviation (n − 1 in its denominator).
/// Non-finite values are left out; fewer than two leave no error.
pub fn replicate_mean(x: &[f64]) -> Estimate {
    let x: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    let n = x.len();
    if n == 0 {
        return Estimate {
            mean: 0.0,
            se: None,
            n,
        };
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Estimate { mean, se: None, n };
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Estimate {
        mean,
        se: Some((var / n as f64).sqrt()),
        n,
    }
}

/// The mean difference `a − b` of paired replicates (pair i ran on the same random stream:
/// common random numbers) and its standard error from the spread of the differences, which
/// leaves out the part of the scatter the pair shares. Pairs with a non-finite side are left
/// out; `a` and `b` pair by position, the shorter one setting the count.
pub fn paired_difference(a: &[f64], b: &[f64]) -> Estimate {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| x - y)
        .collect();
    replicate_mean(&d)
}

/// The standard error of `f(m)` for an estimate `m` and a function of slope `slope` there
/// (the delta method, exact for a linear `f`).
pub fn scaled(se: Option<f64>, slope: f64) -> Option<f64> {
    se.map(|s| s * slope.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// `m` series of `n` samples of the AR(1) process x = φ x₋₁ + e, e ~ N(0, 1), each
    /// started from the stationary distribution.
    fn ar1(phi: f64, n: usize, m: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = Rng::new(seed);
        let sd = 1.0 / (1.0 - phi * phi).sqrt();
        (0..m)
            .map(|_| {
                let mut x = sd * rng.normal();
                (0..n)
                    .map(|_| {
                        let v = x;
                        x = phi * x + rng.normal();
                        v
                    })
                    .collect()
            })
            .collect()
    }

    /// The variance of the mean of n samples of that AR(1) process, in closed form:
    /// γ₀/n · [(1 + φ)/(1 − φ) − 2φ(1 − φⁿ) / (n (1 − φ)²)], γ₀ = 1/(1 − φ²).
    fn ar1_variance_of_mean(phi: f64, n: usize) -> f64 {
        let nf = n as f64;
        let g0 = 1.0 / (1.0 - phi * phi);
        g0 / nf
            * ((1.0 + phi) / (1.0 - phi)
                - 2.0 * phi * (1.0 - phi.powi(n as i32)) / (nf * (1.0 - phi).powi(2)))
    }

    /// Over many seeded series: the estimated variance of the mean on average, and the
    /// share of series whose mean lies within 1.96 standard errors of the true mean 0.
    fn check(phi: f64, n: usize, seed: u64) -> (f64, f64, f64) {
        let series = ar1(phi, n, 1000, seed);
        let w = vec![1.0; n];
        let est: Vec<Estimate> = series.iter().map(|x| weighted_mean(x, &w)).collect();
        let var_hat = est.iter().map(|e| e.se.unwrap().powi(2)).sum::<f64>() / est.len() as f64;
        let covered = est
            .iter()
            .filter(|e| e.mean.abs() <= 1.96 * e.se.unwrap())
            .count() as f64
            / est.len() as f64;
        (var_hat, ar1_variance_of_mean(phi, n), covered)
    }

    #[test]
    fn the_variance_of_an_ar1_mean_is_the_closed_form_one() {
        // Independent, and correlated over about 2 and 9 samples: the estimated variance of
        // the mean within 12 % of the closed form on average over 1000 series, and 95 %
        // intervals that cover 92–98 % of the means. Seen: 1.075, 1.047 and 1.007 of the
        // closed form, covering 95.6, 95.5 and 93.9 %. The average of 1000 estimates spreads
        // by well under 1 %; what is left is the truncation's bias: independent samples' first
        // lags count while their noise is positive (up), a long correlation's tail is cut
        // (down).
        for (phi, seed) in [(0.0, 1), (0.5, 2), (0.8, 3)] {
            let (var_hat, exact, covered) = check(phi, 400, seed);
            assert!(
                (var_hat / exact - 1.0).abs() < 0.12,
                "φ = {phi}: estimated {var_hat:.4e}, closed form {exact:.4e}"
            );
            assert!(
                (0.92..=0.98).contains(&covered),
                "φ = {phi}: coverage {covered}"
            );
        }
    }

    #[test]
    fn the_naive_error_understates_a_correlated_series() {
        // For φ = 0.8 the variance of the mean is (1 + φ)/(1 − φ) = 9 times the independent
        // one; the estimator must see most of it.
        let (var_hat, exact, _) = check(0.8, 400, 4);
        let naive = (1.0 / (1.0 - 0.64)) / 400.0;
        assert!(exact / naive > 8.0);
        assert!(var_hat / naive > 7.0, "{}", var_hat / naive);
    }

    #[test]
    fn weights_count_as_the_weighted_mean_asks() {
        // Independent samples of unit variance, weights 1 and 3 alternating: the variance of
        // the weighted mean is Σ aᵢ² (the closed form for independent samples).
        let n = 200;
        let w: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { 3.0 }).collect();
        let total: f64 = w.iter().sum();
        let exact: f64 = w.iter().map(|w| (w / total).powi(2)).sum();
        let series = ar1(0.0, n, 1000, 5);
        let var_hat = series
            .iter()
            .map(|x| weighted_mean(x, &w).se.unwrap().powi(2))
            .sum::<f64>()
            / 1000.0;
        assert!(
            (var_hat / exact - 1.0).abs() < 0.1,
            "{var_hat} against {exact}"
        );
        // The mean is the weighted one.
        let e = weighted_mean(&[1.0, 2.0], &[1.0, 3.0]);
        assert_eq!(e.mean, 1.75);
        assert_eq!(e.n, 2);
    }

    #[test]
    fn too_few_samples_give_no_error_and_never_a_nan() {
        assert_eq!(weighted_mean(&[], &[]).se, None);
        assert_eq!(weighted_mean(&[], &[]).mean, 0.0);
        let one = weighted_mean(&[2.0, 5.0], &[1.0, 0.0]);
        assert_eq!((one.mean, one.se, one.n), (2.0, None, 1));
        // A constant series: no spread.
        assert_eq!(weighted_mean(&[3.0; 6], &[1.0; 6]).se, Some(0.0));
        // Non-finite values and weights are left out.
        let e = weighted_mean(&[1.0, f64::NAN, 3.0, 4.0], &[1.0, 1.0, f64::INFINITY, 1.0]);
        assert_eq!((e.mean, e.n), (2.5, 2));
        assert!(e.se.is_some_and(f64::is_finite));
        assert_eq!(scaled(Some(2.0), -0.5), Some(1.0));
    }

    #[test]
    fn replicates_give_the_textbook_mean_and_error() {
        // 1, 2, 3, 4: mean 2.5, s² = 5/3, SE = √(5/12).
        let e = replicate_mean(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((e.mean, e.n), (2.5, 4));
        assert!((e.se.unwrap() - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        assert_eq!(replicate_mean(&[7.0]).se, None);
        assert_eq!(replicate_mean(&[]).mean, 0.0);
        assert_eq!(replicate_mean(&[1.0, f64::NAN, 3.0]).mean, 2.0);
        // Over 2000 sets of 5 independent N(0, 1) draws, the 95 % interval of Student's t
        // with 4 degrees of freedom (2.776 SE) covers the true mean 0 about 95 % of the time.
        let mut rng = Rng::new(11);
        let covered = (0..2000)
            .filter(|_| {
                let x: Vec<f64> = (0..5).map(|_| rng.normal()).collect();
                let e = replicate_mean(&x);
                e.mean.abs() <= 2.776 * e.se.unwrap()
            })
            .count() as f64
            / 2000.0;
        assert!((0.93..=0.97).contains(&covered), "coverage {covered}");
    }

    #[test]
    fn pairing_takes_out_the_scatter_the_pair_shares() {
        // b = a + 0.5 exactly: the difference is known without error however much a scatters.
        let a = [3.0, -1.0, 8.0, 0.5];
        let b: Vec<f64> = a.iter().map(|x| x + 0.5).collect();
        let d = paired_difference(&a, &b);
        assert_eq!((d.mean, d.se, d.n), (-0.5, Some(0.0), 4));
        // Pairs that share a common part c plus their own noise: the paired error is the
        // noise's √(2/n) σ, far below the unpaired √(2/n) √(σ_c² + σ²).
        let mut rng = Rng::new(12);
        let (mut xa, mut xb) = (Vec::new(), Vec::new());
        for _ in 0..400 {
            let c = 10.0 * rng.normal();
            xa.push(c + 0.1 * rng.normal());
            xb.push(c + 0.1 * rng.normal());
        }
        let se = paired_difference(&xa, &xb).se.unwrap();
        let expected = (2.0f64 / 400.0).sqrt() * 0.1;
        assert!(
            (se / expected - 1.0).abs() < 0.15,
            "{se} against {expected}"
        );
        let unpaired = replicate_mean(&xa)
            .se
            .unwrap()
            .hypot(replicate_mean(&xb).se.unwrap());
        assert!(unpaired > 50.0 * se);
    }
}
