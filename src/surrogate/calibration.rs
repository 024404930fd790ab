//! A calibration file: the fitted reduced-order crusher with its provenance (the scene and
//! its digest, the DEM's fidelity, every design point's summary with its standard errors, the
//! build and the date) and the fit's residuals. Written by `conecrusher calibrate-surrogate`,
//! read by the FMU's surrogate fidelity.

use super::fit::{fit, DemPoint, EmptyMachine, Residual};
use super::model::Model;
use crate::crusher::report::Summary;
use crate::crusher::scene::{FidelitySpec, Scene};
use serde::{Deserialize, Serialize};

/// The format version this build writes and reads.
pub const FORMAT: u32 = 1;

/// One design point: the inputs the DEM ran at and its summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignPoint {
    /// CSS, mm.
    pub css_mm: f64,
    /// Eccentric speed, rpm.
    pub speed_rpm: f64,
    /// Feed rate, t/h.
    pub feed_tph: f64,
    /// The DEM run's summary (`run --json`'s keys), with its standard errors.
    pub summary: Summary,
}

/// Where a calibration came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The scene's name.
    pub scene: String,
    /// FNV-1a 64-bit digest of the scene as the DEM ran it (its JSON, before the design
    /// points' CSS, speed and feed), in hex.
    pub scene_digest: String,
    /// The DEM's fidelity (cells per rock, softened-rock factor, time-step safety, law …).
    pub fidelity: FidelitySpec,
    /// The program that ran the DEM: crate version and, where the run was made in a git
    /// checkout, the checkout's commit when it began (`+dirty` with uncommitted changes), read
    /// from git at run time, not built into the binary.
    pub build: String,
    /// When the calibration was written, UTC (ISO 8601).
    pub date_utc: String,
    /// Simulated time of each DEM run, s.
    pub run_time_s: f64,
    /// Start of each run's averaging window, s (`null`: the last half of the revolutions).
    pub average_from_s: Option<f64>,
    /// Every design point.
    pub points: Vec<DesignPoint>,
}

/// A calibration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Format version ([`FORMAT`]).
    pub format: u32,
    /// The fitted model.
    pub model: Model,
    /// Sieves the DEM's PSDs were taken at, mm.
    pub sieves_mm: Vec<f64>,
    /// Top size of the classes, mm.
    pub top_mm: f64,
    /// The design points' feed: its cumulative passing at `sieves_mm` (the feed the surrogate
    /// takes when it is given none).
    pub feed_passing: Vec<f64>,
    /// Where it came from.
    pub provenance: Provenance,
    /// Each design point's residual (model − DEM), in the order of the points.
    pub residuals: Vec<Residual>,
    /// The fit of the transient to the DEM's step runs (`conecrusher fit-transient`), when
    /// there has been one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_fit: Option<super::transient::TransientFit>,
}

impl Calibration {
    /// An empty reduced-order crusher of this calibration at its own sieves.
    pub fn surrogate(&self) -> Result<super::Surrogate, String> {
        self.surrogate_with(&self.model)
    }

    /// An empty reduced-order crusher of `model` (this calibration's, or one changed from
    /// it) at this calibration's sieves and top size.
    pub fn surrogate_with(&self, model: &Model) -> Result<super::Surrogate, String> {
        let sieves: Vec<f64> = self.sieves_mm.iter().map(|x| x * 1e-3).collect();
        super::Surrogate::new(model.clone(), &sieves, self.top_mm * 1e-3)
    }

    /// An empty reduced-order crusher of this calibration for `scene`'s feed, reporting at
    /// `sieves_mm` (the classes reach the scene's top size, [`top_size_mm`]).
    pub fn surrogate_for(
        &self,
        scene: &Scene,
        sieves_mm: &[f64],
    ) -> Result<super::Surrogate, String> {
        let sieves_m: Vec<f64> = sieves_mm.iter().map(|x| x * 1e-3).collect();
        let top_mm = top_size_mm(scene, sieves_mm);
        super::Surrogate::new(self.model.clone(), &sieves_m, top_mm * 1e-3)
    }

    /// `scene` as this calibration's design points were run on it: at the calibration's DEM
    /// fidelity, without snapshots. Refused unless it is that scene: its name, and its digest
    /// with or without its presets (which the DEM does not read).
    pub fn scene_as_run(&self, scene: &Scene) -> Result<Scene, String> {
        let mut base = scene.clone();
        base.fidelity = self.provenance.fidelity.clone();
        base.output.snapshot_interval_s = 0.0;
        let mut bare = base.clone();
        bare.presets.clear();
        let want = &self.provenance.scene_digest;
        if base.name != self.provenance.scene
            || (&scene_digest(&base)? != want && &scene_digest(&bare)? != want)
        {
            return Err(format!(
                "the calibration was run on the scene {:?} (digest {want}); the scene given is \
                 {:?} and differs: give the scene it was run on",
                self.provenance.scene, base.name
            ));
        }
        Ok(base)
    }

    /// Read and check the calibration file at `path`.
    pub fn read(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Read and check a calibration file.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let c: Calibration =
            serde_json::from_str(text).map_err(|e| format!("not a calibration file: {e}"))?;
        if c.format != FORMAT {
            return Err(format!(
                "calibration format {} is not this build's {FORMAT}",
                c.format
            ));
        }
        c.model.validate()?;
        Ok(c)
    }
}

/// The digest a calibration keeps of the scene its DEM ran: FNV-1a of the scene's JSON.
pub fn scene_digest(scene: &Scene) -> Result<String, String> {
    let text = serde_json::to_string(scene).map_err(|e| e.to_string())?;
    Ok(fnv1a_hex(text.as_bytes()))
}

/// FNV-1a, 64 bits, of `bytes`, in hex: a digest that tells two scene files apart (not a
/// cryptographic one).
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Now, UTC, as ISO 8601 ([`iso_utc`]; the epoch where the clock is before it).
pub fn now_utc() -> String {
    let unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    iso_utc(unix)
}

/// The date of `unix_s` seconds since 1970 as ISO 8601 UTC (days to civil date by the
/// proleptic Gregorian calendar's 400-year cycle).
pub fn iso_utc(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// The feed's cumulative passing at `sieves_mm` of `scene`'s feed classes. Approximation,
/// named: the mass of a class is spread uniformly in log size between its bounds (the feeder
/// draws sizes log-uniformly by number, which puts a little more mass near the top).
pub fn feed_passing(scene: &Scene, sieves_mm: &[f64]) -> Vec<f64> {
    let sizes = &scene.feed.sizes_mm;
    let fr = &scene.feed.mass_fractions;
    let total: f64 = fr.iter().sum();
    sieves_mm
        .iter()
        .map(|&x| {
            let mut below = 0.0;
            for (k, f) in fr.iter().enumerate() {
                let (a, b) = (sizes[k], sizes[k + 1]);
                let share = if x >= b {
                    1.0
                } else if x <= a {
                    0.0
                } else {
                    (x / a).ln() / (b / a).ln()
                };
                below += f * share;
            }
            if total > 0.0 {
                (below / total).min(1.0)
            } else {
                0.0
            }
        })
        .collect()
}

/// The top of the coarsest size class, mm, for `scene`'s feed reported at `sieves_mm`: the
/// feed's top size, or a √2 step above the largest sieve where that is higher (the class
/// above the largest sieve must have a width).
pub fn top_size_mm(scene: &Scene, sieves_mm: &[f64]) -> f64 {
    let last = sieves_mm.last().copied().unwrap_or(1.0);
    let feed_top = scene.feed.sizes_mm.last().copied().unwrap_or(last);
    feed_top.max(last * std::f64::consts::SQRT_2)
}

/// The size the DEM reports a crumbled cell's fines at, m: a quarter of the volume-equivalent
/// diameter of a cell (`crusher::discharge::crumble`) of the feed's mean rock. Approximation,
/// named: the mean rock is the mass-weighted geometric mean of the feed classes' geometric
/// mean sizes, and its cells are equal, `cells_per_rock` of them.
pub fn dem_fines_size_m(scene: &Scene) -> f64 {
    let sizes = &scene.feed.sizes_mm;
    let fr = &scene.feed.mass_fractions;
    let total: f64 = fr.iter().sum();
    let log_mean: f64 = fr
        .iter()
        .enumerate()
        .map(|(k, f)| f * (sizes[k] * sizes[k + 1]).sqrt().ln())
        .sum::<f64>()
        / total;
    let cells = scene.fidelity.cells_per_rock.max(1) as f64;
    0.25 * log_mean.exp() * 1e-3 / cells.cbrt()
}

/// A design point's DEM summary as the fit reads it (SI), with `feed_passing` at its sieves.
pub fn dem_point(s: &Summary, feed_passing: Vec<f64>) -> DemPoint {
    DemPoint {
        css_m: s.css_mm * 1e-3,
        speed_rpm: s.speed_rpm,
        feed_kg_s: s.feed_tph / 3.6,
        feed_passing,
        holdup_kg: s.holdup_kg,
        throughput_kg_s: s.throughput_tph / 3.6,
        mantle_power_w: s.power_kw * 1e3,
        pressure_pa: s.pressure_mpa * 1e6,
        crushing_force_n: s.crushing_force_kn * 1e3,
        product_passing: s.psd.passing.clone(),
    }
}

/// Fit a calibration to `provenance`'s design points for `scene` (the empty machine's
/// pressure is the shaft's weight on the piston, its power and force 0) with the chamber's
/// capacity `max_holdup_kg`.
pub fn calibrate(
    scene: &Scene,
    provenance: Provenance,
    max_holdup_kg: f64,
) -> Result<Calibration, String> {
    let first = provenance
        .points
        .first()
        .ok_or("no design points to calibrate from")?;
    let sieves_mm = first.summary.psd.sieves_mm.clone();
    if provenance
        .points
        .iter()
        .any(|p| p.summary.psd.sieves_mm != sieves_mm)
    {
        return Err("the design points' PSDs are on different sieves".into());
    }
    let feed = feed_passing(scene, &sieves_mm);
    let points: Vec<DemPoint> = provenance
        .points
        .iter()
        .map(|p| dem_point(&p.summary, feed.clone()))
        .collect();
    // The design points' feed sizes are the scene's: a `--feed-psd` changed the scene before
    // it reached here.
    let machine = crate::crusher::Machine::from_spec(&scene.machine)?;
    let empty = EmptyMachine {
        mantle_power_w: 0.0,
        pressure_pa: machine.pressure(0.0, crate::dem::EngineConfig::default().gravity.norm()),
        crushing_force_n: 0.0,
    };
    if sieves_mm.is_empty() {
        return Err("the design points' PSDs have no sieves".into());
    }
    let top_mm = top_size_mm(scene, &sieves_mm);
    let sieves_m: Vec<f64> = sieves_mm.iter().map(|x| x * 1e-3).collect();
    let (mut model, residuals) = fit(
        &points,
        &empty,
        &sieves_m,
        top_mm * 1e-3,
        max_holdup_kg,
        Some(dem_fines_size_m(scene)),
    )?;
    let css = model.ranges.css_m;
    model.transient.css_rate_m_s = Some(machine.css_rate(css.min, css.max)?);
    Ok(Calibration {
        format: FORMAT,
        model,
        sieves_mm,
        top_mm,
        feed_passing: feed,
        provenance,
        residuals,
        transient_fit: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_date_and_the_digest_are_the_known_ones() {
        assert_eq!(iso_utc(0), "1970-01-01T00:00:00Z");
        // 2000-02-29 12:34:56 UTC, a leap day of a 400-year leap year.
        assert_eq!(iso_utc(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(iso_utc(1_798_761_600), "2027-01-01T00:00:00Z");
        // FNV-1a's published test vectors.
        assert_eq!(fnv1a_hex(b""), "cbf29ce484222325");
        assert_eq!(fnv1a_hex(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn the_lab_feed_passes_nothing_below_its_smallest_size_and_all_above_its_largest() {
        let s = Scene::lab();
        let sizes = &s.feed.sizes_mm;
        let (lo, hi) = (sizes[0], sizes[sizes.len() - 1]);
        let p = feed_passing(&s, &[lo * 0.9, (lo * hi).sqrt(), hi * 1.1]);
        assert_eq!(p[0], 0.0);
        assert!(p[1] > 0.0 && p[1] < 1.0);
        assert!((p[2] - 1.0).abs() < 1e-12);
    }
}

#[cfg(test)]
mod shipped {
    use super::*;

    /// The shipped calibrations, each with the scene it belongs to.
    fn shipped() -> Vec<(&'static str, Calibration, Scene)> {
        let ch660 = Scene::from_json(include_str!("../../resources/ch660.json"), None).unwrap();
        vec![
            (
                "lab",
                Calibration::from_json(include_str!(
                    "../../resources/lab-crusher.calibration.json"
                ))
                .unwrap(),
                Scene::lab(),
            ),
            (
                "CH660",
                Calibration::from_json(include_str!("../../resources/ch660.calibration.json"))
                    .unwrap(),
                ch660,
            ),
        ]
    }

    /// Each shipped calibration reads, and was fitted to today's scene: its digest is that of
    /// the scene at the calibration's fidelity (with or without its presets, which the DEM
    /// does not read). A change to the scene that the DEM reads makes this fail, and the
    /// calibration must be run again (`conecrusher calibrate-surrogate`, VALIDATION.md).
    #[test]
    fn the_shipped_calibrations_read_and_belong_to_their_scenes() {
        for (name, c, scene) in shipped() {
            let s = c
                .scene_as_run(&scene)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(c.provenance.points.len(), c.residuals.len(), "{name}");
            assert_eq!(c.feed_passing, feed_passing(&s, &c.sieves_mm), "{name}");
        }
        let (_, lab, _) = &shipped()[0];
        let ch660 = Scene::from_json(include_str!("../../resources/ch660.json"), None).unwrap();
        assert!(lab.scene_as_run(&ch660).is_err());
    }

    /// Each shipped transient was fitted by today's code: its model replays the file's own
    /// DEM step runs to the scores the fit stored, and its stages are the fit's choice.
    #[test]
    fn the_shipped_transients_replay_their_step_runs_to_the_stored_scores() {
        use crate::surrogate::transient::{replay, score, SCORE_TIE};
        for (name, c, _) in shipped() {
            let fit = c
                .transient_fit
                .as_ref()
                .unwrap_or_else(|| panic!("the {name} calibration has no transient fit"));
            let k = c.model.transient.stages;
            let replays: Vec<_> = fit
                .runs
                .iter()
                .map(|r| replay(&c, &c.model, r).unwrap())
                .collect();
            let now = score(k, &fit.runs, &replays);
            let stored = fit.scores[k - 1];
            assert!(
                (now.holdup_shape_rms - stored.holdup_shape_rms).abs() < 1e-12,
                "{name}"
            );
            assert!((now.holdup_rms - stored.holdup_rms).abs() < 1e-12, "{name}");
            let best = fit
                .scores
                .iter()
                .map(|s| s.holdup_shape_rms)
                .fold(f64::INFINITY, f64::min);
            assert!(
                stored.holdup_shape_rms <= best * (1.0 + SCORE_TIE),
                "{name}"
            );
            assert!(
                fit.scores[..k - 1]
                    .iter()
                    .all(|s| s.holdup_shape_rms > best * (1.0 + SCORE_TIE)),
                "{name}"
            );
        }
    }
}
