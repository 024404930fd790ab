//! `conecrusher pack`: the FMU archive from modelDescription.xml, the built library and
//! `resources/`.

use super::{flag, Command};
use std::path::PathBuf;

/// `pack`'s flags.
pub const PACK: Command = Command {
    name: "pack",
    args: "",
    flags: &[
        flag("lib", "target/release/libconecrusher.so"),
        flag("windows-dll", "FILE.dll"),
        flag("out", "fmu/ConeCrusher.fmu"),
    ],
};

/// `pack`: write the FMU from modelDescription.xml, the built cdylib, the cross-built Windows
/// DLL when `--windows-dll` names one (scripts/windows_dll.sh, called by scripts/pack.sh), and
/// resources/ (paths relative to the working directory, the repository root).
pub fn run(args: &[String]) -> Result<(), String> {
    let f = PACK.parse(args)?;
    let lib: PathBuf = f
        .get("lib")?
        .unwrap_or_else(|| PathBuf::from("target/release/libconecrusher.so"));
    let out: PathBuf = f
        .get("out")?
        .unwrap_or_else(|| PathBuf::from("fmu/ConeCrusher.fmu"));
    if !lib.is_file() {
        return Err(format!(
            "{} not found: build it first (cargo build --release --lib)",
            lib.display()
        ));
    }
    let dll: Option<PathBuf> = f.get("windows-dll")?;
    if let Some(d) = &dll {
        if !d.is_file() {
            return Err(format!(
                "{} not found: cross-build it first (bash scripts/windows_dll.sh)",
                d.display()
            ));
        }
    }
    let names = conecrusher::fmi::pack::pack(
        std::path::Path::new("modelDescription.xml"),
        &lib,
        dll.as_deref(),
        std::path::Path::new("resources"),
        &out,
    )?;
    say!("{}: {} files", out.display(), names.len());
    for n in names {
        say!("  {n}");
    }
    Ok(())
}
