//! One design point of a sweep or a calibration run as a task of its own: in its own folder,
//! taken as done when the record of what it was run as is there, resumed from its own
//! checkpoint when an earlier try was stopped, and otherwise run as `conecrusher run` runs it.
//! The points of one design can so run in separate processes, on separate machines, or again
//! after a worker died, and the command that gathers them gets the same summaries as one
//! process running them in turn (the DEM is deterministic and a resumed run is the run taken
//! in one go).

use super::run_cmd::{simulate, Checkpoints, Start};
use conecrusher::crusher::backend::BackendChoice;
use conecrusher::crusher::checkpoint;
use conecrusher::crusher::report::{Summary, Window};
use conecrusher::crusher::Scene;
use conecrusher::surrogate::calibration::scene_digest;
use std::path::{Path, PathBuf};

/// The file in a point's folder that says what the point was run as; written when its run
/// has ended.
pub const RECORD: &str = "design_point.json";

/// The checkpoint file a point's run keeps in its folder.
pub const CHECKPOINT: &str = "checkpoint.json";

/// A design point: its folder and the record of what it is run as (any JSON the command
/// chooses: the scene's digest, the point's inputs, the run time and window).
pub struct PointTask {
    /// The point's output folder.
    pub dir: PathBuf,
    /// What the point is run as.
    pub record: serde_json::Value,
}

/// How a point's summary was had.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum How {
    /// Its folder held the run, with this record.
    AlreadyRun,
    /// Its run went on from the checkpoint in its folder.
    Resumed,
    /// Run from the start.
    Run,
}

impl PointTask {
    /// The summary of this point's run, when its folder holds the run with this record.
    pub fn done(&self) -> Option<Summary> {
        let text = std::fs::read_to_string(self.dir.join(RECORD)).ok()?;
        let found: serde_json::Value = serde_json::from_str(&text).ok()?;
        if found != self.record {
            return None;
        }
        let text = std::fs::read_to_string(self.dir.join("summary.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Run the point on `scene` for `time` s: taken from its folder when done, resumed from
    /// the checkpoint there when one of this scene's is (written every `checkpoint_every_s`
    /// wall seconds when given), run from the start otherwise; the record is written when the
    /// run ends.
    pub fn run(
        &self,
        scene: Scene,
        time: f64,
        window: Window,
        choice: BackendChoice,
        checkpoint_every_s: Option<f64>,
    ) -> Result<(Summary, How), String> {
        if let Some(s) = self.done() {
            return Ok((s, How::AlreadyRun));
        }
        let path = self.dir.join(CHECKPOINT);
        let (start, how) = match self.resumable(&path, &scene, time)? {
            Some(start) => (start, How::Resumed),
            None => (Start::Scene(Box::new(scene)), How::Run),
        };
        let checkpoints = checkpoint_every_s.map(|every_s| Checkpoints {
            path: path.clone(),
            every_s,
        });
        let summary = simulate(
            start,
            time,
            window,
            choice,
            &self.dir,
            checkpoints.as_ref(),
            &[],
        )?;
        let text = serde_json::to_string_pretty(&self.record).map_err(|e| e.to_string())?;
        std::fs::write(self.dir.join(RECORD), text + "\n")
            .map_err(|e| format!("cannot write {}: {e}", self.dir.join(RECORD).display()))?;
        Ok((summary, how))
    }

    /// The start from the checkpoint at `path`, when there is one of `scene` short of `time`;
    /// one of another scene, or one that does not read, is set aside with a warning.
    fn resumable(&self, path: &Path, scene: &Scene, time: f64) -> Result<Option<Start>, String> {
        if !path.exists() {
            return Ok(None);
        }
        match checkpoint::read(path) {
            Ok((c, progress)) => {
                if scene_digest(&c.scene)? != scene_digest(scene)? {
                    eprintln!(
                        "warning: {} is another scene's: this point runs from the start",
                        path.display()
                    );
                    Ok(None)
                } else if c.time() + 0.5 * c.engine.dt() >= time {
                    eprintln!(
                        "warning: {} is at t = {:.6} s, not short of {time} s: this point runs \
                         from the start",
                        path.display(),
                        c.time()
                    );
                    Ok(None)
                } else {
                    eprintln!("  resumed from {} at t = {:.6} s", path.display(), c.time());
                    Ok(Some(Start::Resume(Box::new(c), progress)))
                }
            }
            Err(e) => {
                eprintln!("warning: {e}: this point runs from the start");
                Ok(None)
            }
        }
    }
}

/// The task flags of a design of `total` points: `--points` (the points to run, or `None`
/// for all) and `--checkpoint` (wall seconds between checkpoints).
pub fn task_flags(
    f: &super::Flags,
    total: usize,
) -> Result<(Option<Vec<usize>>, Option<f64>), String> {
    let only = match f.get::<String>("points")? {
        Some(text) => Some(parse_points(&text, total)?),
        None => None,
    };
    let every = match f.get::<f64>("checkpoint")? {
        Some(s) => Some(super::positive("checkpoint", s)?),
        None => None,
    };
    Ok((only, every))
}

/// `--points K1,K2,..` from `text`: the design points to run, numbered from 1 as `--plan`
/// lists them, each once.
pub fn parse_points(text: &str, total: usize) -> Result<Vec<usize>, String> {
    let mut list = Vec::new();
    for x in text.split(',') {
        let k = x
            .trim()
            .parse::<usize>()
            .ok()
            .filter(|k| (1..=total).contains(k))
            .ok_or_else(|| {
                format!("--points: '{x}' is not a design point: give numbers from 1 to {total}")
            })?;
        if !list.contains(&k) {
            list.push(k);
        }
    }
    Ok(list)
}

/// The command that runs design point `k` alone: `args` (the command's own, after its name)
/// without `--plan`, `--json` and any `--points`, with `--points k`.
pub fn point_command(name: &str, args: &[String], k: usize) -> Vec<String> {
    let mut c = vec!["conecrusher".to_string(), name.to_string()];
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--plan" | "--json" => {}
            "--points" => {
                rest.next();
            }
            _ => c.push(a.clone()),
        }
    }
    c.extend(["--points".to_string(), k.to_string()]);
    c
}

/// `--plan`: the design's points and nothing run. With `json`, a row per point: its number
/// (from 1), folder, record, whether it has run and the command that runs it alone (command
/// `name` with its `args` and `--points K`); otherwise a line per point, `describe` giving the
/// point in words from its record.
pub fn print_plan(
    name: &str,
    args: &[String],
    tasks: &[PointTask],
    json: bool,
    describe: impl Fn(&serde_json::Value) -> String,
) {
    if json {
        let rows: serde_json::Value = tasks
            .iter()
            .enumerate()
            .map(|(i, t)| {
                serde_json::json!({
                    "point": i + 1,
                    "dir": t.dir.display().to_string(),
                    "record": t.record,
                    "run": t.done().is_some(),
                    "command": point_command(name, args, i + 1),
                })
            })
            .collect();
        say!("{rows}");
        return;
    }
    for (i, t) in tasks.iter().enumerate() {
        let state = if t.done().is_some() {
            "already run"
        } else {
            "to run"
        };
        say!(
            "{}: {}: {} ({state})",
            i + 1,
            describe(&t.record),
            t.dir.display()
        );
    }
}

/// What `--points` leaves to the person: the points run and how to gather them.
pub fn points_done(out: &Path, only: &[usize], total: usize) {
    let list: Vec<String> = only.iter().map(|k| k.to_string()).collect();
    eprintln!(
        "ran design point(s) {} of {total} into {}; nothing gathered: run the command again \
         without --points once every point has run (`--plan` shows which have)",
        list.join(","),
        out.display()
    );
}
