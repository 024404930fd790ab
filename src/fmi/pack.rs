//! Writes `ConeCrusher.fmu`: modelDescription.xml, the shared library as
//! `binaries/x86_64-linux/ConeCrusher.so` and the `resources/` folder, deflated, with forward
//! slashes in every name.

use std::io::Write;
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;
use zip::CompressionMethod;

/// Platform folder of the binary inside the FMU.
pub const PLATFORM: &str = "x86_64-linux";

/// Files of `dir` (recursive), sorted, as (path on disk, name in the archive under `prefix`).
fn walk(dir: &Path, prefix: &str, out: &mut Vec<(PathBuf, String)>) -> Result<(), String> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(Result::ok)
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        let inner = format!("{prefix}/{name}");
        if path.is_dir() {
            walk(&path, &inner, out)?;
        } else {
            out.push((path, inner));
        }
    }
    Ok(())
}

/// Pack the FMU from `model_description`, `library` (the cdylib) and `resources` into `out`.
/// Returns the archive's entry names.
pub fn pack(
    model_description: &Path,
    library: &Path,
    resources: &Path,
    out: &Path,
) -> Result<Vec<String>, String> {
    let mut files = vec![
        (
            model_description.to_path_buf(),
            "modelDescription.xml".to_string(),
        ),
        (
            library.to_path_buf(),
            format!(
                "binaries/{PLATFORM}/{}.so",
                super::variables::MODEL_IDENTIFIER
            ),
        ),
    ];
    walk(resources, "resources", &mut files)?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let mut names = Vec::new();
    for (path, name) in files {
        let data = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mode = if name.ends_with(".so") { 0o755 } else { 0o644 };
        let opts = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .unix_permissions(mode);
        zip.start_file(name.as_str(), opts)
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(&data).map_err(|e| format!("{name}: {e}"))?;
        names.push(name);
    }
    zip.finish()
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(names)
}
