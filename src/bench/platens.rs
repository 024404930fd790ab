//! Shared rig of the Brazilian and UCS benches: a tessellated specimen squeezed between two
//! rigid plane platens that close symmetrically at `rate × height`, ramped in over five wave
//! transits. The force is what the bodies push on the top platen; the run stops once the force
//! has fallen below half its peak after the peak (or after a generous travel).

use super::{dem_err, specimen};
use crate::dem::walls::Wall;
use crate::dem::Material;
use crate::geom::V3;
use crate::rock::HullSpec;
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
    let travel_max = 30.0 * m.tensile_strength / m.youngs_modulus * height
        + 20.0 * m.fracture_energy_i / m.tensile_strength;
    e.prepare().map_err(dem_err)?;
    let mut curve = Vec::new();
    let (mut approach, mut peak, mut at_peak) = (0.0, 0.0f64, 0.0);
    let start = Instant::now();
    while approach < travel_max {
        let v = v_max * (e.time / ramp).min(1.0);
        e.walls[bottom].velocity = V3::new(0.0, 0.0, 0.5 * v);
        e.walls[top].velocity = V3::new(0.0, 0.0, -0.5 * v);
        e.step().map_err(dem_err)?;
        approach += v * e.dt();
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
    })
}
