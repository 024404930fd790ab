//! The machine: concave and mantle as analytic surfaces of revolution, the mantle gyrating
//! about a pivot on the machine axis, its height (the setting) chosen to give a CSS, and the
//! piston that carries it. SI units.
//!
//! The gap between mantle and concave is found exactly in the plane of the tilt: there both
//! surfaces are polylines in the (r, z) half-plane (the mantle's closed-side section is its
//! profile turned by the nutation angle), and the distance between two polylines that do not
//! cross is the least distance of a vertex of one to the other. Because the concave is
//! axisymmetric, that closed-side gap is the same at every instant of a revolution.

use super::scene::{MachineSpec, SpinSpec};
use crate::dem::walls::{Gyration, Wall};
use crate::geom::profile::{Profile, Solid};
use crate::geom::V3;

const MM: f64 = 1e-3;

/// Mantle spin, SI.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Spin {
    /// Prescribed spin speed relative to the ground, rad/s.
    Prescribed(f64),
    /// Free spin: axial inertia (kg·m²) and bearing friction torque (N·m).
    Free {
        /// Axial moment of inertia, kg·m².
        inertia: f64,
        /// Coulomb friction torque, N·m.
        friction: f64,
    },
}

/// The machine in SI units.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Machine {
    /// Concave profile, machine frame, m.
    pub concave: Profile,
    /// Mantle profile, mantle frame (origin at the pivot), m.
    pub mantle: Profile,
    /// Pivot height at mid travel, m.
    pub pivot_z: f64,
    /// Nutation angle, rad.
    pub nutation: f64,
    /// Distance of the mantle's lowest point below the pivot, m.
    pub lever: f64,
    /// Mantle travel either side of mid, m.
    pub travel: f64,
    /// Setting rate of the hydraulics, m/s.
    pub setting_rate: f64,
    /// Relief pressure, Pa.
    pub relief_pressure: f64,
    /// Relief rate, m/s.
    pub relief_rate: f64,
    /// Mantle spin.
    pub spin: Spin,
    /// Piston area, m².
    pub piston_area: f64,
    /// Shaft and mantle mass on the piston, kg.
    pub shaft_mass: f64,
    /// Largest rock accepted, m.
    pub feed_opening: f64,
    /// Outlet plane height, m.
    pub discharge_z: f64,
}

fn profile_si(points: &[[f64; 2]], solid: Solid, what: &str) -> Result<Profile, String> {
    Profile::new(
        points.iter().map(|p| [p[0] * MM, p[1] * MM]).collect(),
        solid,
    )
    .map_err(|e| format!("{what}: {e}"))
}

impl Machine {
    /// Build the machine from its scene description.
    pub fn from_spec(s: &MachineSpec) -> Result<Self, String> {
        let concave = profile_si(&s.concave_profile_mm, Solid::Outside, "concave_profile_mm")?;
        let mantle = profile_si(&s.mantle_profile_mm, Solid::Inside, "mantle_profile_mm")?;
        let (zlo, zhi) = mantle.z_range();
        if zhi > 0.0 {
            return Err(format!(
                "mantle_profile_mm: the mantle must hang below its pivot (z ≤ 0), its top is at \
                 {} mm",
                zhi / MM
            ));
        }
        let lever = -zlo;
        let throw = s.throw_mm * MM;
        if throw >= 2.0 * lever {
            return Err(format!(
                "throw_mm {} is too large for a mantle reaching {} mm below its pivot",
                s.throw_mm,
                lever / MM
            ));
        }
        let spin = match s.spin {
            SpinSpec::Prescribed { rpm } => Spin::Prescribed(rpm * std::f64::consts::PI / 30.0),
            SpinSpec::Free {
                inertia_kgm2,
                bearing_torque_nm,
            } => Spin::Free {
                inertia: inertia_kgm2,
                friction: bearing_torque_nm,
            },
        };
        let m = Machine {
            concave,
            mantle,
            pivot_z: s.pivot_z_mm * MM,
            nutation: (throw / (2.0 * lever)).asin(),
            lever,
            travel: s.mantle_travel_mm * MM,
            setting_rate: s.setting_rate_mm_s * MM,
            relief_pressure: s.relief_pressure_mpa * 1e6,
            relief_rate: s.relief_rate_mm_s * MM,
            spin,
            piston_area: std::f64::consts::PI / 4.0 * (s.piston_diameter_mm * MM).powi(2),
            shaft_mass: s.shaft_mass_kg,
            feed_opening: s.feed_opening_mm * MM,
            discharge_z: s.discharge_z_mm * MM,
        };
        let (_, hi) = m.css_range();
        if hi.is_nan() || hi <= 0.0 {
            return Err(format!(
                "the mantle touches the concave over its whole travel (largest CSS {:.2} mm)",
                hi / MM
            ));
        }
        if m.discharge_z > m.pivot_z - m.lever - m.travel {
            return Err(format!(
                "discharge_z_mm {} is above the lowest point the mantle can reach",
                s.discharge_z_mm
            ));
        }
        Ok(m)
    }

    /// The mantle's section in the plane of the tilt on one side, as a profile in the
    /// machine's (r, z) half-plane, for mantle offset `h` (m, up from mid travel). `closed`
    /// picks the side the lower mantle leans towards.
    fn section(&self, h: f64, closed: bool) -> Profile {
        let (c, s) = (self.nutation.cos(), self.nutation.sin());
        let sign = if closed { -1.0 } else { 1.0 };
        let pts = self
            .mantle
            .points
            .iter()
            .map(|p| {
                // Local point at azimuth 0 (open) or π (closed), turned by R_y(θ).
                let (x, z) = (sign * p[0], p[1]);
                let wx = x * c + z * s;
                let wz = -x * s + z * c + self.pivot_z + h;
                [(sign * wx).max(0.0), wz]
            })
            .collect();
        Profile {
            points: pts,
            solid: Solid::Inside,
        }
    }

    /// Least distance between mantle and concave on the closed (or open) side for mantle
    /// offset `h`, m; negative when they overlap.
    pub fn gap(&self, h: f64, closed: bool) -> f64 {
        let sec = self.section(h, closed);
        let a = sec
            .points
            .iter()
            .map(|p| self.concave.nearest(p[0], p[1]).distance)
            .fold(f64::INFINITY, f64::min);
        let b = self
            .concave
            .points
            .iter()
            .map(|p| sec.nearest(p[0], p[1]).distance)
            .fold(f64::INFINITY, f64::min);
        a.min(b)
    }

    /// Closed-side setting for mantle offset `h`, m.
    pub fn css(&self, h: f64) -> f64 {
        self.gap(h, true)
    }

    /// Open-side setting for mantle offset `h`, m.
    pub fn oss(&self, h: f64) -> f64 {
        self.gap(h, false)
    }

    /// The CSS range the mantle's travel reaches, (smallest, largest), m.
    pub fn css_range(&self) -> (f64, f64) {
        (self.css(self.travel), self.css(-self.travel))
    }

    /// The mean rate (m/s) the CSS moves at between settings `a` and `b` (m; a band of ±1 %
    /// round `a` when they are equal) while the hydraulics move the mantle at the setting rate.
    pub fn css_rate(&self, a: f64, b: f64) -> Result<f64, String> {
        let (a, b) = if a == b { (0.99 * a, 1.01 * a) } else { (a, b) };
        let dh = (self.offset_for_css(b)? - self.offset_for_css(a)?).abs();
        if dh <= 0.0 {
            return Err("the CSS does not change with the mantle's offset there".into());
        }
        Ok(self.setting_rate * (b - a).abs() / dh)
    }

    /// The mantle offset (m, up from mid travel) that gives `css` (m), by bisection (raising
    /// the mantle closes the gap).
    pub fn offset_for_css(&self, css: f64) -> Result<f64, String> {
        let (lo, hi) = self.css_range();
        if !(css.is_finite() && css > 0.0) {
            return Err(format!(
                "CSS must be a positive number of mm, got {}",
                css / MM
            ));
        }
        if css < lo || css > hi {
            return Err(format!(
                "CSS {:.2} mm is beyond the geometry: the mantle's travel gives {:.2} to {:.2} mm",
                css / MM,
                lo.max(0.0) / MM,
                hi / MM
            ));
        }
        let (mut a, mut b) = (-self.travel, self.travel);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if self.css(m) > css {
                a = m;
            } else {
                b = m;
            }
        }
        Ok(0.5 * (a + b))
    }

    /// The fixed concave wall.
    pub fn concave_wall(&self) -> Wall {
        Wall::revolution("concave", self.concave.clone(), V3::zeros())
    }

    /// The mantle wall at offset `h` (m), eccentric angle `phase` (rad), eccentric speed
    /// `speed` (rad/s) and spin speed `spin_speed` (rad/s).
    pub fn mantle_wall(&self, h: f64, phase: f64, speed: f64, spin_speed: f64) -> Wall {
        Wall::revolution(
            "mantle",
            self.mantle.clone(),
            V3::new(0.0, 0.0, self.pivot_z + h),
        )
        .gyrating(Gyration {
            nutation: self.nutation,
            phase,
            eccentric_speed: speed,
            spin: 0.0,
            spin_speed,
        })
    }

    /// Pressure in the piston, Pa, for a vertical force `fz` (N, + up) of the rocks on the
    /// mantle: (shaft weight − fz) / piston area.
    pub fn pressure(&self, fz: f64, g: f64) -> f64 {
        (self.shaft_mass * g - fz) / self.piston_area
    }
}
