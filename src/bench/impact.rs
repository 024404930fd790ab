//! Impact bench: one bonded rock dropped onto a rigid plate at a given speed. Reports the
//! energy balance (kinetic in + gravity's work = kinetic out + elastic + dissipated by bond
//! laws, contacts and internal damping), the fragments and the speed in cell-steps per second.

use super::{cell_steps_per_s, dem_err, template};
use crate::crusher::backend::{open_device, BackendChoice};
use crate::dem::walls::Wall;
use crate::dem::{Engine, EngineConfig, Material};
use crate::geom::V3;
use crate::rng::Rng;
use crate::rock::fragments::{describe, fragments, Fragment};
use crate::rock::HullSpec;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Settings of the impact bench.
#[derive(Clone, Debug)]
pub struct ImpactOptions {
    /// Voronoi cells in the rock.
    pub cells: usize,
    /// Impact speed, m/s.
    pub speed: f64,
    /// Seed for the shape, the tessellation and the orientation.
    pub seed: u64,
    /// Bond law name.
    pub law: String,
    /// Intermediate diameter of the rock, m.
    pub size: f64,
    /// Rock material.
    pub material: Material,
    /// Simulated time after first touch, s (`None`: 40 wave transits of the rock).
    pub duration: Option<f64>,
    /// Time-step safety fraction.
    pub safety: f64,
    /// Folder for before/after VTK snapshots, if any.
    pub out: Option<PathBuf>,
    /// Distance of the rock and the plate from the origin along x, m (the device's f32
    /// positions lose precision far out; the CPU's f64 ones do not).
    pub origin_m: f64,
    /// Run a `safety` above 1 instead of refusing it, to see what the runtime guard alone
    /// catches (the stability atlas's guard cases).
    pub probe_guard: bool,
}

impl Default for ImpactOptions {
    fn default() -> Self {
        ImpactOptions {
            cells: 200,
            speed: 5.0,
            seed: 1,
            law: "linear-softening".into(),
            size: 0.1,
            material: Material::granite(),
            duration: None,
            safety: 0.5,
            out: None,
            origin_m: 0.0,
            probe_guard: false,
        }
    }
}

/// What the impact bench measured. Energies in J, times in s.
#[derive(Clone, Debug, Serialize)]
pub struct ImpactReport {
    /// Cells in the rock.
    pub cells: usize,
    /// Face bonds at the start.
    pub bonds: usize,
    /// Bond nodes at the start.
    pub bond_nodes: usize,
    /// Bond law.
    pub law: String,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Estimated critical time step, s.
    pub dt_crit_s: f64,
    /// Wall-clock time of the stepping, s.
    pub wall_s: f64,
    /// Cells × steps / wall second.
    pub cell_steps_per_s: f64,
    /// Kinetic energy at release, J.
    pub kinetic_in_j: f64,
    /// Work done by gravity during the run, J.
    pub gravity_work_j: f64,
    /// Kinetic energy at the end, J.
    pub kinetic_out_j: f64,
    /// Elastic energy in bonds and contacts at the end, J.
    pub elastic_j: f64,
    /// Energy dissipated by bonds, J.
    pub dissipated_bond_j: f64,
    /// Energy dissipated by contacts (dashpots and friction), J.
    pub dissipated_contact_j: f64,
    /// Energy dissipated by the bonds' internal damping, J.
    pub dissipated_damping_j: f64,
    /// |in − out| / kinetic in.
    pub energy_error_rel: f64,
    /// Number of fragments at the end.
    pub fragments: usize,
    /// Mass of the largest fragment / rock mass.
    pub largest_fragment_mass_fraction: f64,
    /// |Σ cell volumes − hull volume| / hull volume of the tessellation.
    pub volume_error_rel: f64,
    /// Rock (hull) volume, m³.
    pub volume_m3: f64,
    /// Bond nodes broken.
    pub broken_nodes: usize,
    /// Bond nodes whose cell was too coarse for the law to dissipate its fracture energy
    /// (snap-back): they failed as brittle bonds.
    pub coarse_nodes: usize,
    /// |mass at the end − mass at the start|, kg (nothing leaves this bench).
    pub mass_change_kg: f64,
    /// Wall seconds per engine stage.
    pub stage_s: StageSeconds,
}

/// Wall seconds spent in each stage of the step.
#[derive(Clone, Debug, Serialize)]
pub struct StageSeconds {
    /// Half kicks and drift.
    pub integrate: f64,
    /// Broad phase (Verlet list).
    pub broad: f64,
    /// Bond kinematics, laws, damping and gather.
    pub bonds: f64,
    /// Narrow phase and contact law.
    pub contacts: f64,
    /// Energy ledger, dissipation settling and the guard.
    pub guard: f64,
}

/// The impact bench on the backend `choice` (the device where it can run it, chosen by
/// [`open_device`], the selection the crusher uses too), as JSON: the CPU report, or the device's, which has no energy
/// ledger (the device does not keep one yet).
pub fn run_impact_on(
    o: &ImpactOptions,
    choice: BackendChoice,
) -> Result<serde_json::Value, String> {
    let (mut e, t_end, kinetic_in) = impact_scene(o)?;
    let (sel, dev) = open_device(choice, &e, e.bodies.len());
    let Some(mut dev) = dev else {
        let mut v = serde_json::to_value(run_impact(o)?).map_err(|x| x.to_string())?;
        v["backend"] = "cpu".into();
        v["adapter"] = serde_json::Value::Null;
        v["backend_note"] = sel.note.into();
        return Ok(v);
    };
    let start = Instant::now();
    dev.reload(&mut e, None)?;
    let steps = ((t_end - e.time) / e.dt()).ceil().max(0.0) as u64;
    dev.step(steps)?;
    dev.write_back(&mut e)?;
    let wall_s = start.elapsed().as_secs_f64();
    let frags = fragments(&e.bodies, &e.bonds, &e.shapes);
    let total_mass: f64 = e.bodies.mass.iter().sum();
    let largest = frags.iter().map(|f| f.mass).fold(0.0, f64::max);
    let b = &e.bodies;
    let kinetic_out: f64 = (0..b.len())
        .map(|i| {
            let wb = b.quat[i].inverse_transform_vector(&b.angvel[i]);
            0.5 * b.mass[i] * b.vel[i].norm_squared()
                + 0.5 * wb.component_mul(&b.inertia[i]).dot(&wb)
        })
        .sum();
    Ok(serde_json::json!({
        "backend": "gpu",
        "adapter": dev.adapter(),
        "cells": e.bodies.len(),
        "bonds": e.bonds.face_count(),
        "bond_nodes": e.bonds.len(),
        "law": e.law_name(),
        "steps": steps,
        "dt_s": e.dt(),
        "wall_s": wall_s,
        "cell_steps_per_s": (e.bodies.len() as u64 * steps) as f64 / wall_s.max(1e-9),
        "kinetic_in_j": kinetic_in,
        "kinetic_out_j": kinetic_out,
        "fragments": frags.len(),
        "largest_fragment_mass_fraction": largest / total_mass,
        "broken_nodes": e.bonds.broken_nodes(),
        "backend_note": "the device keeps no energy ledger yet: energies other than kinetic are not reported",
    }))
}

/// Run the impact bench on the CPU.
pub fn run_impact(o: &ImpactOptions) -> Result<ImpactReport, String> {
    run_impact_with_fragments(o).map(|r| r.0)
}

/// The prepared impact engine (rock just above the plate), its end time (s) and the kinetic
/// energy brought in (J).
fn impact_scene(o: &ImpactOptions) -> Result<(Engine, f64, f64), String> {
    let (e, _, t_end) = impact_engine(o)?;
    let k = e.energy.kinetic;
    Ok((e, t_end, k))
}

/// The prepared engine, its template and the end time.
fn impact_engine(o: &ImpactOptions) -> Result<(Engine, crate::rock::RockTemplate, f64), String> {
    if !(o.speed.is_finite() && o.speed >= 0.0) {
        return Err(format!("impact speed must be ≥ 0 m/s, got {}", o.speed));
    }
    if !(o.size.is_finite() && o.size > 0.0) {
        return Err(format!("rock size must be positive, got {} m", o.size));
    }
    let t = template(&HullSpec::irregular(o.size), o.cells, o.seed)?;
    let cfg = EngineConfig {
        law: o.law.clone(),
        safety: o.safety,
        allow_unstable_dt: o.probe_guard,
        ..EngineConfig::default()
    };
    let mut e = Engine::new(o.material.clone(), cfg).map_err(dem_err)?;
    let first = e.register_template(&t);
    let mut rng = Rng::new(o.seed ^ 0x5eed);
    let rot = rng.rotation();
    // Lowest point of the rotated hull 1% of the size above the plate.
    let low = t
        .hull
        .vertices
        .iter()
        .map(|v| (rot * v).z)
        .fold(f64::INFINITY, f64::min);
    let gap = 0.01 * o.size;
    if !o.origin_m.is_finite() {
        return Err(format!(
            "the origin offset must be finite, got {} m",
            o.origin_m
        ));
    }
    let pos = V3::new(o.origin_m, 0.0, gap - low);
    e.spawn_rock(
        &t,
        first,
        pos,
        rot,
        1.0,
        V3::new(0.0, 0.0, -o.speed),
        V3::zeros(),
        &mut rng,
    )
    .map_err(dem_err)?;
    e.add_wall(Wall::plane("plate", V3::new(o.origin_m, 0.0, 0.0), V3::z()));
    e.prepare().map_err(dem_err)?;
    let wave = o.size / (o.material.youngs_modulus / o.material.density).sqrt();
    let approach = if o.speed > 0.0 { gap / o.speed } else { 0.0 };
    let t_end = approach + o.duration.unwrap_or(40.0 * wave);
    Ok((e, t, t_end))
}

/// The CPU run, with the fragments and the parent rock's sieve size (m).
pub fn run_impact_with_fragments(
    o: &ImpactOptions,
) -> Result<(ImpactReport, Vec<Fragment>, f64), String> {
    let (mut e, t, t_end) = impact_engine(o)?;
    let parent_sieve = describe(&e.bodies, &e.shapes, (0..e.bodies.len()).collect()).sieve_size;
    if let Some(dir) = &o.out {
        crate::io::vtk::write_vtu(&e, &dir.join("impact_0000.vtu"))?;
    }
    let kinetic_in = e.energy.kinetic;
    let mass_in: f64 = e.bodies.mass.iter().sum();
    let faces = e.bonds.face_count();
    let nodes = e.bonds.len();
    let start = Instant::now();
    e.run_until(t_end).map_err(dem_err)?;
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(dir) = &o.out {
        crate::io::vtk::write_vtu(&e, &dir.join("impact_0001.vtu"))?;
    }
    let frags = fragments(&e.bodies, &e.bonds, &e.shapes);
    let total_mass: f64 = e.bodies.mass.iter().sum();
    let largest = frags.iter().map(|f| f.mass).fold(0.0, f64::max);
    let en = e.energy;
    let gravity_work = -en.potential;
    let e_in = kinetic_in + gravity_work;
    let e_out = en.kinetic + en.bond_elastic + en.contact_elastic + en.dissipated();
    let report = ImpactReport {
        cells: e.bodies.len(),
        bonds: faces,
        bond_nodes: nodes,
        law: e.law_name().to_string(),
        steps: e.steps,
        dt_s: e.dt(),
        dt_crit_s: e.dt_crit(),
        wall_s,
        cell_steps_per_s: cell_steps_per_s(&e, wall_s),
        kinetic_in_j: kinetic_in,
        gravity_work_j: gravity_work,
        kinetic_out_j: en.kinetic,
        elastic_j: en.bond_elastic + en.contact_elastic,
        dissipated_bond_j: en.bond_dissipated,
        dissipated_contact_j: en.contact_dissipated,
        dissipated_damping_j: en.damping_dissipated,
        energy_error_rel: (e_in - e_out).abs() / kinetic_in.max(f64::MIN_POSITIVE),
        fragments: frags.len(),
        largest_fragment_mass_fraction: largest / total_mass,
        volume_error_rel: t.volume_error_rel,
        volume_m3: t.volume,
        broken_nodes: e.bonds.broken_nodes(),
        coarse_nodes: e.bonds.state.iter().filter(|s| s.coarse).count(),
        mass_change_kg: (total_mass - mass_in).abs(),
        stage_s: StageSeconds {
            integrate: e.times.integrate,
            broad: e.times.broad,
            bonds: e.times.bonds,
            contacts: e.times.contacts,
            guard: e.times.guard,
        },
    };
    Ok((report, frags, parent_sieve))
}
