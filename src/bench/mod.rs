//! Laboratory benches: numerical versions of the tests that calibrate and validate a rock.
//! Each returns a report that the CLI prints as one JSON object.

pub mod brazilian;
pub mod impact;
pub mod platens;
pub mod tension;
pub mod ucs;

use crate::dem::{DemError, Engine};
use crate::rng::Rng;
use crate::rock::{generate_hull, HullSpec, RockTemplate, Seeding};

/// Build a template for `spec` with `cells` cells from `seed`.
pub fn template(spec: &HullSpec, cells: usize, seed: u64) -> Result<RockTemplate, String> {
    let mut rng = Rng::new(seed);
    let hull = generate_hull(spec, &mut rng)?;
    RockTemplate::build(&hull, cells, Seeding::default(), &mut rng)
}

/// Cell-steps per wall second of a finished run.
pub fn cell_steps_per_s(e: &Engine, wall_s: f64) -> f64 {
    e.bodies.len() as f64 * e.steps as f64 / wall_s.max(1e-9)
}

/// Turn an engine error into the bench's error text.
pub fn dem_err(e: DemError) -> String {
    e.to_string()
}
