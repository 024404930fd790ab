//! The ConeCrusher model behind the FMI framework ([`super::framework`]): the variables of
//! modelDescription.xml read and set one by one, the crusher built at the end of
//! initialization from the scene and what the importer set, the step, and the outputs. The
//! framework has checked the mode, the value count and the declared range of every value
//! that reaches it; what is checked here is what only the model knows (the scene's CSS range,
//! increasing sieves, a scene that loads, a known bond law or backend).

use super::fast::{default_calibration, FastPlant};
use super::framework::{self, Failure, Fmu, Model, Outcome};
use super::plant::Plant;
use super::settings::{Settings, FIDELITIES};
use super::variables::{self as var, VariableInfo};
use crate::crusher::backend::{BackendChoice, BACKEND_NAMES};
use crate::crusher::feed_psd::check_passing;
use crate::crusher::machine::Machine;
use crate::crusher::scene::Scene;
use crate::crusher::sim::{Crusher, Outputs};
use crate::dem::bondlaw::law_by_name;
use std::path::{Path, PathBuf};

/// One FMU instance of ConeCrusher.
pub type Instance = Fmu<CrusherModel>;

/// Everything an FMU state holds (get/set FMU state; [`super::state`] serializes it).
pub type Core = framework::FmuState<CrusherModel>;

/// The model's state: settings, scene, simulation and the last outputs. A clone is a complete
/// copy; the simulation in it owns the backend that steps it.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct CrusherModel {
    /// What the importer has set.
    pub settings: Settings,
    /// The loaded scene (before the FMU's overrides).
    pub scene: Scene,
    /// The scene's machine, to check a CSS before the simulation exists.
    pub machine: Machine,
    /// The simulation (from exit initialization mode on): the DEM or the reduced-order
    /// crusher.
    pub sim: Option<Plant>,
    /// Outputs of the last step (`power_kw` the motor's).
    pub outputs: Outputs,
    /// Power the mantle put into the rock over the last whole revolution, kW (the motor's
    /// power less the drive's losses and the no-load power).
    #[serde(default)]
    pub mantle_power_kw: f64,
    /// A failed step: the simulation cannot go on until the state is restored or reset.
    pub broken: Option<String>,
    /// The FMU's resources folder (the instance's, not the state's).
    #[serde(skip)]
    resources: PathBuf,
}

fn resolve(resources: &Path, scene: &str) -> PathBuf {
    let p = Path::new(scene);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        resources.join(p)
    }
}

fn load_scene(resources: &Path, scene: &str) -> Result<(Scene, Machine), String> {
    if scene.trim().is_empty() {
        return Err("scene: the scene file name is empty".into());
    }
    let path = resolve(resources, scene);
    let s = Scene::from_file(&path).map_err(|e| format!("scene: {e}"))?;
    let m = Machine::from_spec(&s.machine).map_err(|e| format!("scene {}: {e}", path.display()))?;
    Ok((s, m))
}

fn zero_outputs(n: usize) -> Outputs {
    Outputs {
        power_kw: 0.0,
        pressure_mpa: 0.0,
        crushing_force_kn: 0.0,
        throughput_tph: 0.0,
        p80_mm: 0.0,
        holdup_kg: 0.0,
        passing: vec![0.0; n],
    }
}

/// The outputs of modelDescription.xml: the crusher's, averaged over the last whole
/// revolution, with the power drawn by the motor (mantle power over the drive efficiency plus
/// the no-load power); and the power at the mantle, kW.
fn fmu_outputs(sim: &Plant) -> (Outputs, f64) {
    let (mut o, mantle) = sim.outputs();
    // `+ 0.0` turns the −0.0 of an empty sum into +0.0.
    let mantle = mantle + 0.0;
    o.power_kw += 0.0;
    o.pressure_mpa += 0.0;
    o.crushing_force_kn += 0.0;
    o.throughput_tph += 0.0;
    o.p80_mm += 0.0;
    o.holdup_kg += 0.0;
    for p in &mut o.passing {
        *p += 0.0;
    }
    (o, mantle)
}

/// `feedPsd` all zeros: the scene's own feed.
fn scene_feed(feed_psd: &[f64]) -> bool {
    feed_psd.iter().all(|&p| p == 0.0)
}

/// The sieves reach the top size of the feed, so every product particle passes the largest.
fn check_sieves_reach_the_feed(sieves_mm: &[f64], scene: &Scene) -> Result<(), String> {
    let top = scene.feed.sizes_mm.last().copied().unwrap_or(0.0);
    let last = sieves_mm.last().copied().unwrap_or(0.0);
    if last < top {
        return Err(format!(
            "sieveSizes reach {last} mm, below the feed's top size {top} mm: the coarsest \
             product would pass no sieve; give sieves up to at least {top} mm"
        ));
    }
    Ok(())
}

fn check_sieves(s: &[f64]) -> Result<(), String> {
    if s.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(format!("sieveSizes must be positive mm, got {s:?}"));
    }
    if s.windows(2).any(|w| w[1] <= w[0]) {
        return Err(format!("sieveSizes must increase, got {s:?}"));
    }
    Ok(())
}

impl CrusherModel {
    /// The scene with the importer's settings applied; an error where the feed PSD does not
    /// fit the scene.
    fn effective_scene(&self) -> Result<Scene, String> {
        let mut s = self.scene.clone();
        let set = &self.settings;
        if let Some(v) = set.css_mm {
            s.css_mm = v;
        }
        if let Some(v) = set.speed_rpm {
            s.eccentric_speed_rpm = v;
        }
        if let Some(v) = set.feed_tph {
            s.feed.rate_tph = v;
        }
        if set.seed != 0 {
            s.seed = set.seed;
        }
        // The preset first: cellsPerRock and timeStepSafety beside it override its fields.
        if !set.fidelity_preset.is_empty() {
            s.apply_preset(&set.fidelity_preset)
                .map_err(|e| format!("fidelityPreset: {e}"))?;
        }
        if set.cells_per_rock > 0 {
            s.fidelity.cells_per_rock = set.cells_per_rock as usize;
        }
        if set.time_step_safety > 0.0 {
            s.fidelity.time_step_safety = set.time_step_safety;
        }
        if !set.bond_law.is_empty() {
            s.fidelity.law = set.bond_law.clone();
        }
        if !scene_feed(&set.feed_psd) {
            s.set_feed_passing(&set.sieves_mm, &set.feed_psd)
                .map_err(|e| format!("feedPsd: {e}"))?;
        }
        s.output.sieves_mm = Some(set.sieves_mm.clone());
        Ok(s)
    }

    /// Exit initialization into the reduced-order crusher of the calibration file.
    fn exit_to_surrogate(&mut self) -> Outcome<Option<String>> {
        let fail = |e: String| Failure::error(format!("the surrogate cannot be built: {e}"));
        let scene = self.effective_scene().map_err(fail)?;
        let file = match self.settings.calibration.as_str() {
            "" => default_calibration(&self.settings.scene),
            f => f.to_string(),
        };
        let path = resolve(&self.resources, &file);
        let plant = FastPlant::new(
            &path,
            &scene,
            &self.settings.sieves_mm,
            &self.settings.feed_psd,
        )
        .map_err(fail)?;
        let sim = Plant::Fast(plant);
        (self.outputs, self.mantle_power_kw) = fmu_outputs(&sim);
        self.sim = Some(sim);
        self.broken = None;
        Ok(None)
    }

    /// Which engine steps the crusher: "gpu on <adapter>" or "cpu" (the reduced-order
    /// crusher runs on the CPU).
    pub fn backend_in_use(&self) -> String {
        self.sim
            .as_ref()
            .and_then(Plant::dem)
            .map_or_else(|| "cpu".into(), |s| s.backend().describe())
    }

    fn css_mm(&self) -> f64 {
        match (&self.sim, self.settings.css_mm) {
            (Some(s), _) => s.css_mm(),
            (None, Some(v)) => v,
            (None, None) => self.scene.css_mm,
        }
    }

    fn speed_rpm(&self) -> f64 {
        match (&self.sim, self.settings.speed_rpm) {
            (Some(s), _) => s.speed_rpm(),
            (None, Some(v)) => v,
            (None, None) => self.scene.eccentric_speed_rpm,
        }
    }

    fn feed_tph(&self) -> f64 {
        match (&self.sim, self.settings.feed_tph) {
            (Some(s), _) => s.feed_tph(),
            (None, Some(v)) => v,
            (None, None) => self.scene.feed.rate_tph,
        }
    }
}

fn unreadable<T>(v: &VariableInfo) -> Outcome<T> {
    Err(Failure::error(format!("{} cannot be read", v.name)))
}

fn unsettable(v: &VariableInfo) -> Result<(), String> {
    Err(format!("{} cannot be set", v.name))
}

impl Model for CrusherModel {
    /// The start values of modelDescription.xml and the default scene from `resources`.
    fn instantiate(resources: &Path) -> Result<Self, String> {
        let settings = Settings::start();
        let (scene, machine) = load_scene(resources, &settings.scene).map_err(|e| {
            format!(
                "the default scene does not load from {}: {e}",
                resources.display()
            )
        })?;
        let n = settings.sieves_mm.len();
        Ok(CrusherModel {
            settings,
            scene,
            machine,
            sim: None,
            outputs: zero_outputs(n),
            mantle_power_kw: 0.0,
            broken: None,
            resources: resources.to_path_buf(),
        })
    }

    /// Builds the crusher and chooses its backend; a warning when `gpu` was asked for and
    /// the CPU runs it.
    fn exit_initialization(&mut self) -> Outcome<Option<String>> {
        if self.settings.fidelity == "surrogate" {
            return self.exit_to_surrogate();
        }
        let built = self
            .effective_scene()
            .and_then(|scene| Ok((Crusher::new(scene.clone())?, scene)));
        let (mut sim, scene) = built.map_err(|e| {
            Failure::error(format!(
                "the crusher cannot be built from the settings: {e}"
            ))
        })?;
        check_sieves_reach_the_feed(&self.settings.sieves_mm, &scene)
            .map_err(|e| Failure::error(format!("the crusher cannot run: {e}")))?;
        let choice: BackendChoice = self
            .settings
            .backend
            .parse()
            .map_err(|e: String| Failure::error(format!("backend: {e}")))?;
        let note = sim.choose_backend(choice).note.clone();
        let sim = Plant::Dem(sim);
        (self.outputs, self.mantle_power_kw) = fmu_outputs(&sim);
        self.sim = Some(sim);
        self.broken = None;
        Ok(match (choice, note) {
            (BackendChoice::Gpu, Some(note)) => Some(format!("backend gpu: {note}")),
            _ => None,
        })
    }

    /// Advances the crusher to the FMU time `end` (`end − start_time` on the crusher's own
    /// clock, which starts at 0 at the start time); the outputs are the last whole
    /// revolution's. A failed step or an output that is not finite breaks the simulation
    /// until a state is restored or the instance reset; a feed that chokes in the step is a
    /// warning.
    fn do_step(&mut self, end: f64, start_time: f64) -> Outcome<Option<String>> {
        if let Some(why) = &self.broken {
            return Err(Failure::error(format!(
                "the simulation failed in an earlier step ({why}); restore a saved state or \
                 reset the instance"
            )));
        }
        let sim = match self.sim.as_mut() {
            Some(s) => s,
            None => return Err(Failure::error("no simulation: exit initialization first")),
        };
        let was_choked = sim.choked();
        let said = match sim.advance_to(end - start_time) {
            Ok(said) => said,
            Err(e) => {
                self.broken = Some(e.clone());
                return Err(Failure::error(format!("step to {end} s failed: {e}")));
            }
        };
        let (out, mantle) = fmu_outputs(sim);
        let finite = [
            out.power_kw,
            mantle,
            out.pressure_mpa,
            out.crushing_force_kn,
            out.throughput_tph,
            out.p80_mm,
            out.holdup_kg,
        ]
        .iter()
        .chain(out.passing.iter())
        .all(|x| x.is_finite());
        if !finite {
            let why = "an output is not finite".to_string();
            self.broken = Some(why.clone());
            return Err(Failure::error(format!("step to {end} s failed: {why}")));
        }
        let choked_now = sim.choked() && !was_choked;
        self.outputs = out;
        self.mantle_power_kw = mantle;
        let mut warnings = said;
        if choked_now {
            warnings.push(format!(
                "the feed is choked at {end} s: no room for the next rock"
            ));
        }
        Ok((!warnings.is_empty()).then(|| warnings.join("; ")))
    }

    fn get_f64(&self, v: &VariableInfo) -> Outcome<Vec<f64>> {
        let o = &self.outputs;
        Ok(match v.vr {
            var::VR_CSS => vec![self.css_mm()],
            var::VR_ECCENTRIC_SPEED => vec![self.speed_rpm()],
            var::VR_FEED_RATE => vec![self.feed_tph()],
            var::VR_POWER => vec![o.power_kw],
            var::VR_MANTLE_POWER => vec![self.mantle_power_kw],
            var::VR_CRUSHING_FORCE => vec![o.crushing_force_kn],
            var::VR_PRESSURE => vec![o.pressure_mpa],
            var::VR_THROUGHPUT => vec![o.throughput_tph],
            var::VR_P80 => vec![o.p80_mm],
            var::VR_HOLDUP => vec![o.holdup_kg],
            var::VR_PSD => o.passing.clone(),
            var::VR_FEED_PSD => self.settings.feed_psd.clone(),
            var::VR_PRODUCT_MASS => vec![self.sim.as_ref().map_or(0.0, |s| s.product_kg()) + 0.0],
            var::VR_PRODUCT_PASSING_MASS => match &self.sim {
                Some(s) => s.product_passing_kg(),
                None => vec![0.0; self.settings.sieves_mm.len()],
            },
            var::VR_FEED_QUEUED => {
                vec![self.sim.as_ref().map_or(0.0, |s| s.feed_queued_kg()) + 0.0]
            }
            var::VR_LOST_MASS => vec![self.sim.as_ref().map_or(0.0, |s| s.lost_kg()) + 0.0],
            var::VR_SIEVE_SIZES => self.settings.sieves_mm.clone(),
            var::VR_TIME_STEP_SAFETY => vec![self.settings.time_step_safety],
            _ => {
                return Err(Failure::error(format!(
                    "value reference {} cannot be read",
                    v.vr
                )))
            }
        })
    }

    fn set_f64(&mut self, v: &VariableInfo, x: &[f64]) -> Result<(), String> {
        let x0 = x.first().copied().unwrap_or(f64::NAN);
        match v.vr {
            var::VR_CSS => {
                let (lo, hi) = self.machine.css_range();
                let range = format!("{:.2} to {:.2} mm", lo * 1e3, hi * 1e3);
                let bad = |e: String| format!("css: {e}");
                if !(x0.is_finite() && x0 > 0.0) {
                    return Err(bad(format!("must be a number in {range}, got {x0}")));
                }
                self.machine.offset_for_css(x0 * 1e-3).map_err(bad)?;
                if let Some(s) = self.sim.as_mut() {
                    s.set_css_mm(x0).map_err(bad)?;
                }
                self.settings.css_mm = Some(x0);
            }
            var::VR_ECCENTRIC_SPEED => {
                if let Some(s) = self.sim.as_mut() {
                    s.set_speed_rpm(x0)
                        .map_err(|e| format!("eccentricSpeed: {e}"))?;
                }
                self.settings.speed_rpm = Some(x0);
            }
            var::VR_FEED_RATE => {
                if let Some(s) = self.sim.as_mut() {
                    s.set_feed_tph(x0).map_err(|e| format!("feedRate: {e}"))?;
                }
                self.settings.feed_tph = Some(x0);
            }
            // The same curve again leaves the feeder (and the rock it has drawn) alone.
            var::VR_FEED_PSD if x == self.settings.feed_psd.as_slice() => {}
            var::VR_FEED_PSD => {
                let bad = |e: String| format!("feedPsd: {e}");
                match (self.sim.as_mut(), scene_feed(x)) {
                    (Some(sim), _) => sim
                        .set_feed_passing(&self.settings.sieves_mm, x)
                        .map_err(bad)?,
                    (None, true) => {}
                    // Before the crusher exists, the curve alone; exit initialization checks
                    // it against the sieves and the scene then set.
                    (None, false) => check_passing(x).map_err(bad)?,
                }
                self.settings.feed_psd = x.to_vec();
            }
            var::VR_SIEVE_SIZES => {
                check_sieves(x)?;
                self.settings.sieves_mm = x.to_vec();
                self.outputs.passing = vec![0.0; x.len()];
            }
            // 0 is the scene's; the declared range (0 to 0.9) is the rest of the rule.
            var::VR_TIME_STEP_SAFETY => self.settings.time_step_safety = x0,
            _ => return unsettable(v),
        }
        Ok(())
    }

    fn get_bool(&self, v: &VariableInfo) -> Outcome<bool> {
        match v.vr {
            var::VR_CHOKED => Ok(self.sim.as_ref().is_some_and(|s| s.choked())),
            _ => unreadable(v),
        }
    }

    fn get_u64(&self, v: &VariableInfo) -> Outcome<u64> {
        match v.vr {
            var::VR_SEED => Ok(self.settings.seed),
            _ => unreadable(v),
        }
    }

    fn set_u64(&mut self, v: &VariableInfo, x: u64) -> Result<(), String> {
        match v.vr {
            var::VR_SEED => self.settings.seed = x,
            _ => return unsettable(v),
        }
        Ok(())
    }

    fn get_i32(&self, v: &VariableInfo) -> Outcome<i32> {
        match v.vr {
            var::VR_CELLS_PER_ROCK => Ok(self.settings.cells_per_rock),
            _ => unreadable(v),
        }
    }

    /// `cellsPerRock`: 0 is the scene's; the declared range is the rest of the rule.
    fn set_i32(&mut self, v: &VariableInfo, x: i32) -> Result<(), String> {
        match v.vr {
            var::VR_CELLS_PER_ROCK => self.settings.cells_per_rock = x,
            _ => return unsettable(v),
        }
        Ok(())
    }

    fn get_string(&self, v: &VariableInfo) -> Outcome<String> {
        match v.vr {
            var::VR_SCENE => Ok(self.settings.scene.clone()),
            var::VR_BOND_LAW => Ok(self.settings.bond_law.clone()),
            var::VR_FIDELITY_PRESET => Ok(self.settings.fidelity_preset.clone()),
            var::VR_FIDELITY => Ok(self.settings.fidelity.clone()),
            var::VR_CALIBRATION => Ok(self.settings.calibration.clone()),
            var::VR_BACKEND => Ok(self.settings.backend.clone()),
            _ => unreadable(v),
        }
    }

    /// Setting `scene` loads and checks the file at once; a missing or bad file gives an
    /// error with the reason and keeps the scene loaded before.
    fn set_string(&mut self, v: &VariableInfo, x: &str) -> Result<(), String> {
        match v.vr {
            var::VR_SCENE => {
                let (scene, machine) = load_scene(&self.resources, x)?;
                self.scene = scene;
                self.machine = machine;
                self.settings.scene = x.to_string();
            }
            var::VR_BOND_LAW => {
                if !x.is_empty() {
                    law_by_name(x).map_err(|e| format!("bondLaw: {e}"))?;
                }
                self.settings.bond_law = x.to_string();
            }
            var::VR_FIDELITY_PRESET => {
                // Checked against the scene loaded now; a scene set later is checked again
                // when the instance leaves initialization.
                if !x.is_empty() {
                    self.scene
                        .clone()
                        .apply_preset(x)
                        .map_err(|e| format!("fidelityPreset: {e}"))?;
                }
                self.settings.fidelity_preset = x.to_string();
            }
            var::VR_FIDELITY => {
                if !FIDELITIES.contains(&x) {
                    return Err(format!(
                        "fidelity: '{x}' is not one of {}",
                        FIDELITIES.join(", ")
                    ));
                }
                self.settings.fidelity = x.to_string();
            }
            // Read and checked when the instance leaves initialization, against its scene.
            var::VR_CALIBRATION => self.settings.calibration = x.to_string(),
            var::VR_BACKEND => {
                if !BACKEND_NAMES.contains(&x) {
                    return Err(format!(
                        "backend: '{x}' is not available (available: {})",
                        BACKEND_NAMES.join(", ")
                    ));
                }
                self.settings.backend = x.to_string();
            }
            _ => return unsettable(v),
        }
        Ok(())
    }

    /// The restored simulation steps on this instance's backend (a state carries no device:
    /// a deserialized one could not), so restoring never moves an instance between the CPU
    /// and the device; the resources folder stays the instance's.
    fn restore(&mut self, saved: &Self) {
        let backend = self
            .sim
            .as_ref()
            .and_then(Plant::dem)
            .map(|s| s.backend().clone())
            .unwrap_or_default();
        let resources = std::mem::take(&mut self.resources);
        *self = saved.clone();
        self.resources = resources;
        if let Some(sim) = self.sim.as_mut().and_then(Plant::dem_mut) {
            sim.set_backend(backend);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::framework::Mode;

    fn instance() -> Result<Instance, String> {
        let res = Path::new(env!("CARGO_MANIFEST_DIR")).join("resources");
        Instance::new("t", var::INSTANTIATION_TOKEN, &res).map_err(|e| format!("instance: {e:?}"))
    }

    #[test]
    fn the_default_scene_matches_the_declared_start_values() -> Result<(), String> {
        let i = instance()?;
        assert_eq!(
            Some(i.model().scene.css_mm),
            var::float_start("css").first().copied()
        );
        assert_eq!(
            Some(i.model().scene.eccentric_speed_rpm),
            var::float_start("eccentricSpeed").first().copied()
        );
        assert_eq!(
            Some(i.model().scene.feed.rate_tph),
            var::float_start("feedRate").first().copied()
        );
        Ok(())
    }

    #[test]
    fn reset_returns_to_the_start_values_and_the_instance_runs_again() -> Result<(), String> {
        let mut i = instance()?;
        assert!(
            i.get_f64(&[var::VR_CSS], &mut [0.0]).is_err(),
            "no get before init"
        );
        i.set_f64(&[var::VR_CSS], &[8.0])
            .map_err(|e| format!("css: {e:?}"))?;
        i.enter_initialization(0.5)
            .map_err(|e| format!("enter: {e:?}"))?;
        i.exit_initialization()
            .map_err(|e| format!("exit: {e:?}"))?;
        i.do_step(0.5, 0.01)
            .map_err(|e| format!("step from the start time: {e:?}"))?;
        assert!(i.do_step(0.5, 0.01).is_err(), "the time moved on to 0.51 s");
        i.terminate().map_err(|e| format!("terminate: {e:?}"))?;
        assert!(i.do_step(0.51, 0.01).is_err());
        i.reset().map_err(|e| format!("reset: {e:?}"))?;
        assert_eq!(i.mode(), Mode::Instantiated);
        i.enter_initialization(0.0)
            .map_err(|e| format!("enter again: {e:?}"))?;
        let mut css = [0.0];
        i.get_f64(&[var::VR_CSS], &mut css)
            .map_err(|e| format!("css: {e:?}"))?;
        assert_eq!(css[0], 7.0, "back to the scene's CSS");
        i.exit_initialization()
            .map_err(|e| format!("exit again: {e:?}"))?;
        i.do_step(0.0, 0.01)
            .map_err(|e| format!("steps again: {e:?}"))?;
        Ok(())
    }

    #[test]
    fn a_css_the_new_scene_cannot_reach_fails_at_initialization_with_the_reason(
    ) -> Result<(), String> {
        let mut i = instance()?;
        i.set_f64(&[var::VR_CSS], &[11.0])
            .map_err(|e| format!("reachable in the lab scene: {e:?}"))?;
        i.set_string(&[var::VR_SCENE], &["ch660.json".to_string()])
            .map_err(|e| format!("CH660 loads: {e:?}"))?;
        i.enter_initialization(0.0)
            .map_err(|e| format!("enter: {e:?}"))?;
        let e = i
            .exit_initialization()
            .err()
            .map(|f| f.message)
            .unwrap_or_default();
        assert!(e.contains("CSS"), "{e}");
        assert_eq!(i.mode(), Mode::Initialization, "the settings can be mended");
        Ok(())
    }
}
