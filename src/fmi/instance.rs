//! One FMU instance without the C layer: the FMI 3.0 co-simulation state machine, the
//! variables of modelDescription.xml and the crusher behind them. Every call returns a value or
//! a [`Failure`] with its status and message; nothing here panics on what an importer sends.

use super::variables::{self as var, Kind, VariableInfo};
use crate::crusher::machine::Machine;
use crate::crusher::scene::Scene;
use crate::crusher::sim::{Crusher, Outputs};
use crate::dem::bondlaw::law_maker;
use crate::gpu::context::Gpu;
use crate::gpu::engine::DeviceEngine;
use crate::gpu::select::{select, BackendChoice};
use std::path::{Path, PathBuf};

/// Status of a failed call (fmi3Warning, fmi3Error, fmi3Fatal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// The call did its work; something deserves attention.
    Warning,
    /// The call did nothing (or part of a multi-value set); the instance stays usable.
    Error,
    /// The instance cannot go on; only freeing it is allowed.
    Fatal,
}

/// Why a call failed.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// Status to return.
    pub severity: Severity,
    /// Message for the log.
    pub message: String,
}

impl Failure {
    /// An fmi3Error with `message`.
    pub fn error(message: impl Into<String>) -> Self {
        Failure {
            severity: Severity::Error,
            message: message.into(),
        }
    }
}

/// Result of an instance call.
pub type Outcome<T> = Result<T, Failure>;

/// FMI 3.0 co-simulation states (without event and configuration modes, which this FMU does
/// not have).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    /// After instantiation or reset: parameters and inputs may be set.
    Instantiated,
    /// Between enter and exit initialization mode.
    Initialization,
    /// Stepping.
    Step,
    /// After terminate: outputs may be read.
    Terminated,
    /// After a fatal error: only free is allowed.
    Fatal,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "Instantiated",
            Mode::Initialization => "Initialization Mode",
            Mode::Step => "Step Mode",
            Mode::Terminated => "Terminated",
            Mode::Fatal => "the fatal error state",
        }
    }
}

/// What the importer has set, in the units of modelDescription.xml. `None` and 0 / empty mean
/// "the scene's value".
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// CSS, mm.
    pub css_mm: Option<f64>,
    /// Eccentric speed, rpm.
    pub speed_rpm: Option<f64>,
    /// Feed rate, t/h.
    pub feed_tph: Option<f64>,
    /// Sieves of the `psd` output, mm.
    pub sieves_mm: Vec<f64>,
    /// Scene file as given (absolute or relative to the resources folder).
    pub scene: String,
    /// Seed (0: the scene's).
    pub seed: u64,
    /// Cells per rock (0: the scene's).
    pub cells_per_rock: i32,
    /// Time-step safety (0: the scene's).
    pub time_step_safety: f64,
    /// Bond law name (empty: the scene's).
    pub bond_law: String,
    /// Backend name.
    pub backend: String,
}

impl Settings {
    /// The start values of modelDescription.xml.
    pub fn start() -> Self {
        let f = |n: &str| var::float_start(n).first().copied();
        Settings {
            css_mm: None,
            speed_rpm: None,
            feed_tph: None,
            sieves_mm: var::float_start("sieveSizes").to_vec(),
            scene: var::string_start("scene").to_string(),
            seed: 0,
            cells_per_rock: 0,
            time_step_safety: f("timeStepSafety").unwrap_or(0.0),
            bond_law: var::string_start("bondLaw").to_string(),
            backend: var::string_start("backend").to_string(),
        }
    }
}

/// Backend choices (see [`crate::gpu::select`]).
pub const BACKENDS: &[&str] = &["cpu", "gpu", "auto"];

/// Everything an FMU state holds: settings, scene, simulation, time and the last outputs. A
/// clone is a complete copy (get/set FMU state); [`super::state`] serializes it.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Core {
    /// State of the state machine.
    pub mode: Mode,
    /// What the importer has set.
    pub settings: Settings,
    /// The loaded scene (before the FMU's overrides).
    pub scene: Scene,
    /// The scene's machine, to check a CSS before the simulation exists.
    pub machine: Machine,
    /// The simulation (from exit initialization mode on).
    pub sim: Option<Crusher>,
    /// FMU time, s.
    pub time: f64,
    /// Start time of the run, s (the simulation's own clock starts at 0 there).
    pub start_time: f64,
    /// Outputs of the last step (`power_kw` the motor's).
    pub outputs: Outputs,
    /// Power the mantle put into the rock over the last whole revolution, kW (the motor's
    /// power less the drive's losses and the no-load power).
    #[serde(default)]
    pub mantle_power_kw: f64,
    /// A failed step: the simulation cannot go on until the state is restored or reset.
    pub broken: Option<String>,
}

/// One FMU instance.
pub struct Instance {
    /// Instance name given by the importer.
    pub name: String,
    /// The FMU's resources folder.
    pub resources: PathBuf,
    /// The state.
    pub core: Core,
    /// The device stepping the crusher when the backend selection chose it (its compiled
    /// pipelines; the state itself lives in `core` between batches, so saved states need no
    /// device copy).
    pub device: Option<DeviceEngine>,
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

fn fresh_core(resources: &Path) -> Result<Core, String> {
    let settings = Settings::start();
    let (scene, machine) = load_scene(resources, &settings.scene)?;
    let n = settings.sieves_mm.len();
    Ok(Core {
        mode: Mode::Instantiated,
        settings,
        scene,
        machine,
        sim: None,
        time: 0.0,
        start_time: 0.0,
        outputs: zero_outputs(n),
        mantle_power_kw: 0.0,
        broken: None,
    })
}

/// The outputs of modelDescription.xml: the crusher's, averaged over the last whole
/// revolution, with the power drawn by the motor (mantle power over the drive efficiency plus
/// the no-load power); and the power at the mantle, kW.
fn fmu_outputs(sim: &Crusher) -> (Outputs, f64) {
    let mut o = sim.outputs();
    // `+ 0.0` turns the −0.0 of an empty sum into +0.0.
    let mantle = o.power_kw + 0.0;
    o.power_kw = sim.motor_power_kw(o.power_kw) + 0.0;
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

fn check_speed(rpm: f64) -> Result<(), String> {
    if rpm.is_finite() && (0.0..=3000.0).contains(&rpm) {
        Ok(())
    } else {
        Err(format!("eccentricSpeed must be 0 to 3000 rpm, got {rpm}"))
    }
}

fn check_feed(tph: f64) -> Result<(), String> {
    if tph.is_finite() && (0.0..=1.0e5).contains(&tph) {
        Ok(())
    } else {
        Err(format!("feedRate must be 0 to 100000 t/h, got {tph}"))
    }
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

impl Instance {
    /// A new instance: checks the instantiation token and loads the default scene from
    /// `resources`.
    pub fn new(name: &str, token: &str, resources: &Path) -> Result<Self, String> {
        if token != var::INSTANTIATION_TOKEN {
            return Err(format!(
                "instantiation token {token:?} does not match this FMU's {:?}",
                var::INSTANTIATION_TOKEN
            ));
        }
        let core = fresh_core(resources).map_err(|e| {
            format!(
                "the default scene does not load from {}: {e}",
                resources.display()
            )
        })?;
        Ok(Instance {
            name: name.to_string(),
            resources: resources.to_path_buf(),
            core,
            device: None,
        })
    }

    /// The state now.
    pub fn mode(&self) -> Mode {
        self.core.mode
    }

    fn require(&self, allowed: &[Mode], call: &str) -> Outcome<()> {
        if allowed.contains(&self.core.mode) {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "{call} is not allowed in {}",
                self.core.mode.name()
            )))
        }
    }

    /// fmi3EnterInitializationMode.
    pub fn enter_initialization(&mut self, start_time: f64) -> Outcome<()> {
        self.require(&[Mode::Instantiated], "fmi3EnterInitializationMode")?;
        if !start_time.is_finite() {
            return Err(Failure::error(format!(
                "startTime must be finite, got {start_time}"
            )));
        }
        self.core.start_time = start_time;
        self.core.time = start_time;
        self.core.mode = Mode::Initialization;
        Ok(())
    }

    /// The scene with the importer's settings applied.
    fn effective_scene(&self) -> Scene {
        let c = &self.core;
        let mut s = c.scene.clone();
        if let Some(v) = c.settings.css_mm {
            s.css_mm = v;
        }
        if let Some(v) = c.settings.speed_rpm {
            s.eccentric_speed_rpm = v;
        }
        if let Some(v) = c.settings.feed_tph {
            s.feed.rate_tph = v;
        }
        if c.settings.seed != 0 {
            s.seed = c.settings.seed;
        }
        if c.settings.cells_per_rock > 0 {
            s.fidelity.cells_per_rock = c.settings.cells_per_rock as usize;
        }
        if c.settings.time_step_safety > 0.0 {
            s.fidelity.time_step_safety = c.settings.time_step_safety;
        }
        if !c.settings.bond_law.is_empty() {
            s.fidelity.law = c.settings.bond_law.clone();
        }
        s.output.sieves_mm = Some(c.settings.sieves_mm.clone());
        s
    }

    /// fmi3ExitInitializationMode: builds the crusher.
    pub fn exit_initialization(&mut self) -> Outcome<()> {
        self.require(&[Mode::Initialization], "fmi3ExitInitializationMode")?;
        let scene = self.effective_scene();
        let sim = Crusher::new(scene).map_err(|e| {
            Failure::error(format!(
                "the crusher cannot be built from the settings: {e}"
            ))
        })?;
        let choice: BackendChoice = self
            .core
            .settings
            .backend
            .parse()
            .map_err(|e: String| Failure::error(format!("backend: {e}")))?;
        let (mut selection, gpu) = select(choice, &sim.engine, sim.cells_when_full(), Gpu::open);
        self.device = None;
        if let Some(gpu) = gpu {
            match DeviceEngine::new(gpu) {
                Ok(d) => self.device = Some(d),
                Err(e) => {
                    selection.note = Some(format!(
                        "the device step does not compile: {e}; running on the CPU"
                    ));
                }
            }
        }
        (self.core.outputs, self.core.mantle_power_kw) = fmu_outputs(&sim);
        self.core.sim = Some(sim);
        self.core.broken = None;
        self.core.mode = Mode::Step;
        match (choice, selection.note) {
            (BackendChoice::Gpu, Some(note)) => Err(Failure {
                severity: Severity::Warning,
                message: format!("backend gpu: {note}"),
            }),
            _ => Ok(()),
        }
    }

    /// Which engine steps the crusher: "gpu on <adapter>" or "cpu".
    pub fn backend_in_use(&self) -> String {
        match &self.device {
            Some(d) => format!("gpu on {}", d.adapter()),
            None => "cpu".into(),
        }
    }

    /// fmi3DoStep from `t` by `h` (s): advances the crusher to the next communication point.
    /// Returns the time reached.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome<f64> {
        self.require(&[Mode::Step], "fmi3DoStep")?;
        if let Some(why) = &self.core.broken {
            return Err(Failure::error(format!(
                "the simulation failed in an earlier step ({why}); restore a saved state or \
                 reset the instance"
            )));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(Failure::error(format!(
                "communicationStepSize must be positive, got {h}"
            )));
        }
        let tol = 1e-9 * self.core.time.abs().max(1.0);
        if !t.is_finite() || (t - self.core.time).abs() > tol {
            return Err(Failure::error(format!(
                "currentCommunicationPoint {t} s is not the FMU's time {} s",
                self.core.time
            )));
        }
        let target = t + h - self.core.start_time;
        let sim = match self.core.sim.as_mut() {
            Some(s) => s,
            None => return Err(Failure::error("no simulation: exit initialization first")),
        };
        let was_choked = sim.choked();
        let stepped = match self.device.as_mut() {
            Some(dev) => sim.advance_on_device(target, dev),
            None => sim.advance_to(target, 0, &mut |_| {}),
        };
        if let Err(e) = stepped {
            self.core.broken = Some(e.clone());
            return Err(Failure::error(format!("step to {} s failed: {e}", t + h)));
        }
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
            self.core.broken = Some(why.clone());
            return Err(Failure::error(format!("step to {} s failed: {why}", t + h)));
        }
        let choked_now = sim.choked() && !was_choked;
        self.core.outputs = out;
        self.core.mantle_power_kw = mantle;
        self.core.time = t + h;
        if choked_now {
            return Err(Failure {
                severity: Severity::Warning,
                message: format!(
                    "the feed is choked at {} s: no room for the next rock",
                    self.core.time
                ),
            });
        }
        Ok(self.core.time)
    }

    /// fmi3Terminate.
    pub fn terminate(&mut self) -> Outcome<()> {
        self.require(&[Mode::Step], "fmi3Terminate")?;
        self.core.mode = Mode::Terminated;
        Ok(())
    }

    /// fmi3Reset: back to the start values and the default scene.
    pub fn reset(&mut self) -> Outcome<()> {
        if self.core.mode == Mode::Fatal {
            return Err(Failure::error(
                "fmi3Reset is not allowed after a fatal error",
            ));
        }
        self.core = fresh_core(&self.resources).map_err(|e| Failure {
            severity: Severity::Fatal,
            message: format!("reset: {e}"),
        })?;
        self.device = None;
        Ok(())
    }

    /// Mark the instance as failed beyond repair (a panic was caught).
    pub fn set_fatal(&mut self) {
        self.core.mode = Mode::Fatal;
    }

    fn lookup(vr: u32, kind: Kind) -> Outcome<&'static VariableInfo> {
        match var::by_vr(vr) {
            Some(v) if v.kind == kind => Ok(v),
            Some(v) => Err(Failure::error(format!(
                "variable {} (value reference {vr}) is {:?}, not {kind:?}",
                v.name, v.kind
            ))),
            None => Err(Failure::error(format!(
                "no variable has value reference {vr}"
            ))),
        }
    }

    fn values_expected(vrs: &[u32], kind: Kind, n: usize) -> Outcome<Vec<&'static VariableInfo>> {
        let vars = vrs
            .iter()
            .map(|&vr| Self::lookup(vr, kind))
            .collect::<Outcome<Vec<_>>>()?;
        let total: u64 = vars.iter().map(|v| v.len).sum();
        if total != n as u64 {
            return Err(Failure::error(format!(
                "nValues is {n} but the variables hold {total} values"
            )));
        }
        Ok(vars)
    }

    fn require_readable(&self) -> Outcome<()> {
        self.require(
            &[Mode::Initialization, Mode::Step, Mode::Terminated],
            "getting a variable",
        )
    }

    /// fmi3GetFloat64.
    pub fn get_f64(&self, vrs: &[u32], out: &mut [f64]) -> Outcome<()> {
        self.require_readable()?;
        let vars = Self::values_expected(vrs, Kind::Float64, out.len())?;
        let c = &self.core;
        let mut k = 0;
        for v in vars {
            let vals: Vec<f64> = match v.vr {
                var::VR_TIME => vec![c.time],
                var::VR_CSS => vec![self.css_mm()],
                var::VR_ECCENTRIC_SPEED => vec![self.speed_rpm()],
                var::VR_FEED_RATE => vec![self.feed_tph()],
                var::VR_POWER => vec![c.outputs.power_kw],
                var::VR_MANTLE_POWER => vec![c.mantle_power_kw],
                var::VR_CRUSHING_FORCE => vec![c.outputs.crushing_force_kn],
                var::VR_PRESSURE => vec![c.outputs.pressure_mpa],
                var::VR_THROUGHPUT => vec![c.outputs.throughput_tph],
                var::VR_P80 => vec![c.outputs.p80_mm],
                var::VR_HOLDUP => vec![c.outputs.holdup_kg],
                var::VR_PSD => c.outputs.passing.clone(),
                var::VR_SIEVE_SIZES => c.settings.sieves_mm.clone(),
                var::VR_TIME_STEP_SAFETY => vec![c.settings.time_step_safety],
                other => {
                    return Err(Failure::error(format!(
                        "value reference {other} cannot be read"
                    )))
                }
            };
            if vals.len() as u64 != v.len {
                return Err(Failure::error(format!(
                    "{} holds {} values, expected {}",
                    v.name,
                    vals.len(),
                    v.len
                )));
            }
            out[k..k + vals.len()].copy_from_slice(&vals);
            k += vals.len();
        }
        Ok(())
    }

    fn css_mm(&self) -> f64 {
        match (&self.core.sim, self.core.settings.css_mm) {
            (Some(s), _) => s.css_mm(),
            (None, Some(v)) => v,
            (None, None) => self.core.scene.css_mm,
        }
    }

    fn speed_rpm(&self) -> f64 {
        match (&self.core.sim, self.core.settings.speed_rpm) {
            (Some(s), _) => s.speed_rpm(),
            (None, Some(v)) => v,
            (None, None) => self.core.scene.eccentric_speed_rpm,
        }
    }

    fn feed_tph(&self) -> f64 {
        match (&self.core.sim, self.core.settings.feed_tph) {
            (Some(s), _) => s.feed_tph(),
            (None, Some(v)) => v,
            (None, None) => self.core.scene.feed.rate_tph,
        }
    }

    fn require_settable(&self, v: &VariableInfo) -> Outcome<()> {
        match v.causality {
            "input" => self.require(
                &[Mode::Instantiated, Mode::Initialization, Mode::Step],
                &format!("setting input {}", v.name),
            ),
            "parameter" => self
                .require(
                    &[Mode::Instantiated, Mode::Initialization],
                    &format!("setting parameter {} (fixed)", v.name),
                )
                .map_err(|f| {
                    Failure::error(format!(
                        "{}; fixed parameters are set before exit initialization",
                        f.message
                    ))
                }),
            other => Err(Failure::error(format!(
                "{} is {other} and cannot be set",
                v.name
            ))),
        }
    }

    /// fmi3SetFloat64. Each value is checked; a bad one gives an error naming the variable and
    /// its range, and leaves that variable as it was.
    pub fn set_f64(&mut self, vrs: &[u32], vals: &[f64]) -> Outcome<()> {
        let vars = Self::values_expected(vrs, Kind::Float64, vals.len())?;
        let mut k = 0;
        for v in vars {
            self.require_settable(v)?;
            let n = v.len as usize;
            let x = &vals[k..k + n];
            k += n;
            self.set_one_f64(v, x).map_err(Failure::error)?;
        }
        Ok(())
    }

    fn set_one_f64(&mut self, v: &VariableInfo, x: &[f64]) -> Result<(), String> {
        let x0 = x.first().copied().unwrap_or(f64::NAN);
        match v.vr {
            var::VR_CSS => {
                let (lo, hi) = self.core.machine.css_range();
                let range = format!("{:.2} to {:.2} mm", lo * 1e3, hi * 1e3);
                let bad = |e: String| format!("css: {e}");
                if !(x0.is_finite() && x0 > 0.0) {
                    return Err(bad(format!("must be a number in {range}, got {x0}")));
                }
                match self.core.sim.as_mut() {
                    Some(s) => s.set_css_mm(x0).map_err(bad)?,
                    None => {
                        self.core.machine.offset_for_css(x0 * 1e-3).map_err(bad)?;
                    }
                }
                self.core.settings.css_mm = Some(x0);
            }
            var::VR_ECCENTRIC_SPEED => {
                check_speed(x0)?;
                if let Some(s) = self.core.sim.as_mut() {
                    s.set_speed_rpm(x0)
                        .map_err(|e| format!("eccentricSpeed: {e}"))?;
                }
                self.core.settings.speed_rpm = Some(x0);
            }
            var::VR_FEED_RATE => {
                check_feed(x0)?;
                if let Some(s) = self.core.sim.as_mut() {
                    s.set_feed_tph(x0).map_err(|e| format!("feedRate: {e}"))?;
                }
                self.core.settings.feed_tph = Some(x0);
            }
            var::VR_SIEVE_SIZES => {
                check_sieves(x)?;
                self.core.settings.sieves_mm = x.to_vec();
                self.core.outputs.passing = vec![0.0; x.len()];
            }
            var::VR_TIME_STEP_SAFETY => {
                if !(x0.is_finite() && (0.0..=0.9).contains(&x0)) {
                    return Err(format!(
                        "timeStepSafety must be 0 (the scene's) or in (0, 0.9], got {x0}"
                    ));
                }
                self.core.settings.time_step_safety = x0;
            }
            _ => return Err(format!("{} cannot be set", v.name)),
        }
        Ok(())
    }

    /// fmi3GetBoolean.
    pub fn get_bool(&self, vrs: &[u32], out: &mut [bool]) -> Outcome<()> {
        self.require_readable()?;
        let vars = Self::values_expected(vrs, Kind::Boolean, out.len())?;
        for (o, v) in out.iter_mut().zip(vars) {
            *o = match v.vr {
                var::VR_CHOKED => self.core.sim.as_ref().is_some_and(|s| s.choked()),
                _ => return Err(Failure::error(format!("{} cannot be read", v.name))),
            };
        }
        Ok(())
    }

    /// fmi3GetUInt64.
    pub fn get_u64(&self, vrs: &[u32], out: &mut [u64]) -> Outcome<()> {
        self.require_readable()?;
        let vars = Self::values_expected(vrs, Kind::UInt64, out.len())?;
        for (o, v) in out.iter_mut().zip(vars) {
            *o = match v.vr {
                var::VR_SEED => self.core.settings.seed,
                _ => return Err(Failure::error(format!("{} cannot be read", v.name))),
            };
        }
        Ok(())
    }

    /// fmi3SetUInt64.
    pub fn set_u64(&mut self, vrs: &[u32], vals: &[u64]) -> Outcome<()> {
        let vars = Self::values_expected(vrs, Kind::UInt64, vals.len())?;
        for (x, v) in vals.iter().zip(vars) {
            self.require_settable(v)?;
            match v.vr {
                var::VR_SEED => self.core.settings.seed = *x,
                _ => return Err(Failure::error(format!("{} cannot be set", v.name))),
            }
        }
        Ok(())
    }

    /// fmi3GetInt32.
    pub fn get_i32(&self, vrs: &[u32], out: &mut [i32]) -> Outcome<()> {
        self.require_readable()?;
        let vars = Self::values_expected(vrs, Kind::Int32, out.len())?;
        for (o, v) in out.iter_mut().zip(vars) {
            *o = match v.vr {
                var::VR_CELLS_PER_ROCK => self.core.settings.cells_per_rock,
                _ => return Err(Failure::error(format!("{} cannot be read", v.name))),
            };
        }
        Ok(())
    }

    /// fmi3SetInt32.
    pub fn set_i32(&mut self, vrs: &[u32], vals: &[i32]) -> Outcome<()> {
        let vars = Self::values_expected(vrs, Kind::Int32, vals.len())?;
        for (x, v) in vals.iter().zip(vars) {
            self.require_settable(v)?;
            match v.vr {
                var::VR_CELLS_PER_ROCK => {
                    let (lo, hi) = (v.min.unwrap_or(0.0), v.max.unwrap_or(2000.0));
                    if !(lo..=hi).contains(&(*x as f64)) {
                        return Err(Failure::error(format!(
                            "cellsPerRock must be {lo} (the scene's) to {hi}, got {x}"
                        )));
                    }
                    self.core.settings.cells_per_rock = *x;
                }
                _ => return Err(Failure::error(format!("{} cannot be set", v.name))),
            }
        }
        Ok(())
    }

    /// fmi3GetString.
    pub fn get_string(&self, vrs: &[u32]) -> Outcome<Vec<String>> {
        self.require_readable()?;
        let vars = Self::values_expected(vrs, Kind::String, vrs.len())?;
        vars.iter()
            .map(|v| match v.vr {
                var::VR_SCENE => Ok(self.core.settings.scene.clone()),
                var::VR_BOND_LAW => Ok(self.core.settings.bond_law.clone()),
                var::VR_BACKEND => Ok(self.core.settings.backend.clone()),
                _ => Err(Failure::error(format!("{} cannot be read", v.name))),
            })
            .collect()
    }

    /// fmi3SetString. Setting `scene` loads and checks the file at once; a missing or bad
    /// file gives an error with the reason and keeps the scene loaded before.
    pub fn set_string(&mut self, vrs: &[u32], vals: &[String]) -> Outcome<()> {
        let vars = Self::values_expected(vrs, Kind::String, vals.len())?;
        for (x, v) in vals.iter().zip(vars) {
            self.require_settable(v)?;
            match v.vr {
                var::VR_SCENE => {
                    let (scene, machine) =
                        load_scene(&self.resources, x).map_err(Failure::error)?;
                    self.core.scene = scene;
                    self.core.machine = machine;
                    self.core.settings.scene = x.clone();
                }
                var::VR_BOND_LAW => {
                    if !x.is_empty() {
                        law_maker(x).map_err(|e| Failure::error(format!("bondLaw: {e}")))?;
                    }
                    self.core.settings.bond_law = x.clone();
                }
                var::VR_BACKEND => {
                    if !BACKENDS.contains(&x.as_str()) {
                        return Err(Failure::error(format!(
                            "backend: '{x}' is not available (available: {})",
                            BACKENDS.join(", ")
                        )));
                    }
                    self.core.settings.backend = x.clone();
                }
                _ => return Err(Failure::error(format!("{} cannot be set", v.name))),
            }
        }
        Ok(())
    }

    /// fmi3GetFMUState: a complete copy.
    pub fn get_state(&self) -> Outcome<Core> {
        self.require_state_calls("fmi3GetFMUState")?;
        Ok(self.core.clone())
    }

    /// fmi3SetFMUState.
    pub fn set_state(&mut self, state: &Core) -> Outcome<()> {
        self.require_state_calls("fmi3SetFMUState")?;
        self.core = state.clone();
        Ok(())
    }

    fn require_state_calls(&self, call: &str) -> Outcome<()> {
        self.require(
            &[
                Mode::Instantiated,
                Mode::Initialization,
                Mode::Step,
                Mode::Terminated,
            ],
            call,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instance() -> Result<Instance, String> {
        let res = Path::new(env!("CARGO_MANIFEST_DIR")).join("resources");
        Instance::new("t", var::INSTANTIATION_TOKEN, &res).map_err(|e| format!("instance: {e:?}"))
    }

    #[test]
    fn the_default_scene_matches_the_declared_start_values() -> Result<(), String> {
        let i = instance()?;
        assert_eq!(
            Some(i.core.scene.css_mm),
            var::float_start("css").first().copied()
        );
        assert_eq!(
            Some(i.core.scene.eccentric_speed_rpm),
            var::float_start("eccentricSpeed").first().copied()
        );
        assert_eq!(
            Some(i.core.scene.feed.rate_tph),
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
