//! ConeCrusher: a cone crusher simulated with the discrete element method. Rocks are bonded
//! clusters of Voronoi cells whose bonds soften and break, so the product size distribution
//! comes out of the fracture mechanics. This crate holds the CPU reference engine, the rock
//! generator and the laboratory benches. Units are SI inside.

pub mod bench;
pub mod crusher;
pub mod dem;
pub mod fmi;
pub mod geom;
pub mod gpu;
pub mod io;
pub mod rng;
pub mod rock;
pub mod stats;
pub mod surrogate;
