//! Contact between cells that no intact bond joins: the narrow phase gives a contact geometry
//! ([`narrow`]), the materials give the parameters, and the law ([`law`]) turns both into a
//! force and an updated tangential history.

pub mod keys;
pub mod law;
pub mod narrow;
pub mod restitution;
pub mod stage;

pub use law::{contact_force, ContactOutput, ContactParams};
pub use narrow::{ContactGeometry, WorldPoly};

/// Mean distance from a Voronoi cell's centroid to a shared face over its volume-equivalent
/// radius (measured on relaxed tessellations: (l_i + l_j)/(r_i + r_j) averages 0.956, 0.970 and
/// 0.974 for 50, 200 and 800 cells; the test `lever_ratio_matches_tessellated_cells` keeps it).
pub const LEVER_RATIO: f64 = 0.96;
