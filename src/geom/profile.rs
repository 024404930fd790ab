//! Surfaces of revolution given by a profile polyline r(z) in the half-plane (r ≥ 0, z) of the
//! surface's own axis. A point's distance to the surface is the 2-D distance from (r, z) to
//! the polyline: exact and cheap. Lengths in metres.
//!
//! The profile is listed from top to bottom. Which side is solid is stated once: `Outside`
//! (the concave: solid at larger r than the profile) or `Inside` (the mantle: solid towards
//! the axis). The polyline is open; beyond its two end points the surface ends in a rounded
//! edge, and points past the ends are never inside the solid.

use serde::{Deserialize, Serialize};

/// Which side of the profile is solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Solid {
    /// Solid at larger radius (a concave, a bowl).
    Outside,
    /// Solid towards the axis (a mantle, a cone).
    Inside,
}

/// A profile polyline in the (r, z) half-plane.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Profile {
    /// (r, z) vertices from top to bottom, m.
    pub points: Vec<[f64; 2]>,
    /// The solid side.
    pub solid: Solid,
}

/// The nearest point of a profile to a query point, in the (r, z) half-plane.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Nearest {
    /// Signed distance, m: positive in the open domain, negative inside the solid.
    pub distance: f64,
    /// The nearest point on the profile, (r, z), m.
    pub point: [f64; 2],
    /// Unit normal at the nearest point, pointing into the domain, (n_r, n_z).
    pub normal: [f64; 2],
}

impl Profile {
    /// A profile from its vertices (top to bottom); needs two or more distinct points with
    /// r ≥ 0, all finite.
    pub fn new(points: Vec<[f64; 2]>, solid: Solid) -> Result<Self, String> {
        if points.len() < 2 {
            return Err(format!(
                "a profile needs at least two points, got {}",
                points.len()
            ));
        }
        for (k, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) || p[0] < 0.0 {
                return Err(format!(
                    "profile point {k} ({}, {}) must be finite with r ≥ 0",
                    p[0], p[1]
                ));
            }
        }
        for (k, w) in points.windows(2).enumerate() {
            if w[0] == w[1] {
                return Err(format!("profile points {k} and {} coincide", k + 1));
            }
        }
        Ok(Profile { points, solid })
    }

    /// Unit normal into the domain of segment `k`.
    fn segment_normal(&self, k: usize) -> [f64; 2] {
        let (a, b) = (self.points[k], self.points[k + 1]);
        let (tr, tz) = (b[0] - a[0], b[1] - a[1]);
        let len = (tr * tr + tz * tz).sqrt();
        // Walking top to bottom, the right-hand normal (t_z, −t_r) points to smaller r on a
        // downward wall: the domain of an outside-solid profile.
        let (nr, nz) = match self.solid {
            Solid::Outside => (tz / len, -tr / len),
            Solid::Inside => (-tz / len, tr / len),
        };
        [nr, nz]
    }

    /// The nearest point of the profile to (r, z), with the signed distance.
    pub fn nearest(&self, r: f64, z: f64) -> Nearest {
        let n = self.points.len() - 1;
        let mut best = (f64::INFINITY, 0usize, 0.0f64, [0.0, 0.0]);
        for k in 0..n {
            let (a, b) = (self.points[k], self.points[k + 1]);
            let (tr, tz) = (b[0] - a[0], b[1] - a[1]);
            let t = (((r - a[0]) * tr + (z - a[1]) * tz) / (tr * tr + tz * tz)).clamp(0.0, 1.0);
            let c = [a[0] + t * tr, a[1] + t * tz];
            let d2 = (r - c[0]).powi(2) + (z - c[1]).powi(2);
            if d2 < best.0 {
                best = (d2, k, t, c);
            }
        }
        let (d2, k, t, c) = best;
        let d = d2.sqrt();
        let seg = self.segment_normal(k);
        // At an interior vertex both segments meet; the sign test uses their mean normal.
        let sign_normal = if t == 0.0 && k > 0 {
            mean(seg, self.segment_normal(k - 1))
        } else if t == 1.0 && k + 1 < n {
            mean(seg, self.segment_normal(k + 1))
        } else {
            seg
        };
        let q = [r - c[0], z - c[1]];
        let past_end = (k == 0 && t == 0.0) || (k + 1 == n && t == 1.0);
        let side = q[0] * sign_normal[0] + q[1] * sign_normal[1];
        let inside = side < 0.0 && !past_end;
        let distance = if inside { -d } else { d };
        let normal = if d > 1e-12 * (1.0 + c[0].abs() + c[1].abs()) {
            let s = if inside { -1.0 } else { 1.0 };
            [s * q[0] / d, s * q[1] / d]
        } else {
            seg
        };
        Nearest {
            distance,
            point: c,
            normal,
        }
    }

    /// Radius of the profile at height z by linear interpolation along the first segment
    /// spanning z, m; `None` when no segment spans it.
    pub fn radius_at(&self, z: f64) -> Option<f64> {
        self.points.windows(2).find_map(|w| {
            let (a, b) = (w[0], w[1]);
            let (lo, hi) = (a[1].min(b[1]), a[1].max(b[1]));
            if z < lo || z > hi || hi == lo {
                return None;
            }
            let t = (z - a[1]) / (b[1] - a[1]);
            Some(a[0] + t * (b[0] - a[0]))
        })
    }

    /// Lowest and highest z of the profile, m.
    pub fn z_range(&self) -> (f64, f64) {
        self.points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[1]), hi.max(p[1]))
            })
    }

    /// Largest radius of the profile, m.
    pub fn max_radius(&self) -> f64 {
        self.points.iter().map(|p| p[0]).fold(0.0, f64::max)
    }
}

fn mean(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let m = [a[0] + b[0], a[1] + b[1]];
    let l = (m[0] * m[0] + m[1] * m[1]).sqrt();
    if l > 0.0 {
        [m[0] / l, m[1] / l]
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_distance_is_radial_gap() {
        let p = Profile::new(vec![[0.1, 1.0], [0.1, -1.0]], Solid::Outside).unwrap();
        let n = p.nearest(0.03, 0.2);
        assert!((n.distance - 0.07).abs() < 1e-15);
        assert!((n.normal[0] + 1.0).abs() < 1e-15 && n.normal[1].abs() < 1e-15);
        let n = p.nearest(0.12, 0.0);
        assert!((n.distance + 0.02).abs() < 1e-15);
        assert!((n.normal[0] + 1.0).abs() < 1e-15 && n.normal[1].abs() < 1e-15);
        // Past the lower end the surface is open: a point below it is in the domain.
        let n = p.nearest(0.12, -1.05);
        assert!(n.distance > 0.0);
    }

    #[test]
    fn cone_distance_matches_analytic() {
        // Cone r = −z for z in [−1, 0] (half-angle 45°), solid inside.
        let p = Profile::new(vec![[0.0, 0.0], [1.0, -1.0]], Solid::Inside).unwrap();
        let (r, z) = (0.8, -0.2);
        // Distance to the line r + z = 0 is (r + z)/√2, positive outside the cone.
        let n = p.nearest(r, z);
        assert!((n.distance - (r + z) / 2f64.sqrt()).abs() < 1e-14);
        let s = 1.0 / 2f64.sqrt();
        assert!((n.normal[0] - s).abs() < 1e-14 && (n.normal[1] - s).abs() < 1e-14);
        let n = p.nearest(0.2, -0.6);
        assert!((n.distance - (0.2 - 0.6) / 2f64.sqrt()).abs() < 1e-14);
        assert_eq!(p.radius_at(-0.25), Some(0.25));
    }

    #[test]
    fn bad_profiles_are_refused() {
        assert!(Profile::new(vec![[0.1, 0.0]], Solid::Inside).is_err());
        assert!(Profile::new(vec![[-0.1, 0.0], [0.1, 1.0]], Solid::Inside).is_err());
        assert!(Profile::new(vec![[0.1, 0.0], [0.1, 0.0]], Solid::Inside).is_err());
        assert!(Profile::new(vec![[f64::NAN, 0.0], [0.1, 0.0]], Solid::Inside).is_err());
    }
}
