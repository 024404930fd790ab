//! The run's chart (PNG): product PSD and the per-revolution responses.

use super::sim::Crusher;
use std::path::Path;

/// Write the chart to `path`.
pub fn write_chart(_c: &Crusher, _path: &Path) -> Result<(), String> {
    Err("charts are not built yet".into())
}
