//! Geometry, kept apart from dynamics: convex polyhedra, half-space clipping, exact mass
//! properties, convex hulls and mesh/point-cloud readers. Lengths in metres.

pub mod clip;
pub mod hull;
pub mod mass;
pub mod meshio;
pub mod polyhedron;
pub mod profile;

pub use mass::{mass_properties, MassProps};
pub use polyhedron::{Cut, Face, Plane, Polyhedron};

/// The 3-vector used everywhere in the crate (metres, m/s, N, … as the field says).
pub type V3 = nalgebra::Vector3<f64>;
/// A 3×3 matrix (inertia tensors in kg·m², rotation matrices).
pub type M3 = nalgebra::Matrix3<f64>;
