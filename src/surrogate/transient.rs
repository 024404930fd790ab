//! The transient, fitted to the DEM's step runs: `conecrusher run --step` records a run's
//! starting inputs and steps (`input_steps.json`) beside its time series (one row per
//! eccentric revolution), and [`fit_stages`] replays the same input history through the
//! reduced-order crusher from empty for each number of chamber stages, scoring each against
//! the shape of the DEM's hold-up trajectory (the level state a control loop sees): each
//! trajectory over its own final level, so that the steady fit's error in the level (its
//! business, scored beside) does not choose the dynamics. The steady fit fixes
//! the residence time τ; the stages set how the rock's residence is spread about it (an
//! Erlang distribution of variance τ²/k), which only a transient shows. The CSS moves at the
//! DEM machine's rate, so that is not fitted but read from the scene.

use super::calibration::Calibration;
use super::chamber::MAX_STAGES;
use super::model::{Inputs, Model};
use crate::crusher::input_step::StepRun;
use crate::io::csv::read_csv;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One eccentric revolution of a DEM run, from its `timeseries.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Revolution {
    /// Start, s.
    pub t_start_s: f64,
    /// End, s.
    pub t_end_s: f64,
    /// Hold-up at its end, kg.
    pub holdup_kg: f64,
    /// Mean product rate over it, kg/s.
    pub throughput_kg_s: f64,
    /// Mean mantle power over it, W.
    pub power_w: f64,
    /// CSS at its end, m.
    pub css_m: f64,
}

/// The DEM fidelity a run was made at, from its summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFidelity {
    /// Voronoi cells per rock.
    pub cells_per_rock: usize,
    /// Softened-rock factor.
    pub material_scale: f64,
    /// Bond law.
    pub law: String,
}

impl RunFidelity {
    /// Refuse a run made at another fidelity than `spec`'s: its transient is another DEM's.
    pub fn check(&self, spec: &crate::crusher::scene::FidelitySpec) -> Result<(), String> {
        if self.cells_per_rock != spec.cells_per_rock
            || self.material_scale != spec.material_scale
            || self.law != spec.law
        {
            return Err(format!(
                "the run is at {} cells per rock, material scale {}, law {}; the calibration's \
                 DEM at {}, {}, {}",
                self.cells_per_rock,
                self.material_scale,
                self.law,
                spec.cells_per_rock,
                spec.material_scale,
                spec.law
            ));
        }
        Ok(())
    }
}

/// A DEM step run: its input history and its revolutions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemStepRun {
    /// The run's folder name.
    pub name: String,
    /// The DEM fidelity it was made at.
    pub fidelity: RunFidelity,
    /// Its starting inputs and steps.
    pub inputs: StepRun,
    /// Its revolutions.
    pub revolutions: Vec<Revolution>,
}

impl DemStepRun {
    /// Read the run `conecrusher run --step .. --out DIR` wrote into `dir`. A run without
    /// steps (no `input_steps.json`: any `run`, or a calibration's design point) is read as
    /// the fill from empty at its summary's inputs, itself a step of the feed from 0.
    pub fn read(dir: &Path) -> Result<Self, String> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "cannot read {} ({e}): a run's folder holds its summary.json when it has ended",
                path.display()
            )
        })?;
        let summary: crate::crusher::report::Summary = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a run's summary: {e}", path.display()))?;
        let fidelity = RunFidelity {
            cells_per_rock: summary.cells_per_rock,
            material_scale: summary.material_scale,
            law: summary.law.clone(),
        };
        let steps = dir.join("input_steps.json");
        let inputs: StepRun = if steps.exists() {
            let text = std::fs::read_to_string(&steps)
                .map_err(|e| format!("cannot read {}: {e}", steps.display()))?;
            serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a step record: {e}", steps.display()))?
        } else {
            StepRun {
                css_mm: summary.css_mm,
                speed_rpm: summary.speed_rpm,
                feed_tph: summary.feed_tph,
                steps: Vec::new(),
            }
        };
        let (header, rows) = read_csv(&dir.join("timeseries.csv"))?;
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| format!("{}: no column {name}", dir.display()))
        };
        let (t0, t1, m, q, p, c) = (
            col("t_start_s")?,
            col("t_end_s")?,
            col("holdup_kg")?,
            col("throughput_tph")?,
            col("power_kw")?,
            col("css_mm")?,
        );
        let revolutions: Vec<Revolution> = rows
            .iter()
            .map(|r| Revolution {
                t_start_s: r[t0],
                t_end_s: r[t1],
                holdup_kg: r[m],
                throughput_kg_s: r[q] / 3.6,
                power_w: r[p] * 1e3,
                css_m: r[c] * 1e-3,
            })
            .collect();
        if revolutions.len() < 4
            || revolutions
                .iter()
                .any(|r| r.t_end_s.partial_cmp(&r.t_start_s) != Some(std::cmp::Ordering::Greater))
        {
            return Err(format!(
                "{}: a step run needs at least 4 whole revolutions in time order",
                dir.display()
            ));
        }
        let name = dir
            .file_name()
            .map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into());
        Ok(DemStepRun {
            name,
            fidelity,
            inputs,
            revolutions,
        })
    }
}

/// The reduced-order crusher over one revolution of a replay.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replayed {
    /// Hold-up at the revolution's end, kg.
    pub holdup_kg: f64,
    /// Mean product rate over it, kg/s.
    pub throughput_kg_s: f64,
    /// Mean mantle power over it, W.
    pub power_w: f64,
    /// CSS at its end, m.
    pub css_m: f64,
}

/// The longest step of a replay, s: the chamber is exact for any step, so this only bounds
/// the held-CSS approximation while the CSS moves.
const REPLAY_STEP_S: f64 = 0.01;

/// Replay `run`'s input history through `model` (at `cal`'s sieves and feed) from empty,
/// one value per DEM revolution.
pub fn replay(cal: &Calibration, model: &Model, run: &DemStepRun) -> Result<Vec<Replayed>, String> {
    let mut s = cal.surrogate_with(model)?;
    let mut t = 0.0;
    let mut out = Vec::with_capacity(run.revolutions.len());
    // Times the inputs change, so that no replay step straddles one.
    let changes: Vec<f64> = run.inputs.steps.iter().map(|x| x.at_s).collect();
    for rev in &run.revolutions {
        let (mut product, mut energy, mut span) = (0.0, 0.0, 0.0);
        while t < rev.t_end_s - 1e-12 {
            let mut next = (t + REPLAY_STEP_S).min(rev.t_end_s);
            if let Some(&c) = changes.iter().find(|&&c| c > t + 1e-12 && c < next) {
                next = c;
            }
            let h = next - t;
            let (css_mm, speed_rpm, feed_tph) = run.inputs.inputs_at(t + 1e-12);
            let inputs = Inputs {
                css_m: css_mm * 1e-3,
                speed_rpm,
                feed_kg_s: feed_tph / 3.6,
                feed_passing: cal.feed_passing.clone(),
            };
            let o = s.step(&inputs, h)?;
            if t >= rev.t_start_s - 1e-12 {
                product += o.throughput_kg_s * h;
                energy += o.mantle_power_w * h;
                span += h;
            }
            t = next;
        }
        let o = &s.state.outputs;
        out.push(Replayed {
            holdup_kg: o.holdup_kg,
            throughput_kg_s: if span > 0.0 { product / span } else { 0.0 },
            power_w: if span > 0.0 { energy / span } else { 0.0 },
            css_m: o.css_m,
        });
    }
    Ok(out)
}

/// How well one number of stages replays the step runs: root-mean-square differences over
/// every revolution of every run, each relative to that run's mean DEM value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageScore {
    /// Chamber stages.
    pub stages: usize,
    /// The hold-up's shape: the DEM's and the surrogate's each over its own mean in the last
    /// quarter of the run (the score the fit minimises).
    pub holdup_shape_rms: f64,
    /// Hold-up.
    pub holdup_rms: f64,
    /// Throughput.
    pub throughput_rms: f64,
    /// Mantle power.
    pub power_rms: f64,
}

/// The relative RMS differences of `replays` against `runs`, for `stages` stages.
pub fn score(stages: usize, runs: &[DemStepRun], replays: &[Vec<Replayed>]) -> StageScore {
    let mut sums = [0.0; 4];
    let mut n = 0usize;
    for (run, rep) in runs.iter().zip(replays) {
        let revs = &run.revolutions;
        // The final level: the mean hold-up over the last quarter of the revolutions.
        let tail = revs.len() - revs.len() / 4;
        let level =
            |v: &[f64]| (v.iter().sum::<f64>() / v.len().max(1) as f64).max(f64::MIN_POSITIVE);
        let dem: Vec<f64> = revs[tail..].iter().map(|r| r.holdup_kg).collect();
        let ours: Vec<f64> = rep[tail..].iter().map(|r| r.holdup_kg).collect();
        let (dem_level, rep_level) = (level(&dem), level(&ours));
        let mean = |f: &dyn Fn(&Revolution) -> f64| {
            (revs.iter().map(f).sum::<f64>() / revs.len() as f64)
                .abs()
                .max(f64::MIN_POSITIVE)
        };
        let scale = [
            mean(&|r| r.holdup_kg),
            mean(&|r| r.throughput_kg_s),
            mean(&|r| r.power_w),
        ];
        for (r, p) in revs.iter().zip(rep) {
            let d = [
                p.holdup_kg - r.holdup_kg,
                p.throughput_kg_s - r.throughput_kg_s,
                p.power_w - r.power_w,
            ];
            for k in 0..3 {
                sums[k] += (d[k] / scale[k]).powi(2);
            }
            sums[3] += (p.holdup_kg / rep_level - r.holdup_kg / dem_level).powi(2);
            n += 1;
        }
    }
    let rms = |k: usize| (sums[k] / n.max(1) as f64).sqrt();
    StageScore {
        stages,
        holdup_shape_rms: rms(3),
        holdup_rms: rms(0),
        throughput_rms: rms(1),
        power_rms: rms(2),
    }
}

/// What the transient fit did, kept in the calibration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransientFit {
    /// The step runs, with their input histories and revolutions.
    pub runs: Vec<DemStepRun>,
    /// Every number of stages tried, with its scores.
    pub scores: Vec<StageScore>,
    /// The program that fitted it.
    pub build: String,
    /// When, UTC (ISO 8601).
    pub date_utc: String,
}

/// Scores within this fraction of the best are taken as equal: the fit takes the fewest
/// stages among them, since a flat minimum is below what the DEM's rock-by-rock scatter
/// resolves.
pub const SCORE_TIE: f64 = 0.01;

/// Fit the number of chamber stages (1 to [`MAX_STAGES`]) to `runs`, the CSS moving at
/// `css_rate_m_s`: the model with the fewest stages whose hold-up shape score is within
/// [`SCORE_TIE`] of the best, and every score.
pub fn fit_stages(
    cal: &Calibration,
    runs: &[DemStepRun],
    css_rate_m_s: f64,
) -> Result<(Model, Vec<StageScore>), String> {
    if runs.is_empty() {
        return Err("the transient fit needs at least one step run".into());
    }
    let with = |stages: usize| {
        let mut model = cal.model.clone();
        model.transient.stages = stages;
        model.transient.css_rate_m_s = Some(css_rate_m_s);
        model
    };
    let mut scores = Vec::new();
    for stages in 1..=MAX_STAGES {
        let model = with(stages);
        let replays = runs
            .iter()
            .map(|r| replay(cal, &model, r).map_err(|e| format!("{}: {e}", r.name)))
            .collect::<Result<Vec<_>, _>>()?;
        scores.push(score(stages, runs, &replays));
    }
    let best = scores
        .iter()
        .map(|s| s.holdup_shape_rms)
        .fold(f64::INFINITY, f64::min);
    let chosen = scores
        .iter()
        .find(|s| s.holdup_shape_rms <= best * (1.0 + SCORE_TIE))
        .map_or(1, |s| s.stages);
    Ok((with(chosen), scores))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crusher::input_step::InputStep;

    /// A "DEM" run made by the reduced-order crusher itself with a known number of stages
    /// (CSS and feed steps, the CSS at a finite rate): the fit must find that number.
    #[test]
    fn the_fit_finds_the_stages_that_made_the_runs() {
        let text = include_str!("../../resources/lab-crusher.calibration.json");
        let cal = Calibration::from_json(text).unwrap();
        let mut truth = cal.model.clone();
        truth.transient.stages = 4;
        truth.transient.css_rate_m_s = Some(0.01);
        let blank = |steps: &str| {
            let revolutions = (0..60)
                .map(|i| Revolution {
                    t_start_s: 0.1 * i as f64,
                    t_end_s: 0.1 * (i + 1) as f64,
                    holdup_kg: 0.0,
                    throughput_kg_s: 0.0,
                    power_w: 0.0,
                    css_m: 0.0,
                })
                .collect();
            DemStepRun {
                name: steps.into(),
                fidelity: RunFidelity {
                    cells_per_rock: 16,
                    material_scale: 1.0,
                    law: "linear-softening".into(),
                },
                inputs: StepRun {
                    css_mm: 6.0,
                    speed_rpm: 600.0,
                    feed_tph: 0.1,
                    steps: InputStep::parse_list(steps).unwrap(),
                },
                revolutions,
            }
        };
        let mut runs = vec![blank("feed:0.2@3"), blank("css:8@2.55")];
        for run in &mut runs {
            let rep = replay(&cal, &truth, run).unwrap();
            for (r, p) in run.revolutions.iter_mut().zip(rep) {
                r.holdup_kg = p.holdup_kg;
                r.throughput_kg_s = p.throughput_kg_s;
                r.power_w = p.power_w;
                r.css_m = p.css_m;
            }
        }
        // The CSS ramps 2 mm at 10 mm/s: 0.2 s, ending at 2.75 s.
        let css = &runs[1].revolutions;
        assert!((css[26].css_m - 0.0075).abs() < 1e-9, "{}", css[26].css_m);
        assert!((css[28].css_m - 0.008).abs() < 1e-12);
        let (model, scores) = fit_stages(&cal, &runs, 0.01).unwrap();
        assert_eq!(model.transient.stages, 4);
        assert!(scores[3].holdup_rms < 1e-12, "{:?}", scores[3]);
        assert!(scores[3].holdup_shape_rms < 1e-12, "{:?}", scores[3]);
        assert!(scores[0].holdup_shape_rms > 1e-3, "{:?}", scores[0]);
    }
}
