//! The DEM engine (CPU reference, f64): state, step pipeline, bond laws, contact, time step,
//! energy guard.

pub mod bond_stage;
pub mod bondlaw;
pub mod bonds;
pub mod broadphase;
pub mod closure;
pub mod contact;
pub mod energy;
pub mod engine;
pub mod error;
pub mod integrate;
pub mod material;
pub mod pool;
pub mod shapes;
pub mod spawn;
pub mod state;
pub mod swap;
pub mod timestep;
pub mod walls;

pub use engine::{Engine, EngineConfig};
pub use error::DemError;
pub use material::Material;
pub use state::Motion;
