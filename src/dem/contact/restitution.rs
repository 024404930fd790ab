//! Damping ratio of a linear spring–dashpot whose normal force is clamped at zero (no
//! attraction), chosen so that a head-on impact rebounds with exactly the requested
//! coefficient of restitution.
//!
//! For overlap x(t) = (v₀/ω_d) e^{−ζω₀t} sin ω_d t the force m(ω₀²x + 2ζω₀ẋ) first vanishes at
//! ω_d t* = π − atan2(2ζ√(1−ζ²), 1 − 2ζ²); the body leaves with ẋ(t*), so
//! e(ζ) = e^{−ζω₀t*} |cos ω_d t* − ζ/√(1−ζ²) sin ω_d t*|. e(ζ) falls monotonically and is
//! inverted by bisection.

/// Restitution of the clamped linear spring–dashpot with damping ratio `zeta` (0 ≤ ζ < 1).
pub fn clamped_restitution(zeta: f64) -> f64 {
    if zeta <= 0.0 {
        return 1.0;
    }
    let s = (1.0 - zeta * zeta).sqrt();
    let phase = std::f64::consts::PI - (2.0 * zeta * s).atan2(1.0 - 2.0 * zeta * zeta);
    // ω₀ t* = phase / s.
    let decay = (-zeta * phase / s).exp();
    decay * (phase.cos() - zeta / s * phase.sin()).abs()
}

/// The damping ratio that gives restitution `e` (0 < e ≤ 1) with the clamped dashpot. Values
/// below what ζ → 1 can give are met with ζ = 0.999.
pub fn damping_ratio_for(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 0.999);
    if clamped_restitution(hi) >= e {
        return hi;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if clamped_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_damping_matches_the_unclamped_oscillator() {
        // For ζ → 0 clamping matters little and e → exp(−πζ/√(1−ζ²)).
        let z = 1e-3;
        let free = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!((clamped_restitution(z) - free).abs() < 1e-5);
        for e in [0.2, 0.5, 0.9] {
            assert!((clamped_restitution(damping_ratio_for(e)) - e).abs() < 1e-9);
        }
    }
}
