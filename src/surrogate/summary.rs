//! A run of the reduced-order crusher written as a run's summary (the keys of `run --json`),
//! so that the sweep's table and chart can show it beside the DEM's runs: its `law` is
//! "surrogate", its `cells_per_rock` 0, and its material scale and safety those of the DEM
//! it was fitted to. It has no standard errors (it is deterministic and has no revolutions).

use super::calibration::{feed_passing, Calibration};
use super::Inputs;
use crate::crusher::report::{PsdReport, Summary};
use crate::crusher::scene::Scene;
use std::time::Instant;

/// The law name that marks a surrogate's summary.
pub const SURROGATE: &str = "surrogate";

/// Run `cal`'s crusher from empty at `scene`'s CSS, speed and feed (its feed's sizes at the
/// scene's sieves) for `time_s` s in steps of `step_s`, and summarise the end of the run.
pub fn surrogate_summary(
    cal: &Calibration,
    scene: &Scene,
    time_s: f64,
    step_s: f64,
) -> Result<Summary, String> {
    let sieves_mm = scene
        .output
        .sieves_mm
        .clone()
        .unwrap_or_else(|| cal.sieves_mm.clone());
    let mut s = cal.surrogate_for(scene, &sieves_mm)?;
    let inputs = Inputs {
        css_m: scene.css_mm * 1e-3,
        speed_rpm: scene.eccentric_speed_rpm,
        feed_kg_s: scene.feed.rate_tph / 3.6,
        feed_passing: feed_passing(scene, &sieves_mm),
    };
    let r = &cal.model.reference;
    let tau = cal
        .model
        .residence_s
        .at(r, 1.0, inputs.speed_rpm, inputs.css_m);
    let clock = Instant::now();
    s.run(&inputs, time_s, step_s)?;
    let wall_s = clock.elapsed().as_secs_f64();
    let st = &s.state;
    let o = &st.outputs;
    let m = &scene.machine;
    let power_kw = o.mantle_power_w * 1e-3;
    let fid = &cal.provenance.fidelity;
    Ok(Summary {
        scene: scene.name.clone(),
        backend: SURROGATE.into(),
        adapter: None,
        backend_note: None,
        power_kw,
        power_kw_se: None,
        motor_power_kw: power_kw / m.drive_efficiency + m.no_load_power_kw,
        motor_power_kw_se: None,
        pressure_mpa: o.pressure_pa * 1e-6,
        pressure_mpa_se: None,
        crushing_force_kn: o.crushing_force_n * 1e-3,
        crushing_force_kn_se: None,
        throughput_tph: o.throughput_kg_s * 3.6,
        throughput_tph_se: None,
        p80_mm: o.p80_m * 1e3,
        p80_mm_se: None,
        psd: PsdReport {
            sieves_mm,
            passing: o.psd.clone(),
            passing_se: vec![None; o.psd.len()],
        },
        fed_kg: st.fed_kg,
        product_kg: st.product_kg,
        holdup_kg: o.holdup_kg,
        lost_kg: 0.0,
        fines_kg: 0.0,
        bypass_kg: 0.0,
        mass_balance_error_kg: st.mass_balance_error_kg(),
        revolutions: 0,
        revolutions_averaged: 0,
        product_revolutions_averaged: 0,
        averaged_from_s: st.time_s,
        holdup_rise_kg: 0.0,
        // Steady once five residence times have passed (the chamber within e⁻⁵ of its end).
        steady: st.time_s >= 5.0 * tau,
        choked: o.choked,
        relief_events: 0,
        relief_s: 0.0,
        pressure_peak_mpa: 0.0,
        sim_s: st.time_s,
        wall_s,
        cells_max: 0,
        cell_steps_per_s: 0.0,
        dt_s: step_s,
        css_mm: scene.css_mm,
        oss_mm: 0.0,
        speed_rpm: scene.eccentric_speed_rpm,
        feed_tph: scene.feed.rate_tph,
        law: SURROGATE.into(),
        cells_per_rock: 0,
        material_scale: fid.material_scale,
        time_step_safety: fid.time_step_safety,
        seed: None,
        rocks_fed: 0,
        product_particles: 0,
        whole_rocks: false,
        refine_into: 0,
        rocks_whole_fed: 0,
        rocks_swapped: 0,
        cells_refined: 0,
        refinements_refused: 0,
        refinements_over_energy_bound: 0,
        swap_energy_j: 0.0,
        nested_contacts: 0,
    })
}
