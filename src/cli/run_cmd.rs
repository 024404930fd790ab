//! `conecrusher run [SCENE.json] [flags]`: simulate a crusher scene and write its responses.

use super::{emit, flag, positive, switch, usage_line, Command, Flag, Flags};
use conecrusher::crusher::checkpoint::{self, RunProgress};
use conecrusher::crusher::input_step::{InputStep, StepRun};
use conecrusher::crusher::report::{Summary, Window};
use conecrusher::crusher::{BackendChoice, Crusher, Scene};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The flags `run` and `sweep` share: simulated time (s), CSS (mm), eccentric speed (rpm),
/// feed (t/h), seed, output folder, backend, the averaging window's start (s), JSON output.
pub mod shared {
    use super::{flag, switch, Flag};
    /// `--time S`.
    pub const TIME: Flag = flag("time", "S");
    /// `--css MM`.
    pub const CSS: Flag = flag("css", "MM");
    /// `--speed RPM`.
    pub const SPEED: Flag = flag("speed", "RPM");
    /// `--feed TPH`.
    pub const FEED: Flag = flag("feed", "TPH");
    /// `--seed N`.
    pub const SEED: Flag = flag("seed", "N");
    /// `--out DIR`.
    pub const OUT: Flag = flag("out", "DIR");
    /// `--backend cpu|gpu|auto`.
    pub const BACKEND: Flag = flag("backend", "cpu|gpu|auto");
    /// `--average-from S`.
    pub const AVERAGE_FROM: Flag = flag("average-from", "S");
    /// `--json`.
    pub const JSON: Flag = switch("json");
    /// `--feed-psd SIEVE:PASSING,..|FILE`.
    pub const FEED_PSD: Flag = flag("feed-psd", "MM:PASSING,..|FILE");
    /// `--preset NAME`: one of the scene's fidelity presets.
    pub const PRESET: Flag = flag("preset", "coarse|medium|fine");
    /// `--checkpoint WALL_S`: wall seconds between a run's checkpoints.
    pub const CHECKPOINT: Flag = flag("checkpoint", "WALL_S");
    /// `--points K1,K2,..`: the design points (numbered from 1) that a sweep or a
    /// calibration runs.
    pub const POINTS: Flag = flag("points", "K1,K2,..");
    /// `--plan`: list a design's points and run nothing.
    pub const PLAN: Flag = switch("plan");
    /// `--whole-rocks`: feed rocks travel whole until loaded (`fidelity.whole_rocks`).
    pub const WHOLE_ROCKS: Flag = switch("whole-rocks");
    /// `--refine-into K`: crumbling cells refine into K sub-cells (`fidelity.refine_into`).
    pub const REFINE_INTO: Flag = flag("refine-into", "K");
    /// `--min-fragment MM`: the smallest fragment refinement makes (`fidelity.min_fragment_mm`).
    pub const MIN_FRAGMENT: Flag = flag("min-fragment", "MM");
}

use shared::*;

/// `run`'s flags.
pub const RUN: Command = Command {
    name: "run",
    args: "[SCENE.json]",
    flags: &[
        TIME,
        CSS,
        SPEED,
        FEED,
        FEED_PSD,
        SEED,
        OUT,
        flag("snapshots", "S"),
        BACKEND,
        PRESET,
        flag("cells-per-rock", "N"),
        flag("material-scale", "S"),
        flag("time-step-safety", "F"),
        WHOLE_ROCKS,
        REFINE_INTO,
        MIN_FRAGMENT,
        AVERAGE_FROM,
        flag("step", "INPUT:VALUE@S,.."),
        CHECKPOINT,
        flag("resume", "CHECKPOINT"),
        JSON,
    ],
};

/// The flags of [`RUN`] that do not set the scene: every other one does, and a resumed run,
/// which takes its scene from the checkpoint, refuses it.
const LEG_FLAGS: &[&str] = &[
    "time",
    "out",
    "backend",
    "average-from",
    "checkpoint",
    "resume",
    "json",
];

/// The usage line of a resumed run: `--resume` and the flags of a leg.
pub fn resume_usage() -> String {
    let leg = RUN
        .flags
        .iter()
        .filter(|f| LEG_FLAGS.contains(&f.name) && !matches!(f.name, "resume" | "time"));
    usage_line("run", "--resume CHECKPOINT --time S", leg)
}

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (scene_path, rest) = split_scene(args);
    let f = RUN.parse(rest)?;
    let json = f.has("json");
    let time = positive("time", f.get::<f64>("time")?.unwrap_or(1.0))?;
    let out = PathBuf::from(f.get::<String>("out")?.unwrap_or_else(|| "out/run".into()));
    let start = match f.get::<String>("resume")? {
        Some(file) => resumed(Path::new(&file), scene_path.as_deref(), &f, time)?,
        None => {
            let mut scene = scene_with_overrides(scene_path.as_deref(), &f)?;
            // Fidelity overrides (the scene's checks refuse what is out of range).
            if let Some(v) = f.get::<usize>("cells-per-rock")? {
                scene.fidelity.cells_per_rock = v;
            }
            if let Some(v) = f.get::<f64>("material-scale")? {
                scene.fidelity.material_scale = material_scale(v)?;
            }
            if let Some(v) = f.get::<f64>("time-step-safety")? {
                scene.fidelity.time_step_safety = v;
                scene.validate()?;
            }
            Start::Scene(Box::new(scene))
        }
    };
    let steps = match f.get::<String>("step")? {
        Some(v) => InputStep::parse_list(&v).map_err(|e| format!("--step: {e}"))?,
        None => Vec::new(),
    };
    if let Some(s) = steps.iter().find(|s| s.at_s >= time) {
        return Err(format!(
            "--step at {} s: the run ends at --time {time} s",
            s.at_s
        ));
    }
    let checkpoints = match f.get::<f64>("checkpoint")? {
        Some(v) => Some(Checkpoints {
            path: out.join("checkpoint.json"),
            every_s: positive("checkpoint", v)?,
        }),
        None => None,
    };
    let s = simulate(
        start,
        time,
        window(&f)?,
        backend(&f)?,
        &out,
        checkpoints.as_ref(),
        &steps,
    )?;
    emit(json, &s, || print_summary(&s, &out))
}

/// The start of a run resumed from the checkpoint `file`, which holds its scene: a scene file
/// or a flag that would change the scene is refused, and so is a `time` (s) the checkpoint has
/// already reached.
fn resumed(file: &Path, scene: Option<&Path>, f: &Flags, time: f64) -> Result<Start, String> {
    if let Some(p) = scene {
        return Err(format!(
            "--resume takes the scene from the checkpoint; drop the scene file {}",
            p.display()
        ));
    }
    if let Some(flag) = RUN
        .names()
        .filter(|k| !LEG_FLAGS.contains(k))
        .find(|k| f.get::<String>(k).ok().flatten().is_some())
    {
        return Err(format!(
            "--resume takes the scene from the checkpoint; --{flag} cannot change it"
        ));
    }
    let (c, progress) = checkpoint::read(file)?;
    if c.time() + 0.5 * c.engine.dt() >= time {
        return Err(format!(
            "the checkpoint {} is at t = {:.6} s already; --time (the whole run's simulated \
             time, s) must be beyond it",
            file.display(),
            c.time()
        ));
    }
    Ok(Start::Resume(Box::new(c), progress))
}

/// Where a run starts.
pub enum Start {
    /// A crusher built anew from the scene.
    Scene(Box<Scene>),
    /// The crusher and progress of a checkpoint.
    Resume(Box<Crusher>, RunProgress),
}

/// Where and how often a run writes its checkpoint.
pub struct Checkpoints {
    /// The checkpoint file (each write replaces it).
    pub path: PathBuf,
    /// Wall-clock time between writes, s; the run writes one at its end too.
    pub every_s: f64,
}

/// The scene file named first in `args` (when it is not a flag) and the flags after it.
pub fn split_scene(args: &[String]) -> (Option<PathBuf>, &[String]) {
    match args.first() {
        Some(a) if !a.starts_with("--") => (Some(PathBuf::from(a)), &args[1..]),
        _ => (None, args),
    }
}

/// The scene at `path` (the lab scene without one), with the machine flags of `run` applied:
/// `--css` (mm), `--speed` (rpm), `--feed` (t/h), `--feed-psd` (the feed's sizes, finer than
/// the scene's smallest rock bypassing), `--seed` and `--snapshots` (s). Values out of
/// range are refused here or by the scene's own checks when the crusher is built.
pub fn scene_with_overrides(path: Option<&Path>, f: &Flags) -> Result<Scene, String> {
    let mut scene = match path {
        Some(p) => Scene::from_file(p)?,
        None => Scene::lab(),
    };
    // The preset first, so that a fidelity flag beside it overrides its field.
    if let Some(name) = f.get::<String>("preset")? {
        scene
            .apply_preset(&name)
            .map_err(|e| format!("--preset: {e}"))?;
    }
    if let Some(v) = f.get::<f64>("css")? {
        scene.css_mm = positive("css", v)?;
    }
    if let Some(v) = f.get::<f64>("speed")? {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("--speed must be ≥ 0 rpm, got {v}"));
        }
        scene.eccentric_speed_rpm = v;
    }
    if let Some(v) = f.get::<f64>("feed")? {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("--feed must be ≥ 0 t/h, got {v}"));
        }
        scene.feed.rate_tph = v;
    }
    if let Some(v) = f.get::<String>("feed-psd")? {
        let (sieves, passing) = super::feed_arg::parse(&v)?;
        scene
            .set_feed_passing(&sieves, &passing)
            .map_err(|e| format!("--feed-psd: {e}"))?;
    }
    if let Some(v) = f.get::<u64>("seed")? {
        scene.seed = v;
    }
    if let Some(v) = f.get::<f64>("snapshots")? {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("--snapshots must be ≥ 0 s, got {v}"));
        }
        scene.output.snapshot_interval_s = v;
    }
    if f.has("whole-rocks") {
        scene.fidelity.whole_rocks = true;
    }
    if let Some(k) = f.get::<usize>("refine-into")? {
        scene.fidelity.refine_into = k;
    }
    if let Some(v) = f.get::<f64>("min-fragment")? {
        scene.fidelity.min_fragment_mm = Some(positive("min-fragment", v)?);
    }
    scene.validate()?;
    Ok(scene)
}

/// A softened-rock factor from the command line: in (0, 1].
pub fn material_scale(v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("--material-scale must be in (0, 1], got {v}"))
    }
}

/// The `--average-from S` flag (simulated s, ≥ 0): the summary averages the revolutions that
/// begin at or after it; without it, the last half of them.
pub fn window(f: &Flags) -> Result<Window, String> {
    match f.get::<f64>("average-from")? {
        None => Ok(Window::LastHalf),
        Some(t) if t.is_finite() && t >= 0.0 => Ok(Window::From(t)),
        Some(t) => Err(format!("--average-from must be ≥ 0 s, got {t}")),
    }
}

/// Refuse a `window` that no whole revolution of a run to `time` s at `speed_rpm` fits in.
/// Revolutions are counted from t = 0, one per period (with the eccentric stopped, a window is
/// a simulated second), and one closes at the first step past its end, so the run must go a
/// step or two beyond it.
fn window_fits(window: Window, time: f64, speed_rpm: f64, dt: f64) -> Result<(), String> {
    let Window::From(t) = window else {
        return Ok(());
    };
    let (period, what) = if speed_rpm > 0.0 {
        (60.0 / speed_rpm, format!("revolution at {speed_rpm} rpm"))
    } else {
        (1.0, "window with the eccentric stopped".to_string())
    };
    // The first revolution that begins at or after t (half a step's slack, as the summary).
    let first = ((t - 0.5 * dt) / period).ceil().max(0.0) * period;
    if first + period + 2.0 * dt > time {
        return Err(format!(
            "--average-from {t} s: the first whole {what} ({period:.4} s) to begin then \
             begins at {first:.4} s and would not end by --time {time} s"
        ));
    }
    Ok(())
}

/// The `--backend` flag (default auto).
pub fn backend(f: &Flags) -> Result<BackendChoice, String> {
    f.get::<String>("backend")?
        .unwrap_or_else(|| "auto".into())
        .parse()
}

/// Simulate from `start` until the simulated time is `time` s on the backend `choice` picks,
/// writing into `out` (created) the time series, product and chart after every revolution,
/// snapshots at the scene's interval, the checkpoint as `checkpoints` asks, then
/// `summary.json` (averaged over `window`) and the chart once more. The inputs are stepped as
/// `steps` (in time order) say, at the first step at or past each one's time, and a run with
/// steps writes them with its starting inputs to `input_steps.json`. Returns the summary.
pub fn simulate(
    start: Start,
    time: f64,
    window: Window,
    choice: BackendChoice,
    out: &Path,
    checkpoints: Option<&Checkpoints>,
    steps: &[InputStep],
) -> Result<Summary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let clock = Instant::now();
    let (mut c, before) = match start {
        Start::Scene(scene) => (Crusher::new(*scene)?, RunProgress::default()),
        Start::Resume(c, p) => (*c, p),
    };
    window_fits(window, time, c.speed_rpm(), c.engine.dt())?;
    if !steps.is_empty() {
        let record = StepRun {
            css_mm: c.css_mm(),
            speed_rpm: c.speed_rpm(),
            feed_tph: c.feed_tph(),
            steps: steps.to_vec(),
        };
        let text = serde_json::to_string_pretty(&record).map_err(|e| e.to_string())?;
        std::fs::write(out.join("input_steps.json"), text + "\n")
            .map_err(|e| format!("cannot write input_steps.json: {e}"))?;
    }
    let mut pending = steps.iter().peekable();
    let wall = |clock: &Instant| before.wall_s + clock.elapsed().as_secs_f64();
    // The checkpoint, when the run keeps one: the crusher and what the loop has done.
    let save = |c: &Crusher, wall_s: f64, snapshots: usize, next_snapshot_s: f64| {
        if let Some(k) = checkpoints {
            let p = RunProgress {
                wall_s,
                snapshots,
                next_snapshot_s,
            };
            keep(checkpoint::write(&k.path, c, p));
        }
    };
    if let (BackendChoice::Gpu, Some(note)) = (choice, &c.choose_backend(choice).note) {
        eprintln!("backend: {note}");
    }
    let snap = c.scene.output.snapshot_interval_s;
    let mut progress = Progress::new(c.time(), time, clock);
    let mut next_snap = before.next_snapshot_s;
    let mut snap_k = before.snapshots;
    let mut written = 0;
    let mut chart = RunChart::new(out, window);
    let mut last_checkpoint = clock;
    // Advance in slices so that progress and snapshots come out as the run goes.
    let slice = if snap > 0.0 { snap.min(0.01) } else { 0.01 };
    while c.time() + 0.5 * c.engine.dt() < time {
        if snap > 0.0 && c.time() + 0.5 * c.engine.dt() >= next_snap {
            let p = out.join(format!("snapshot_{snap_k:04}.vtu"));
            conecrusher::io::vtk::write_vtu(&c.engine, &p)?;
            snap_k += 1;
            next_snap += snap;
        }
        // A slice ends at the next snapshot's time, so a snapshot is taken at the first step
        // at or past its time, wherever the run (or its resumed leg) began.
        let mut t = (c.time() + slice).min(time);
        if snap > 0.0 {
            t = t.min(next_snap);
        }
        if let Some(s) = pending.peek() {
            t = t.min(s.at_s);
        }
        c.advance_to(t)?;
        while let Some(s) = pending.next_if(|s| c.time() + 0.5 * c.engine.dt() >= s.at_s) {
            s.apply(&mut c)?;
        }
        progress.show(&c);
        // Each finished revolution is on disk at once, so a long run that is stopped (or
        // fails) keeps what it measured.
        if c.sensors.revolutions.len() > written {
            written = c.sensors.revolutions.len();
            c.write_timeseries(out)?;
            c.write_product(out)?;
            chart.draw(&c);
        }
        if checkpoints.is_some_and(|k| last_checkpoint.elapsed().as_secs_f64() >= k.every_s) {
            save(&c, wall(&clock), snap_k, next_snap);
            last_checkpoint = Instant::now();
        }
    }
    progress.finish();
    let wall = wall(&clock);
    c.write_timeseries(out)?;
    c.write_product(out)?;
    save(&c, wall, snap_k, next_snap);
    let mut s = c.summary_over(wall, window);
    let selection = c.backend().selection();
    s.backend = selection.backend.to_string();
    s.adapter = selection.adapter.clone();
    s.backend_note = selection.note.clone();
    if s.nested_contacts > 0 {
        eprintln!(
            "warning: {} contact evaluations found a cell (nearly) inside another (a refined \
             cell's sub-cell born inside a neighbour, or a contact too soft for its load): \
             their energy is the Winkler estimate against the outer cell's nearest face, not \
             the contact law's (docs/physics.md, contact)",
            s.nested_contacts
        );
    }
    let text = serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?;
    std::fs::write(out.join("summary.json"), text + "\n")
        .map_err(|e| format!("cannot write summary.json: {e}"))?;
    chart.draw(&c);
    Ok(s)
}

/// The run's `responses.png`, redrawn after every revolution and at the end. It is drawn
/// beside and renamed over, so the chart a person opens mid-run is always whole. A chart that
/// cannot be drawn (no system font) is warned of once; the run goes on.
struct RunChart {
    path: PathBuf,
    /// The revolutions whose product the PSD panel shows.
    window: Window,
    warned: bool,
}

impl RunChart {
    fn new(out: &Path, window: Window) -> Self {
        Self {
            path: out.join("responses.png"),
            window,
            warned: false,
        }
    }

    fn draw(&mut self, c: &Crusher) {
        // The image writer picks the format from the extension, so the partial file ends in .png.
        let part = self.path.with_extension("part.png");
        let drawn =
            conecrusher::crusher::chart::write_chart(c, self.window, &part).and_then(|()| {
                std::fs::rename(&part, &self.path)
                    .map_err(|e| format!("cannot rename the chart: {e}"))
            });
        if let Err(e) = drawn {
            let _ = std::fs::remove_file(&part);
            if !self.warned {
                eprintln!("warning: no chart written: {e}");
                self.warned = true;
            }
        }
    }
}

/// A checkpoint that could not be written is a warning, not the end of the run: the run's own
/// outputs still come, and the last checkpoint written stays as it was.
fn keep(written: Result<(), String>) {
    if let Err(e) = written {
        eprintln!("warning: no checkpoint this time: {e}; the run goes on");
    }
}

/// The revolutions a summary averaged, in words.
fn averaged(s: &Summary) -> String {
    let from = s.averaged_from_s;
    match s.revolutions_averaged {
        0 => "the run (no whole revolution yet)".to_string(),
        1 => format!("the one revolution from {from:.4} s"),
        n => format!("the {n} revolutions from {from:.4} s"),
    }
}

/// `value ± se` with `digits` decimals (the value alone where there is no error).
pub fn pm(value: f64, se: Option<f64>, digits: usize) -> String {
    match se {
        Some(e) => format!("{value:.digits$} ± {e:.digits$}"),
        None => format!("{value:.digits$}"),
    }
}

/// What the ± of the printed summary rest on.
fn errors_rest_on(s: &Summary) -> String {
    if s.power_kw_se.is_none() {
        return "no errors: fewer than two revolutions averaged".to_string();
    }
    format!(
        "±: one standard error from the {} revolutions, their correlation included; P80's \
         from the {} of them with product",
        s.revolutions_averaged, s.product_revolutions_averaged
    )
}

/// The summary for a person.
fn print_summary(s: &Summary, out: &Path) {
    say!(
        "{}: {:.3} s simulated in {:.1} s ({} revolutions, {:.3e} cell-steps/s)\n\
         over {}:\n\
         power {} kW (motor {} kW), pressure {} MPa (crushing force {} kN), \
         throughput {} t/h, P80 {} mm\n\
         ({})\n\
         fed {:.4} kg = product {:.4} + hold-up {:.4} + lost {:.4} (error {:.1e} kg){}\n\
         outputs in {}",
        s.scene,
        s.sim_s,
        s.wall_s,
        s.revolutions,
        s.cell_steps_per_s,
        averaged(s),
        pm(s.power_kw, s.power_kw_se, 4),
        pm(s.motor_power_kw, s.motor_power_kw_se, 4),
        pm(s.pressure_mpa, s.pressure_mpa_se, 4),
        pm(s.crushing_force_kn, s.crushing_force_kn_se, 4),
        pm(s.throughput_tph, s.throughput_tph_se, 4),
        pm(s.p80_mm, s.p80_mm_se, 2),
        errors_rest_on(s),
        s.fed_kg,
        s.product_kg,
        s.holdup_kg,
        s.lost_kg,
        s.mass_balance_error_kg,
        if s.choked { "; feed CHOKED" } else { "" },
        out.display()
    );
    if !s.steady {
        let over = averaged(s);
        say!(
            "not steady: the hold-up changed by {:+.4} kg over {over} (more than {:.0}% of \
             what entered meanwhile), so these are not the chamber's steady responses yet; \
             run longer, or average later revolutions (--average-from S)",
            s.holdup_rise_kg,
            100.0 * conecrusher::crusher::report::STEADY_SHARE
        );
    }
}

/// A progress line on stderr: simulated time, ETA, live cells and the mean power of the
/// revolution in progress.
struct Progress {
    /// Simulated time this leg of the run starts from, s.
    from: f64,
    total: f64,
    start: Instant,
    /// Fraction of the run at the last line written to a log.
    last: f64,
    /// Wall seconds of this leg at the last line (or redraw), s.
    last_wall: f64,
    tty: bool,
}

/// In a log, a line at least this often (wall s), for runs whose 10% take long.
const LOG_EVERY_S: f64 = 300.0;

impl Progress {
    fn new(from: f64, total: f64, start: Instant) -> Self {
        Progress {
            from,
            total,
            start,
            last: -1.0,
            last_wall: 0.0,
            tty: std::io::stderr().is_terminal(),
        }
    }

    fn show(&mut self, c: &Crusher) {
        let el = self.start.elapsed().as_secs_f64();
        let frac = (c.time() / self.total).clamp(0.0, 1.0);
        // The ETA from this leg's pace (a resumed run's earlier legs are not timed here).
        let leg = ((c.time() - self.from) / (self.total - self.from)).clamp(0.0, 1.0);
        // On a terminal redraw twice a second; in a log write a line per 10%, and at least
        // one every LOG_EVERY_S.
        let due = if self.tty {
            el - self.last_wall >= 0.5
        } else {
            (frac * 10.0).floor() > (self.last * 10.0).floor() || el - self.last_wall >= LOG_EVERY_S
        };
        if !due {
            return;
        }
        self.last = frac;
        self.last_wall = el;
        let eta = if leg > 0.0 {
            el * (1.0 - leg) / leg
        } else {
            0.0
        };
        let width = 30;
        let done = (frac * width as f64) as usize;
        let line = format!(
            "[{}{}] {:.3}/{:.3} s sim, ETA {:.0} s, {} cells, power {:.3} kW (revolution so far)",
            "#".repeat(done),
            "-".repeat(width - done),
            c.time(),
            self.total,
            eta,
            c.engine.bodies.len(),
            c.sensors.window_power() / 1e3
        );
        let mut e = std::io::stderr();
        if self.tty {
            let _ = write!(e, "\r{line}");
        } else {
            let _ = writeln!(e, "{line}");
        }
        let _ = e.flush();
    }

    fn finish(&self) {
        if self.tty {
            eprintln!();
        }
    }
}
