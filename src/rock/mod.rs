//! Rocks: generated or scanned hull shapes, Voronoi tessellation into cells, reusable rock
//! templates with their bond topology, and fragment analysis (sieve sizes).

pub mod fragments;
pub mod seeds;
pub mod shape;
pub mod template;
pub mod voronoi;

pub use shape::{generate_hull, HullSpec};
pub use template::{RockTemplate, Seeding};
