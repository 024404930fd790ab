//! What a run writes: the summary (engineering units, the keys of `conecrusher run --json`),
//! the per-revolution time series and the product list as CSV.

use super::sensors::Revolution;
use super::sim::{Crusher, TPH};
use crate::io::csv::write_csv;
use crate::stats;
use serde::Serialize;
use std::path::Path;

/// PSD in the summary.
#[derive(Clone, Debug, Default, Serialize, PartialEq, serde::Deserialize)]
pub struct PsdReport {
    /// Sieve sizes, mm.
    pub sieves_mm: Vec<f64>,
    /// Cumulative mass fraction passing each sieve.
    pub passing: Vec<f64>,
    /// Standard error of each passing fraction (`null` with fewer than two revolutions of
    /// product), from the revolutions' own PSDs weighted by their product ([`crate::stats`]).
    #[serde(default)]
    pub passing_se: Vec<Option<f64>>,
}

/// The largest share of what entered the chamber over the averaged revolutions that its
/// hold-up may gain (or lose) for the summary to call the chamber steady.
pub const STEADY_SHARE: f64 = 0.1;

/// Which whole revolutions a run's summary averages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// The last half of them (rounded up), at least one: the first half is taken as the
    /// start-up, while the chamber fills.
    LastHalf,
    /// Those that begin at or after this simulated time, s (the last one if none does): for a
    /// run whose chamber is known to be full from then on.
    From(f64),
}

/// Summary of a run. Responses are averaged over the whole revolutions of a [`Window`] (by
/// default the last half of them; the first half is the start-up transient), at least one.
/// Each averaged response has a standard error (`…_se`, in its unit) estimated from the
/// revolutions with their correlation taken into account ([`crate::stats::weighted_mean`]):
/// `null` where fewer than two revolutions (of product, for P80 and the PSD) were averaged.
#[derive(Clone, Debug, Default, Serialize, PartialEq, serde::Deserialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Backend that ran the engine: "cpu" or "gpu".
    #[serde(default = "cpu_name")]
    pub backend: String,
    /// The GPU adapter when the device ran it.
    #[serde(default)]
    pub adapter: Option<String>,
    /// Why the backend differs from the one asked for, when it does.
    #[serde(default)]
    pub backend_note: Option<String>,
    /// Mean power draw, kW.
    pub power_kw: f64,
    /// Standard error of `power_kw`, kW.
    #[serde(default)]
    pub power_kw_se: Option<f64>,
    /// Motor power: power draw / drive efficiency + no-load power (scaled with the eccentric
    /// speed), kW.
    pub motor_power_kw: f64,
    /// Standard error of `motor_power_kw`, kW: the power's over the drive efficiency (the
    /// no-load power taken as known).
    #[serde(default)]
    pub motor_power_kw_se: Option<f64>,
    /// Mean hydrostatic pressure, MPa.
    pub pressure_mpa: f64,
    /// Standard error of `pressure_mpa`, MPa.
    #[serde(default)]
    pub pressure_mpa_se: Option<f64>,
    /// Mean crushing force: the mantle's contact forces along its surface normal, summed, kN.
    /// Its vertical component, less the friction's vertical pull, is the rock's part of the
    /// pressure times the piston area.
    #[serde(default)]
    pub crushing_force_kn: f64,
    /// Standard error of `crushing_force_kn`, kN.
    #[serde(default)]
    pub crushing_force_kn_se: Option<f64>,
    /// Mean throughput, t/h.
    pub throughput_tph: f64,
    /// Standard error of `throughput_tph`, t/h.
    #[serde(default)]
    pub throughput_tph_se: Option<f64>,
    /// P80 of the product in the averaging window, mm (0 without product).
    pub p80_mm: f64,
    /// Standard error of `p80_mm`, mm: the revolutions' own P80s, weighted by their product,
    /// stand in for the pooled one (to first order a pooled quantile moves as the weighted
    /// mean of the parts' quantiles do: Bahadur's linearisation).
    #[serde(default)]
    pub p80_mm_se: Option<f64>,
    /// PSD of the product in the averaging window.
    pub psd: PsdReport,
    /// Mass fed, kg.
    pub fed_kg: f64,
    /// Mass discharged as product, kg.
    pub product_kg: f64,
    /// Mass in the machine at the end, kg.
    pub holdup_kg: f64,
    /// Mass lost out of bounds, kg (bodies thrown out of the machine other than through the
    /// outlet).
    pub lost_kg: f64,
    /// Part of the product that left as fines of crumbled cells, kg.
    pub fines_kg: f64,
    /// Part of the product that was feed finer than the smallest simulated rock and bypassed
    /// the chamber, kg.
    pub bypass_kg: f64,
    /// fed − product − hold-up − lost, kg.
    pub mass_balance_error_kg: f64,
    /// Whole revolutions simulated.
    pub revolutions: usize,
    /// Revolutions averaged.
    pub revolutions_averaged: usize,
    /// Averaged revolutions with product: what the P80's and the PSD's errors rest on.
    #[serde(default)]
    pub product_revolutions_averaged: usize,
    /// Simulated time the averaged revolutions begin at, s (0 without a whole revolution).
    #[serde(default)]
    pub averaged_from_s: f64,
    /// How much the hold-up rose over the averaged revolutions, kg (negative: it fell).
    #[serde(default)]
    pub holdup_rise_kg: f64,
    /// The chamber was steady over the averaged revolutions: the hold-up rose or fell by at
    /// most [`STEADY_SHARE`] of what entered the chamber meanwhile (the product plus the
    /// rise). A filling chamber's responses are not yet its steady ones.
    #[serde(default)]
    pub steady: bool,
    /// The feed was choked at the end.
    pub choked: bool,
    /// Times the hydraulics went into relief (tramp release): every step that enters relief
    /// from a step out of it, so a mantle chattering at the relief pressure counts each entry.
    pub relief_events: usize,
    /// Simulated time the hydraulics spent in relief over the whole run, s.
    #[serde(default)]
    pub relief_s: f64,
    /// Highest hydrostatic pressure of any step over the whole run, MPa (the relief opens
    /// above the scene's `relief_pressure_mpa`; 0 from the reduced-order crusher, which has
    /// no steps).
    #[serde(default)]
    pub pressure_peak_mpa: f64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// Most cells in the machine at once.
    pub cells_max: usize,
    /// Cell-steps per wall second.
    pub cell_steps_per_s: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// CSS set, mm.
    pub css_mm: f64,
    /// OSS at that setting, mm.
    pub oss_mm: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// Feed rate, t/h.
    pub feed_tph: f64,
    /// Bond law.
    pub law: String,
    /// Cells per feed rock.
    pub cells_per_rock: usize,
    /// Similitude factor on the rock's stiffness and strength.
    pub material_scale: f64,
    /// Time step as a fraction of the critical estimate (summaries written before this
    /// field ran at the scenes' 0.5).
    #[serde(default = "half")]
    pub time_step_safety: f64,
    /// The scene's random seed (`--seed`: the feed's sizes and shapes, the bonds' strengths);
    /// `null` for the reduced-order crusher, which draws none, and in summaries written before
    /// this field. Runs that differ only in it are replicates (`conecrusher replicates`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Rocks fed.
    pub rocks_fed: u64,
    /// Product particles.
    pub product_particles: usize,
    /// Feed rocks travelled whole until loaded (`fidelity.whole_rocks`).
    #[serde(default)]
    pub whole_rocks: bool,
    /// Sub-cells a crumbling cell was refined into (`fidelity.refine_into`; 0: none).
    #[serde(default)]
    pub refine_into: usize,
    /// Rocks released whole (see `crusher::resolution`): 0 without `fidelity.whole_rocks`.
    #[serde(default)]
    pub rocks_whole_fed: u64,
    /// Whole rocks swapped for their bonded cells.
    #[serde(default)]
    pub rocks_swapped: u64,
    /// Crumbling cells refined into sub-cells.
    #[serde(default)]
    pub cells_refined: u64,
    /// Crumbling cells that crumbled to fines although refinement was on: their sub-cells
    /// would have been smaller than the smallest fragment, not resolvable by the step, or
    /// over the energy bound (next).
    #[serde(default)]
    pub refinements_refused: u64,
    /// The part of `refinements_refused` whose sub-cells' contacts would have stored more than
    /// `crusher::resolution::REFINE_ENERGY_FACTOR` times the cells' own.
    #[serde(default)]
    pub refinements_over_energy_bound: u64,
    /// Elastic energy the swaps and refinements added (negative: removed), J.
    #[serde(default)]
    pub swap_energy_j: f64,
    /// Contact evaluations of a cell (nearly) inside another (see
    /// `dem::contact::narrow::NESTED_RATIO`): overlaps too deep for the contact law, which
    /// the run warns of.
    #[serde(default)]
    pub nested_contacts: u64,
}

impl Summary {
    /// The share of the product that left as fines of crumbled cells (0 without product).
    pub fn fines_share(&self) -> f64 {
        if self.product_kg > 0.0 {
            self.fines_kg / self.product_kg
        } else {
            0.0
        }
    }

    /// ", whole rocks", ", refined into k", both or neither: how the run resolved its rocks,
    /// for legends.
    pub fn resolution_words(&self) -> String {
        let mut w = String::new();
        if self.whole_rocks {
            w.push_str(", whole rocks");
        }
        if self.refine_into > 0 {
            w.push_str(&format!(", refined into {}", self.refine_into));
        }
        w
    }
}

/// The time-step safety of a summary that does not say.
fn half() -> f64 {
    0.5
}

/// The standard errors of a window's responses, in the summary's units.
struct Uncertainty {
    power_kw: Option<f64>,
    pressure_mpa: Option<f64>,
    crushing_force_kn: Option<f64>,
    throughput_tph: Option<f64>,
    p80_mm: Option<f64>,
    passing: Vec<Option<f64>>,
    product_revolutions: usize,
}

impl Uncertainty {
    /// From the revolutions `revs`: time-weighted for the rates (as the summary's means
    /// are), product-weighted for the P80 and the PSD.
    fn of(revs: &[Revolution]) -> Self {
        let time: Vec<f64> = revs.iter().map(|r| r.t_end - r.t_start).collect();
        let product: Vec<f64> = revs.iter().map(|r| r.product_kg).collect();
        let se = |f: &dyn Fn(&Revolution) -> f64, w: &[f64], unit: f64| {
            let x: Vec<f64> = revs.iter().map(f).collect();
            stats::scaled(stats::weighted_mean(&x, w).se, 1.0 / unit)
        };
        let p80 = {
            // Revolutions without product have no P80 and no weight.
            let x: Vec<f64> = revs.iter().map(|r| r.p80_m.unwrap_or(0.0)).collect();
            stats::weighted_mean(&x, &product)
        };
        let sieves = revs.first().map_or(0, |r| r.passing.len());
        Uncertainty {
            power_kw: se(&|r| r.power_w, &time, 1e3),
            pressure_mpa: se(&|r| r.pressure_pa, &time, 1e6),
            crushing_force_kn: se(&|r| r.crushing_force_n, &time, 1e3),
            throughput_tph: se(&|r| r.throughput_kg_s, &time, TPH),
            p80_mm: stats::scaled(p80.se, 1e3),
            passing: (0..sieves)
                .map(|j| se(&|r| r.passing.get(j).copied().unwrap_or(0.0), &product, 1.0))
                .collect(),
            product_revolutions: p80.n,
        }
    }
}

impl Crusher {
    /// The run's summary over the last half of its revolutions; `wall_s` is the wall-clock
    /// time the run took, s.
    pub fn summary(&self, wall_s: f64) -> Summary {
        self.summary_over(wall_s, Window::LastHalf)
    }

    /// The run's summary, its responses averaged over the revolutions of `window`; `wall_s`
    /// is the wall-clock time the run took, s.
    pub fn summary_over(&self, wall_s: f64, window: Window) -> Summary {
        let revs = &self.sensors.revolutions;
        let n = revs.len();
        let avg = match window {
            Window::LastHalf => n.div_ceil(2),
            // A revolution begins at a step; half a step's slack takes the one begun at `t`.
            Window::From(t) => {
                let slack = 0.5 * self.engine.dt();
                revs.iter().filter(|r| r.t_start >= t - slack).count()
            }
        }
        .max(1);
        let o = self.outputs_over_last(avg);
        let u = Uncertainty::of(&revs[n.saturating_sub(avg)..]);
        let (rise, steady) = self.holdup_trend(avg);
        let h = self.mantle_offset();
        let efficiency = self.scene.machine.drive_efficiency;
        Summary {
            backend: cpu_name(),
            adapter: None,
            backend_note: None,
            scene: self.scene.name.clone(),
            power_kw: o.power_kw,
            power_kw_se: u.power_kw,
            motor_power_kw: self.motor_power_kw(o.power_kw),
            motor_power_kw_se: stats::scaled(u.power_kw, 1.0 / efficiency),
            pressure_mpa: o.pressure_mpa,
            pressure_mpa_se: u.pressure_mpa,
            crushing_force_kn: o.crushing_force_kn,
            crushing_force_kn_se: u.crushing_force_kn,
            throughput_tph: o.throughput_tph,
            throughput_tph_se: u.throughput_tph,
            p80_mm: o.p80_mm,
            p80_mm_se: u.p80_mm,
            psd: PsdReport {
                sieves_mm: self.sensors.sieves.iter().map(|s| s * 1e3).collect(),
                passing: o.passing,
                passing_se: u.passing,
            },
            fed_kg: self.feeder.fed,
            product_kg: self.product_kg,
            holdup_kg: self.holdup_kg(),
            lost_kg: self.lost_kg,
            fines_kg: self.fines_kg,
            bypass_kg: self.feeder.bypassed,
            mass_balance_error_kg: self.mass_balance_error_kg(),
            revolutions: n,
            revolutions_averaged: avg.min(n),
            product_revolutions_averaged: u.product_revolutions,
            averaged_from_s: revs.get(n.saturating_sub(avg)).map_or(0.0, |r| r.t_start),
            holdup_rise_kg: rise,
            steady,
            choked: self.feeder.choked,
            relief_events: self.relief_events,
            relief_s: self.sensors.relief_time(),
            pressure_peak_mpa: self.sensors.pressure_peak() / 1e6,
            sim_s: self.time(),
            wall_s,
            cells_max: self.cells_max,
            cell_steps_per_s: self.cell_steps / wall_s.max(1e-9),
            dt_s: self.engine.dt(),
            css_mm: self.css_mm(),
            oss_mm: self.machine.oss(h) * 1e3,
            speed_rpm: self.speed_rpm(),
            feed_tph: self.feed_tph(),
            law: self.engine.law_name().to_string(),
            cells_per_rock: self.scene.fidelity.cells_per_rock,
            material_scale: self.scene.fidelity.material_scale,
            time_step_safety: self.scene.fidelity.time_step_safety,
            seed: Some(self.scene.seed),
            rocks_fed: self.feeder.rocks,
            product_particles: self.products.len(),
            whole_rocks: self.scene.fidelity.whole_rocks,
            refine_into: self.scene.fidelity.refine_into,
            rocks_whole_fed: self.resolution.rocks_released_whole,
            rocks_swapped: self.resolution.rocks_swapped,
            cells_refined: self.resolution.cells_refined,
            refinements_refused: self.resolution.below_min_fragment
                + self.resolution.not_resolvable
                + self.resolution.over_energy_bound,
            refinements_over_energy_bound: self.resolution.over_energy_bound,
            swap_energy_j: self.engine.energy.swapped,
            nested_contacts: self.engine.nested_contacts,
        }
    }

    /// Over the last `n` revolutions (all if fewer; the run so far without any): how much the
    /// hold-up rose (kg), and whether that is at most [`STEADY_SHARE`] of what entered the
    /// chamber meanwhile, taken as the product that left plus the rise (the mass lost out of
    /// bounds, grams in a CH660 run, is left out).
    fn holdup_trend(&self, n: usize) -> (f64, bool) {
        let revs = &self.sensors.revolutions;
        let from = revs.len().saturating_sub(n.max(1));
        let (start, end, left) = if revs.is_empty() {
            (0.0, self.holdup_kg(), self.product_kg)
        } else {
            let start = if from == 0 {
                0.0
            } else {
                revs[from - 1].holdup_kg
            };
            let left: f64 = revs[from..].iter().map(|r| r.product_kg).sum();
            (start, revs[revs.len() - 1].holdup_kg, left)
        };
        let rise = end - start;
        let entered = (left + rise).max(0.0);
        (rise, rise.abs() <= STEADY_SHARE * entered)
    }

    /// Motor power (kW) for a power draw at the mantle of `power_kw`: power / drive
    /// efficiency + the no-load power scaled with the eccentric speed (an approximation of
    /// the drive's losses; the data sheet puts no-load power at tens of kW on a CH660).
    pub fn motor_power_kw(&self, power_kw: f64) -> f64 {
        let m = &self.scene.machine;
        let nominal = self.scene.eccentric_speed_rpm;
        let speed = if nominal > 0.0 {
            self.speed_rpm() / nominal
        } else {
            0.0
        };
        power_kw / m.drive_efficiency + m.no_load_power_kw * speed
    }

    /// Write `timeseries.csv` (one row per revolution) into `dir`.
    pub fn write_timeseries(&self, dir: &Path) -> Result<(), String> {
        let sieves: Vec<String> = self
            .sensors
            .sieves
            .iter()
            .map(|s| format!("passing_{:.3}mm", s * 1e3))
            .collect();
        let mut header = vec![
            "revolution",
            "t_start_s",
            "t_end_s",
            "power_kw",
            "pressure_mpa",
            "pressure_peak_mpa",
            "crushing_force_kn",
            "throughput_tph",
            "p80_mm",
            "holdup_kg",
            "cells",
            "css_mm",
            "relief_s",
            "choked",
        ];
        header.extend(sieves.iter().map(String::as_str));
        let rows: Vec<Vec<f64>> = self
            .sensors
            .revolutions
            .iter()
            .map(|r| {
                let mut row = vec![
                    r.index as f64,
                    r.t_start,
                    r.t_end,
                    r.power_w / 1e3,
                    r.pressure_pa / 1e6,
                    r.pressure_peak_pa / 1e6,
                    r.crushing_force_n / 1e3,
                    r.throughput_kg_s * 3.6,
                    r.p80_m.map_or(0.0, |p| p * 1e3),
                    r.holdup_kg,
                    r.cells as f64,
                    r.css_m * 1e3,
                    r.relief_s,
                    if r.choked { 1.0 } else { 0.0 },
                ];
                row.extend(&r.passing);
                row
            })
            .collect();
        write_csv(&dir.join("timeseries.csv"), &header, &rows)
    }

    /// Write `product.csv` (one row per product particle) into `dir`.
    pub fn write_product(&self, dir: &Path) -> Result<(), String> {
        let rows: Vec<Vec<f64>> = self
            .products
            .iter()
            .map(|p| {
                vec![
                    p.time,
                    p.mass,
                    p.sieve * 1e3,
                    p.d_eq * 1e3,
                    p.cells as f64,
                    if p.fines { 1.0 } else { 0.0 },
                    if p.bypass { 1.0 } else { 0.0 },
                ]
            })
            .collect();
        write_csv(
            &dir.join("product.csv"),
            &[
                "time_s", "mass_kg", "sieve_mm", "d_eq_mm", "cells", "fines", "bypass",
            ],
            &rows,
        )
    }
}

fn cpu_name() -> String {
    "cpu".into()
}
