//! Product size distribution: cumulative mass fraction passing a sieve series, and P80 as the
//! mass-weighted 80th percentile of the sieve sizes (exact for the recorded particles, not
//! read off the sieve series). Sizes in m, masses in kg.

/// Cumulative mass fraction of `particles` (sieve size, mass) passing each of `sieves`
/// (ascending): a particle passes a sieve larger than its sieve size. All zeros when there
/// is no mass.
pub fn passing(particles: &[(f64, f64)], sieves: &[f64]) -> Vec<f64> {
    let total: f64 = particles.iter().map(|p| p.1).sum();
    sieves
        .iter()
        .map(|&s| {
            if total <= 0.0 {
                0.0
            } else {
                // (0.0 + : a float sum of nothing is −0, and a sieve that passes nothing
                // should read 0 in the outputs.)
                (0.0 + particles
                    .iter()
                    .filter(|p| p.0 < s)
                    .map(|p| p.1)
                    .sum::<f64>())
                    / total
            }
        })
        .collect()
}

/// Size below which a fraction `q` (0..1) of the mass lies, m: the cumulative mass curve of
/// the sorted sizes, interpolated linearly between particles (each particle's mass is spread
/// over the interval up to its size). `None` when there is no mass.
pub fn percentile(particles: &[(f64, f64)], q: f64) -> Option<f64> {
    let mut p: Vec<(f64, f64)> = particles.iter().copied().filter(|p| p.1 > 0.0).collect();
    let total: f64 = p.iter().map(|x| x.1).sum();
    if total <= 0.0 {
        return None;
    }
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let target = q.clamp(0.0, 1.0) * total;
    let mut acc = 0.0;
    let mut prev = 0.0;
    for (size, mass) in &p {
        if acc + mass >= target {
            let f = (target - acc) / mass;
            return Some(prev + f * (size - prev));
        }
        acc += mass;
        prev = *size;
    }
    p.last().map(|x| x.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_passes_as_plus_zero() {
        let p = [(0.004, 1.0), (0.006, 2.0)];
        let f = passing(&p, &[0.001, 0.005, 0.01]);
        assert_eq!(f, vec![0.0, 1.0 / 3.0, 1.0]);
        assert!(f[0].is_sign_positive(), "{}", f[0]);
        assert!(passing(&[], &[0.001])[0].is_sign_positive());
    }

    #[test]
    fn passing_and_p80_of_a_known_sample() {
        // Equal masses at 1..=10 mm: 80% of the mass lies below 8 mm.
        let parts: Vec<(f64, f64)> = (1..=10).map(|k| (k as f64 * 1e-3, 1.0)).collect();
        let p = passing(&parts, &[2.5e-3, 5.5e-3, 11e-3]);
        assert_eq!(p, vec![0.2, 0.5, 1.0]);
        assert!((percentile(&parts, 0.8).unwrap() - 8e-3).abs() < 1e-15);
        assert!(percentile(&[], 0.8).is_none());
        // A single particle: its size.
        assert!((percentile(&[(3e-3, 2.0)], 0.8).unwrap() - 2.4e-3).abs() < 1e-15);
    }
}
