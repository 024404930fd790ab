//! Shared rig of the Brazilian and UCS benches: a tessellated specimen squeezed between two
//! rigid plane platens that close symmetrically at `rate × height`, ramped in over five wave
//! transits. The force is what the bodies push on the top platen; the run stops once the force
//! has fallen below half its peak after the peak (or after a generous travel).

use super::{dem_err, specimen};
use crate::dem::swap::Swap;
use crate::dem::walls::Wall;
use crate::dem::{Engine, Material};
use crate::geom::V3;
use crate::rng::Rng;
use crate::rock::HullSpec;
use crate::rock::{RockTemplate, Seeding};
use nalgebra::UnitQuaternion;
use std::time::Instant;

/// Settings shared by the platen benches.
#[derive(Clone, Debug)]
pub struct PlatenOptions {
    /// Voronoi cells in the specimen.
    pub cells: usize,
    /// Seed of the tessellation.
    pub seed: u64,
    /// Bond law name.
    pub law: String,
    /// Loading rate: platen closing speed over specimen height, 1/s.
    pub rate: f64,
    /// Rock material.
    pub material: Material,
    /// Time-step safety fraction.
    pub safety: f64,
    /// Start the specimen as one body (its hull) and swap it for its bonded cells once the
    /// force through it reaches this fraction of its splitting load (see
    /// [`crate::dem::swap::splitting_load`]); `None`: bonded from the start.
    pub whole_until: Option<f64>,
    /// Largest platen travel before the run stops without a peak, m (default: 30 failure
    /// strains of the specimen's height plus 20 critical openings).
    pub travel_max: Option<f64>,
}

impl Default for PlatenOptions {
    fn default() -> Self {
        PlatenOptions {
            cells: 200,
            seed: 1,
            law: "linear-softening".into(),
            rate: 0.5,
            material: Material::granite(),
            safety: 0.5,
            whole_until: None,
            travel_max: None,
        }
    }
}

/// What a platen run recorded.
#[derive(Clone, Debug)]
pub struct PlatenRun {
    /// (time s, platen approach m, force N) every 10 steps.
    pub curve: Vec<Vec<f64>>,
    /// Peak force, N.
    pub peak_force: f64,
    /// Approach at the peak, m.
    pub approach_at_peak: f64,
    /// Specimen height along the load, m.
    pub height: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// Wall-clock seconds of the stepping.
    pub wall_s: f64,
    /// Cells.
    pub cells: usize,
    /// Bond law.
    pub law: String,
    /// Approach at which the first bond node broke, m (`None`: none broke).
    pub first_break_approach: Option<f64>,
    /// Approach at which a whole specimen was swapped for its cells, m.
    pub swap_approach: Option<f64>,
}

/// Squeeze the specimen `spec`, turned by `orient`, along z.
pub fn squeeze(
    spec: &HullSpec,
    orient: UnitQuaternion<f64>,
    o: &PlatenOptions,
) -> Result<PlatenRun, String> {
    if !(o.rate.is_finite() && o.rate > 0.0) {
        return Err(format!("loading rate must be positive, got {} 1/s", o.rate));
    }
    let (mut e, t) = specimen(spec, o.cells, o.seed, &o.law, o.safety, &o.material, orient)?;
    let whole = match o.whole_until {
        Some(f) => Some(Whole::start(&mut e, &t, o.seed, orient, f)?),
        None => None,
    };
    let zs: Vec<f64> = t.hull.vertices.iter().map(|v| (orient * v).z).collect();
    let (zlo, zhi) = zs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z), b.max(z))
        });
    let height = zhi - zlo;
    let bottom = e.add_wall(Wall::plane(
        "bottom platen",
        V3::new(0.0, 0.0, zlo),
        V3::z(),
    ));
    let top = e.add_wall(Wall::plane("top platen", V3::new(0.0, 0.0, zhi), -V3::z()));
    let m = &o.material;
    let v_max = o.rate * height;
    let ramp = 5.0 * height / (m.youngs_modulus / m.density).sqrt();
    let travel_max = o.travel_max.unwrap_or(
        30.0 * m.tensile_strength / m.youngs_modulus * height
            + 20.0 * m.fracture_energy_i / m.tensile_strength,
    );
    e.prepare().map_err(dem_err)?;
    let mut curve = Vec::new();
    let (mut first_break, mut swap_at) = (None, None);
    let (mut approach, mut peak, mut at_peak) = (0.0, 0.0f64, 0.0);
    let start = Instant::now();
    while approach < travel_max {
        let v = v_max * (e.time / ramp).min(1.0);
        e.walls[bottom].velocity = V3::new(0.0, 0.0, 0.5 * v);
        e.walls[top].velocity = V3::new(0.0, 0.0, -0.5 * v);
        e.step().map_err(dem_err)?;
        approach += v * e.dt();
        if let (Some(w), None) = (&whole, swap_at) {
            if w.due(&e) {
                w.swap(&mut e, &t)?;
                swap_at = Some(approach);
            }
        }
        if first_break.is_none() && e.bonds.broken_nodes() > 0 {
            first_break = Some(approach);
        }
        let force = e.walls[top].force.z;
        if force > peak {
            peak = force;
            at_peak = approach;
        }
        if e.steps % 10 == 0 {
            curve.push(vec![e.time, approach, force]);
        }
        if peak > 0.0 && approach > 1.2 * at_peak && force < 0.5 * peak {
            break;
        }
    }
    Ok(PlatenRun {
        curve,
        peak_force: peak,
        approach_at_peak: at_peak,
        height,
        steps: e.steps,
        dt: e.dt(),
        wall_s: start.elapsed().as_secs_f64(),
        cells: e.bodies.len(),
        law: e.law_name().to_string(),
        first_break_approach: first_break,
        swap_approach: swap_at,
    })
}

/// A specimen travelling as one body until it is loaded.
struct Whole {
    first_shape: u32,
    hull: RockTemplate,
    fraction: f64,
    seed: u64,
}

impl Whole {
    /// Replace the bonded specimen in `e` by one body, the hull of `t` (same pose, same
    /// mass), to be swapped back at `fraction` of its splitting load.
    fn start(
        e: &mut Engine,
        t: &RockTemplate,
        seed: u64,
        orient: UnitQuaternion<f64>,
        fraction: f64,
    ) -> Result<Self, String> {
        if !(fraction.is_finite() && fraction > 0.0) {
            return Err(format!(
                "swap load fraction must be positive, got {fraction}"
            ));
        }
        let first_shape = e.bodies.shape[0];
        // The step the cells need, fixed before they leave.
        let (crit, _, _) = e.critical_time_step();
        e.config.dt = Some(e.config.safety * crit);
        let one = RockTemplate::build(&t.hull, 1, Seeding::default(), &mut Rng::new(seed))?;
        let hull_shape = e.register_whole(&one, t);
        let n = e.bodies.len();
        e.remove_bodies(&vec![true; n]);
        let zero = V3::zeros();
        e.spawn_rock(
            &one,
            hull_shape,
            zero,
            orient,
            1.0,
            zero,
            zero,
            &mut Rng::new(0),
        )
        .map_err(dem_err)?;
        Ok(Whole {
            first_shape,
            hull: one,
            fraction,
            seed,
        })
    }

    /// Whether the body's load has reached the swap.
    fn due(&self, e: &Engine) -> bool {
        e.bodies.len() == 1 && e.whole_swap_due(0, self.fraction)
    }

    /// Swap the body for its cells, bonded with the strengths the bonded specimen gets.
    fn swap(&self, e: &mut Engine, t: &RockTemplate) -> Result<(), String> {
        let s = Swap::whole(0, t, self.first_shape, &self.hull);
        e.swap(&[s], &mut Rng::new(self.seed ^ 0x5bec))
            .map_err(dem_err)?;
        Ok(())
    }
}
