//! How many cells a crusher holds when full: what the backend choice weighs for a crusher,
//! which starts empty. Estimate (named approximation): the chamber between concave and mantle
//! from the outlet to the feed's release height, filled to a solid fraction of 0.5 (loose
//! rock), split over the feed's size classes by mass, each class's rocks of volume π d³/6 at
//! the class's geometric-mean size d, with the scene's cells per rock (one cell below the
//! smallest tessellated size). Breakage does not change it: fragments keep their cells.
//! Refinement does (the steady CH660 at 8, 16 and 24 cells per rock held up to 2.3, 1.5 and
//! 1.4 times the cells without it: VALIDATION.md), and the estimate leaves it out because a
//! scene that refines runs on the CPU whatever the count (`backend.rs`).

use super::machine::Machine;
use super::scene::Scene;
use crate::geom::profile::Profile;
use std::f64::consts::PI;

const MM: f64 = 1e-3;
/// Solid fraction of a choke-fed chamber (loose rock).
pub const SOLID_FRACTION: f64 = 0.5;

/// Volume between the concave (machine frame) and the mantle (its own frame, origin at
/// height `mantle_z`) from `z0` to `z1`, m³, by the midpoint rule over 400 slices. Where a
/// profile does not span a height, the concave counts as absent (no chamber) and the mantle
/// as radius 0.
pub fn chamber_volume(concave: &Profile, mantle: &Profile, mantle_z: f64, z0: f64, z1: f64) -> f64 {
    const SLICES: usize = 400;
    if z1.partial_cmp(&z0) != Some(std::cmp::Ordering::Greater) {
        return 0.0;
    }
    let dz = (z1 - z0) / SLICES as f64;
    (0..SLICES)
        .map(|k| {
            let z = z0 + (k as f64 + 0.5) * dz;
            let Some(rc) = concave.radius_at(z) else {
                return 0.0;
            };
            let rm = mantle.radius_at(z - mantle_z).unwrap_or(0.0).min(rc);
            PI * (rc * rc - rm * rm) * dz
        })
        .sum()
}

/// The chamber's volume from the outlet to the feed's release height, m³ (mantle at offset
/// `h`, m).
fn full_volume(scene: &Scene, machine: &Machine, h: f64) -> f64 {
    chamber_volume(
        &machine.concave,
        &machine.mantle,
        machine.pivot_z + h,
        machine.discharge_z,
        scene.feed.release_z_mm * MM,
    )
}

/// The rock the chamber holds when full, kg: its volume from the outlet to the release
/// height at [`SOLID_FRACTION`] and the rock's density (the same estimate as
/// [`cells_when_full`]).
pub fn full_holdup_kg(scene: &Scene, machine: &Machine, h: f64) -> Result<f64, String> {
    Ok(SOLID_FRACTION * full_volume(scene, machine, h) * scene.material()?.density)
}

/// Cells in the chamber of `machine` (mantle at offset `h`, m) when the feed of `scene` fills
/// it.
pub fn cells_when_full(scene: &Scene, machine: &Machine, h: f64) -> usize {
    let solid = SOLID_FRACTION * full_volume(scene, machine, h);
    let sizes = &scene.feed.sizes_mm;
    let total: f64 = scene.feed.mass_fractions.iter().sum();
    let mut cells = 0.0;
    for (k, f) in scene.feed.mass_fractions.iter().enumerate() {
        let (Some(a), Some(b)) = (sizes.get(k), sizes.get(k + 1)) else {
            continue;
        };
        let d = (a * b).sqrt();
        let rock = PI / 6.0 * (d * MM).powi(3);
        let per_rock = if d < scene.fidelity.min_tessellated_mm {
            1
        } else {
            scene.fidelity.cells_per_rock
        };
        if rock > 0.0 && total > 0.0 {
            cells += f / total * solid / rock * per_rock as f64;
        }
    }
    cells.round() as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::profile::Solid;

    #[test]
    fn chamber_between_two_cylinders_is_the_annulus() {
        // Concave r = 0.1 m, mantle r = 0.06 m from 0.1 to 0.3 m.
        let concave = Profile::new(vec![[0.1, 0.4], [0.1, 0.0]], Solid::Outside).unwrap();
        let mantle = Profile::new(vec![[0.06, 0.0], [0.06, -0.3]], Solid::Inside).unwrap();
        let v = chamber_volume(&concave, &mantle, 0.3, 0.1, 0.3);
        let exact = PI * (0.01 - 0.0036) * 0.2;
        assert!((v - exact).abs() < 1e-12 * exact, "{v} vs {exact}");
        // Above the mantle only the concave bounds it: a cylinder.
        let v = chamber_volume(&concave, &mantle, 0.3, 0.3, 0.4);
        assert!((v - PI * 0.01 * 0.1).abs() < 1e-12);
    }

    #[test]
    fn cone_between_cylinders_integrates_to_the_frustum() {
        // Mantle r from 0 at z = 0.2 to 0.08 at z = 0.0 (its frame at 0.2), concave r = 0.1.
        let concave = Profile::new(vec![[0.1, 0.3], [0.1, 0.0]], Solid::Outside).unwrap();
        let mantle = Profile::new(vec![[0.0, 0.0], [0.08, -0.2]], Solid::Inside).unwrap();
        let v = chamber_volume(&concave, &mantle, 0.2, 0.0, 0.2);
        let exact = PI * 0.01 * 0.2 - PI * 0.08 * 0.08 * 0.2 / 3.0;
        // Midpoint rule on a quadratic: error (z1 − z0)³/(24 n²) × |f''|.
        assert!((v - exact).abs() < 1e-6 * exact, "{v} vs {exact}");
    }

    #[test]
    fn lab_scene_fills_with_a_few_thousand_cells() {
        let scene = Scene::lab();
        let m = Machine::from_spec(&scene.machine).unwrap();
        let h = m.offset_for_css(scene.css_mm * MM).unwrap();
        let n = cells_when_full(&scene, &m, h);
        // Chamber ≈ π (62² − ~35²) mm² × 145 mm ≈ 1.2 L; half of it in 13 mm rocks of 8 cells.
        assert!((1_000..20_000).contains(&n), "{n}");
        // Twice the cells per rock, twice the cells.
        let mut fine = scene.clone();
        fine.fidelity.cells_per_rock *= 2;
        let n2 = cells_when_full(&fine, &m, h);
        assert!((n2 as f64 / n as f64 - 2.0).abs() < 1e-3);
    }
}
