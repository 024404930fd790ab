//! Direct tension bench: a prismatic specimen tessellated into Voronoi cells, its end cells
//! held by two grips. The bottom grip is fixed; the top grip moves up at the strain rate ×
//! length, ramped in over five wave transits to keep the load quasi-static. Force is the
//! reaction on the top grip; the apparent Young's modulus is the least-squares slope of
//! stress against grip strain between 10% and 50% of the peak (gauge length: the distance
//! between the grips' mean cell centroids); the fracture energy is the energy the bonds
//! dissipated divided by the cross-section. The run ends when no chain of intact bonds joins
//! the two grips (the fragments ring on afterwards, so a force threshold would not do).
//!
//! `guided`: the faces that do not cross the mid-plane z = 0 get [`GUIDE_STRENGTH_FACTOR`]
//! times the bond strengths, so the crack runs through the faces that do and the bulk stays
//! elastic: the dissipation is then the crack's alone, as a notch makes it in a laboratory
//! fracture-energy test (without cutting cells). Unguided, damage also spreads over faces
//! beside the crack that never fail (the process zone, E G_I / σ̄² ≈ 21 mm for the granite, as
//! wide as the specimen), and that share grows as the cells get finer.

use super::{dem_err, specimen};
use crate::dem::state::Motion;
use crate::dem::{Engine, Material};
use crate::geom::V3;
use crate::rock::HullSpec;
use nalgebra::UnitQuaternion;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Settings of the tension bench.
#[derive(Clone, Debug)]
pub struct TensionOptions {
    /// Voronoi cells in the specimen.
    pub cells: usize,
    /// Seed of the tessellation.
    pub seed: u64,
    /// Bond law name.
    pub law: String,
    /// Strain rate, 1/s.
    pub rate: f64,
    /// Specimen edges (x, y, z), m; pulled along z.
    pub size: V3,
    /// Rock material.
    pub material: Material,
    /// Time-step safety fraction.
    pub safety: f64,
    /// Where to write the force–displacement curve, if anywhere.
    pub csv: Option<PathBuf>,
    /// Guide the crack to the mid-plane (see the module doc).
    pub guided: bool,
}

/// How many times stronger the bonds off the mid-plane are in a guided test.
pub const GUIDE_STRENGTH_FACTOR: f64 = 10.0;

impl Default for TensionOptions {
    fn default() -> Self {
        TensionOptions {
            cells: 200,
            seed: 1,
            law: "linear-softening".into(),
            rate: 1.0,
            size: V3::new(0.02, 0.02, 0.04),
            material: Material::granite(),
            safety: 0.5,
            csv: None,
            guided: false,
        }
    }
}

/// What the tension bench measured.
#[derive(Clone, Debug, Serialize)]
pub struct TensionReport {
    /// Cells in the specimen.
    pub cells: usize,
    /// Bond law.
    pub law: String,
    /// Whether the crack was guided to the mid-plane.
    pub guided: bool,
    /// Peak nominal stress, Pa.
    pub peak_stress_pa: f64,
    /// Apparent Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Energy dissipated by the bonds, J.
    pub dissipated_j: f64,
    /// Cross-section area, m².
    pub area_m2: f64,
    /// Dissipated energy per cross-section area, J/m².
    pub fracture_energy_j_per_m2: f64,
    /// Area of the faces whose bonds have all failed (the actual, rough crack), m².
    pub crack_area_m2: f64,
    /// Dissipated energy per actual crack area, J/m².
    pub dissipated_per_crack_area_j_per_m2: f64,
    /// What the bond laws dissipated on the crack's faces (those whose bonds all failed), J.
    pub crack_faces_dissipated_j: f64,
    /// What the bond laws dissipated on faces that did not fail entirely (damage spread
    /// beside the crack), J.
    pub diffuse_dissipated_j: f64,
    /// Friction of closed crack faces (the rest of `dissipated_j`), J.
    pub closure_friction_j: f64,
    /// Σ G_c of the onset mix × node area over the nodes the law broke, J (see
    /// [`crate::dem::energy::FractureAccount`]; 0 for the brittle law, which owes none).
    pub fracture_owed_j: f64,
    /// What the law dissipated on those same nodes, J.
    pub fracture_spent_j: f64,
    /// `fracture_spent_j / fracture_owed_j`: 1 when the law spends its own fracture energy,
    /// whatever the cell size and the mix of the crack's faces (NaN, written null, for brittle).
    pub fracture_spent_over_owed: f64,
    /// Nodes the law broke and the two sums count.
    pub fracture_nodes: u64,
    /// Grip displacement at the peak, m.
    pub displacement_at_peak_m: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Whether the specimen separated (no chain of intact bonds joins the grips).
    pub separated: bool,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// |Σ cell volumes − hull volume| / hull volume.
    pub volume_error_rel: f64,
}

/// Run the tension bench.
pub fn run_tension(o: &TensionOptions) -> Result<TensionReport, String> {
    if !(o.rate.is_finite() && o.rate > 0.0) {
        return Err(format!("strain rate must be positive, got {} 1/s", o.rate));
    }
    let (mut e, t) = specimen(
        &HullSpec::Box { size: o.size },
        o.cells,
        o.seed,
        &o.law,
        o.safety,
        &o.material,
        UnitQuaternion::identity(),
    )?;
    let (zlo, zhi) = (-0.5 * o.size.z, 0.5 * o.size.z);
    let tol = 1e-9 * o.size.norm();
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    for (k, c) in t.cells.iter().enumerate() {
        let zs = c
            .shape
            .vertices
            .iter()
            .map(|v| (c.position + c.orientation * v).z);
        let (lo, hi) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
            (a.min(z), b.max(z))
        });
        if lo < zlo + tol {
            bottom.push(k);
        } else if hi > zhi - tol {
            top.push(k);
        }
    }
    if top.is_empty() || bottom.is_empty() {
        return Err("specimen too coarse: no separate grip cells at both ends".into());
    }
    if o.guided {
        guide_to_mid_plane(&mut e);
    }
    for &k in &bottom {
        e.bodies.motion[k] = Motion::Fixed;
    }
    for &k in &top {
        e.bodies.motion[k] = Motion::Kinematic;
    }
    let mean_z =
        |ids: &[usize]| ids.iter().map(|&k| e.bodies.pos[k].z).sum::<f64>() / ids.len() as f64;
    let gauge = mean_z(&top) - mean_z(&bottom);
    let area = o.size.x * o.size.y;
    let m = &o.material;
    let v_max = o.rate * o.size.z;
    let wave = o.size.z / (m.youngs_modulus / m.density).sqrt();
    let ramp = 5.0 * wave;
    let u_peak_est = m.tensile_strength / m.youngs_modulus * o.size.z;
    let u_f = 2.0 * m.fracture_energy_i.max(m.g_ii()) / m.tensile_strength;
    let u_max = 20.0 * u_peak_est + 20.0 * u_f;
    e.prepare().map_err(dem_err)?;
    let mut curve: Vec<Vec<f64>> = Vec::new();
    let mut disp = 0.0;
    let mut peak: f64 = 0.0;
    let mut u_at_peak = 0.0;
    let mut separated = false;
    let start = Instant::now();
    while disp < u_max {
        let v = v_max * (e.time / ramp).min(1.0);
        for &k in &top {
            e.bodies.vel[k] = V3::new(0.0, 0.0, v);
        }
        e.step().map_err(dem_err)?;
        disp += v * e.dt();
        let force: f64 = -top.iter().map(|&k| e.bodies.force[k].z).sum::<f64>();
        if force > peak {
            peak = force;
            u_at_peak = disp;
        }
        if e.steps % 10 == 0 {
            curve.push(vec![e.time, disp, force, force / area]);
        }
        if e.steps % 50 == 0 && disp > u_at_peak && split(&e, &top, &bottom) {
            separated = true;
            break;
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(path) = &o.csv {
        crate::io::csv::write_csv(
            path,
            &["time_s", "displacement_m", "force_n", "stress_pa"],
            &curve,
        )?;
    }
    // Apparent modulus: least squares σ = E ε over the pre-peak points between 10% and 50%.
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for r in &curve {
        if r[1] <= u_at_peak && r[2] >= 0.1 * peak && r[2] <= 0.5 * peak {
            let eps = r[1] / gauge;
            sxx += eps * eps;
            sxy += eps * r[3];
        }
    }
    let youngs = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
    let dissipated = e.energy.bond_dissipated;
    let crack_area: f64 = (0..e.bonds.face_count())
        .filter(|&f| e.bonds.face_intact[f] == 0)
        .map(|f| e.bonds.face_area[f])
        .sum();
    // The laws' energy, face by face: Σ node dissipation (J/m²) × node area.
    let (mut on_crack, mut diffuse) = (0.0, 0.0);
    for f in 0..e.bonds.face_count() {
        let (start, n) = e.bonds.face_nodes[f];
        let law: f64 = e.bonds.state[start as usize..(start + n) as usize]
            .iter()
            .map(|s| s.dissipated)
            .sum::<f64>()
            * e.bonds.face_node_area[f];
        if e.bonds.face_intact[f] == 0 {
            on_crack += law;
        } else {
            diffuse += law;
        }
    }
    Ok(TensionReport {
        cells: e.bodies.len(),
        law: e.law_name().to_string(),
        guided: o.guided,
        peak_stress_pa: peak / area,
        youngs_modulus_pa: youngs,
        dissipated_j: dissipated,
        area_m2: area,
        fracture_energy_j_per_m2: dissipated / area,
        crack_area_m2: crack_area,
        dissipated_per_crack_area_j_per_m2: if crack_area > 0.0 {
            dissipated / crack_area
        } else {
            0.0
        },
        crack_faces_dissipated_j: on_crack,
        diffuse_dissipated_j: diffuse,
        closure_friction_j: dissipated - on_crack - diffuse,
        fracture_owed_j: e.fracture.owed_j,
        fracture_spent_j: e.fracture.spent_j,
        fracture_spent_over_owed: e.fracture.ratio(),
        fracture_nodes: e.fracture.nodes,
        displacement_at_peak_m: u_at_peak,
        steps: e.steps,
        dt_s: e.dt(),
        separated,
        wall_s,
        volume_error_rel: t.volume_error_rel,
    })
}

/// Make the bonds of every face whose cells lie on one side of z = 0 stronger by
/// [`GUIDE_STRENGTH_FACTOR`].
fn guide_to_mid_plane(e: &mut Engine) {
    for f in 0..e.bonds.face_count() {
        let (i, j) = e.bonds.face_bodies[f];
        let (zi, zj) = (e.bodies.pos[i as usize].z, e.bodies.pos[j as usize].z);
        if (zi > 0.0) == (zj > 0.0) {
            e.bonds.face_strength_n[f] *= GUIDE_STRENGTH_FACTOR;
            e.bonds.face_strength_t[f] *= GUIDE_STRENGTH_FACTOR;
        }
    }
}

/// True when no fragment holds cells of both grips.
fn split(e: &Engine, top: &[usize], bottom: &[usize]) -> bool {
    let label = crate::rock::fragments::labels(e.bodies.len(), &e.bonds);
    let mut top_labels: Vec<usize> = top.iter().map(|&k| label[k]).collect();
    top_labels.sort_unstable();
    bottom
        .iter()
        .all(|&k| top_labels.binary_search(&label[k]).is_err())
}
