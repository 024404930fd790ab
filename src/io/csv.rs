//! Minimal CSV writing for curves and tables.

use std::io::Write;
use std::path::Path;

/// Write a header and rows of numbers to `path`, creating parent folders; a NaN is a missing
/// value and is written as an empty field. The file is written
/// beside its final name and then renamed over it, so a reader (or a run stopped mid-write)
/// sees either the previous whole file or the new whole file, never a part of one.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<f64>]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
    }
    let mut partial = path.as_os_str().to_owned();
    partial.push(".partial");
    let partial = std::path::PathBuf::from(partial);
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&partial)
            .map_err(|e| format!("cannot create {}: {e}", partial.display()))?,
    );
    let io = |e: std::io::Error| format!("writing {}: {e}", partial.display());
    writeln!(f, "{}", header.join(",")).map_err(io)?;
    for r in rows {
        let line: Vec<String> = r
            .iter()
            .map(|x| {
                if x.is_nan() {
                    String::new()
                } else {
                    format!("{x:.9e}")
                }
            })
            .collect();
        writeln!(f, "{}", line.join(",")).map_err(io)?;
    }
    f.flush().map_err(io)?;
    drop(f);
    std::fs::rename(&partial, path).map_err(|e| {
        format!(
            "cannot move {} to {}: {e}",
            partial.display(),
            path.display()
        )
    })
}

/// Read a file [`write_csv`] wrote (or any header line and rows of numbers): the header's
/// names and the rows, an empty field read as NaN. A field that is not a number is refused
/// with its line and column.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| format!("{} is empty", path.display()))?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let row = line
            .split(',')
            .enumerate()
            .map(|(j, x)| {
                let x = x.trim();
                if x.is_empty() {
                    Ok(f64::NAN)
                } else {
                    x.parse::<f64>().map_err(|_| {
                        format!(
                            "{} line {}: column {} is not a number: {x:?}",
                            path.display(),
                            i + 2,
                            header.get(j).map_or("?", |s| s.as_str())
                        )
                    })
                }
            })
            .collect::<Result<Vec<f64>, String>>()?;
        if row.len() != header.len() {
            return Err(format!(
                "{} line {}: {} fields for {} columns",
                path.display(),
                i + 2,
                row.len(),
                header.len()
            ));
        }
        rows.push(row);
    }
    Ok((header, rows))
}
