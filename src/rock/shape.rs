//! Rock outlines: an irregular convex hull generated from a seeded random ellipsoid with
//! surface roughness, or the hull of a scanned point cloud or mesh file.

use crate::geom::{hull::convex_hull, meshio, Polyhedron, V3};
use crate::rng::Rng;
use std::path::PathBuf;

/// Where a rock's hull comes from.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum HullSpec {
    /// An irregular hull: `size` is the intermediate diameter (m); the long axis is
    /// size/elongation and the short one size·flatness, each drawn in the given ranges;
    /// `roughness` is the relative radial noise of the `points` hull points.
    Generated {
        /// Intermediate diameter, m.
        size: f64,
        /// Range of the ratio intermediate/long axis (≤ 1).
        elongation: (f64, f64),
        /// Range of the ratio short/intermediate axis (≤ 1).
        flatness: (f64, f64),
        /// Relative radial noise (0 gives a smooth ellipsoid).
        roughness: f64,
        /// Number of points whose hull is the rock.
        points: usize,
    },
    /// The hull of the points of an OBJ, STL or XYZ file, in the file's units × `unit_scale`.
    File {
        /// Path to the file.
        path: PathBuf,
        /// Factor from file units to metres.
        unit_scale: f64,
    },
    /// An axis-aligned box with these edge lengths (m), centred on the origin.
    Box {
        /// Edge lengths, m.
        size: V3,
    },
    /// A circular cylinder along z (a prism on a regular polygon of `segments` sides), centred
    /// on the origin: discs for the Brazilian test, cores for UCS.
    Cylinder {
        /// Diameter, m.
        diameter: f64,
        /// Length along z, m.
        length: f64,
        /// Sides of the polygon approximating the circle.
        segments: usize,
    },
}

impl HullSpec {
    /// A generated rock of intermediate diameter `size` (m) with typical aggregate shape.
    pub fn irregular(size: f64) -> Self {
        HullSpec::Generated {
            size,
            elongation: (0.65, 0.9),
            flatness: (0.65, 0.9),
            roughness: 0.15,
            points: 48,
        }
    }
}

/// Build the hull described by `spec`, drawing any randomness from `rng`.
pub fn generate_hull(spec: &HullSpec, rng: &mut Rng) -> Result<Polyhedron, String> {
    match spec {
        HullSpec::Generated {
            size,
            elongation,
            flatness,
            roughness,
            points,
        } => {
            if !(size.is_finite() && *size > 0.0) {
                return Err(format!("rock size must be positive, got {size}"));
            }
            if *points < 8 {
                return Err("a generated rock needs at least 8 hull points".into());
            }
            let e = rng.range(elongation.0, elongation.1).clamp(0.1, 1.0);
            let f = rng.range(flatness.0, flatness.1).clamp(0.1, 1.0);
            let semi = V3::new(0.5 * size / e, 0.5 * size, 0.5 * size * f);
            let pts: Vec<V3> = (0..*points)
                .map(|_| {
                    let u = rng.unit_vector();
                    let r = 1.0 + roughness * rng.range(-1.0, 1.0);
                    u.component_mul(&semi) * r
                })
                .collect();
            convex_hull(&pts)
        }
        HullSpec::File { path, unit_scale } => {
            let pts = meshio::read_points(path, *unit_scale)?;
            convex_hull(&pts).map_err(|e| format!("{}: {e}", path.display()))
        }
        HullSpec::Box { size } => {
            if size.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(format!("box edges must be positive, got {size:?}"));
            }
            Ok(Polyhedron::cuboid(
                -size / 2.0,
                size / 2.0,
                crate::geom::hull::TAG_HULL,
            ))
        }
        HullSpec::Cylinder {
            diameter,
            length,
            segments,
        } => {
            if !(diameter.is_finite() && *diameter > 0.0 && length.is_finite() && *length > 0.0) {
                return Err(format!(
                    "cylinder needs positive diameter and length, got {diameter} and {length}"
                ));
            }
            if *segments < 6 {
                return Err("a cylinder needs at least 6 segments".into());
            }
            let mut pts = Vec::with_capacity(2 * segments);
            for k in 0..*segments {
                let a = 2.0 * std::f64::consts::PI * k as f64 / *segments as f64;
                for z in [-0.5 * length, 0.5 * length] {
                    pts.push(V3::new(
                        0.5 * diameter * a.cos(),
                        0.5 * diameter * a.sin(),
                        z,
                    ));
                }
            }
            convex_hull(&pts)
        }
    }
}
