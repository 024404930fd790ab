//! A long run's checkpoint: the whole [`Crusher`] (scene, machine, every array of the engine,
//! feed, sensors and products) as JSON with exact float round trips, plus what the run loop
//! needs to go on where it stopped (wall time spent, snapshots written) and the folder the
//! scene was read from (which a scene does not serialize). A run resumed from a checkpoint
//! steps on bit for bit as the run that wrote it would have.
//!
//! Files are written whole or not at all: into a sibling `.part` file that is renamed over
//! the checkpoint once complete, so a run killed while writing leaves the last good one.

use super::Crusher;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// First line of a checkpoint file.
const MAGIC: &str = "ConeCrusher checkpoint v1";

/// What a run had done when it wrote the checkpoint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunProgress {
    /// Wall-clock time spent on the run so far, s (over every leg of a resumed run).
    pub wall_s: f64,
    /// VTK snapshots written so far (the next one's number).
    pub snapshots: usize,
    /// Simulated time of the next snapshot, s.
    pub next_snapshot_s: f64,
}

#[derive(Serialize)]
struct Writing<'a> {
    version: &'a str,
    scene_dir: Option<&'a Path>,
    progress: RunProgress,
    crusher: &'a Crusher,
}

#[derive(Deserialize)]
struct Reading {
    version: String,
    scene_dir: Option<PathBuf>,
    progress: RunProgress,
    crusher: Crusher,
}

/// Write `c` and `progress` to `path` (replacing it only once the new file is complete).
pub fn write(path: &Path, c: &Crusher, progress: RunProgress) -> Result<(), String> {
    let doc = Writing {
        version: env!("CARGO_PKG_VERSION"),
        scene_dir: c.scene.base_dir.as_deref(),
        progress,
        crusher: c,
    };
    let mut part = path.as_os_str().to_owned();
    part.push(".part");
    let part = PathBuf::from(part);
    let fail = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", part.display());
    {
        let f = std::fs::File::create(&part).map_err(|e| fail(&e))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{MAGIC}").map_err(|e| fail(&e))?;
        serde_json::to_writer(&mut w, &doc).map_err(|e| fail(&e))?;
        w.flush().map_err(|e| fail(&e))?;
        w.get_ref().sync_all().map_err(|e| fail(&e))?;
    }
    std::fs::rename(&part, path)
        .map_err(|e| format!("cannot move {} to {}: {e}", part.display(), path.display()))
}

/// The crusher and run progress in the checkpoint at `path`, ready to step on.
pub fn read(path: &Path) -> Result<(Crusher, RunProgress), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let head = format!("{MAGIC}\n");
    let body = bytes.strip_prefix(head.as_bytes()).ok_or_else(|| {
        format!(
            "{} is not a ConeCrusher checkpoint (expected a first line '{MAGIC}')",
            path.display()
        )
    })?;
    let doc: Reading = serde_json::from_slice(body).map_err(|e| {
        format!(
            "{} does not read as a checkpoint of this build ({}): {e}",
            path.display(),
            env!("CARGO_PKG_VERSION")
        )
    })?;
    if !(doc.progress.wall_s.is_finite() && doc.progress.wall_s >= 0.0) {
        return Err(format!(
            "{}: the wall time spent ({}) must be a finite number ≥ 0 s",
            path.display(),
            doc.progress.wall_s
        ));
    }
    let mut c = doc.crusher;
    c.relink(doc.scene_dir)
        .map_err(|e| format!("{} (written by {}): {e}", path.display(), doc.version))?;
    Ok((c, doc.progress))
}
