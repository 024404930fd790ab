//! The command line: each command declares its flags once ([`Command`]), and both its parser
//! and its line of the usage text are made from that declaration, so the usage cannot list a
//! flag the command does not take or miss one it does. The commands live in their own
//! modules: [`run_cmd`], [`sweep_cmd`], [`bench_cmd`], [`pack_cmd`], [`replicates_cmd`] and
//! the rest.

/// Print a line of the report to standard output, as `println!` does, except that a reader
/// gone away (`conecrusher presets | head -1`) ends the output quietly instead of panicking.
/// Defined before the command modules so that they all see it.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod bench_cmd;
pub mod calibrate_cmd;
pub mod feed_arg;
pub mod pack_cmd;
pub mod point_task;
pub mod presets_cmd;
pub mod replicates_cmd;
pub mod run_cmd;
pub mod stability_cmd;
pub mod surrogate_cmd;
pub mod sweep_cmd;
pub mod transient_cmd;

use conecrusher::dem::Material;
use std::path::PathBuf;

/// One flag: `--name VALUE`, or a bare switch `--name` when `value` is empty.
pub struct Flag {
    /// The name, without the dashes.
    pub name: &'static str,
    /// What the value is, as the usage shows it (`N`, `MM`, `cpu|gpu|auto`); empty for a switch.
    pub value: &'static str,
    /// Whether the command needs it (shown without brackets).
    pub required: bool,
}

/// A flag taking a value.
pub const fn flag(name: &'static str, value: &'static str) -> Flag {
    Flag {
        name,
        value,
        required: false,
    }
}

/// A flag the command needs.
pub const fn required(name: &'static str, value: &'static str) -> Flag {
    Flag {
        name,
        value,
        required: true,
    }
}

/// A bare switch.
pub const fn switch(name: &'static str) -> Flag {
    Flag {
        name,
        value: "",
        required: false,
    }
}

/// A command's words, positional arguments and flags.
pub struct Command {
    /// The words after `conecrusher`, e.g. `bench impact`.
    pub name: &'static str,
    /// The positional arguments as the usage shows them, e.g. `[SCENE.json]` (may be empty).
    pub args: &'static str,
    /// The flags it takes.
    pub flags: &'static [Flag],
}

impl Command {
    /// Its line of the usage text.
    pub fn usage(&self) -> String {
        usage_line(self.name, self.args, self.flags.iter())
    }

    /// Parse `args` (after the positional ones) against the declared flags: a bare argument,
    /// an undeclared flag, or a flag without its value, is an error.
    pub fn parse(&self, args: &[String]) -> Result<Flags, String> {
        let mut f = Flags {
            pairs: Vec::new(),
            switches: Vec::new(),
        };
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let Some(name) = a.strip_prefix("--") else {
                return Err(format!("unexpected argument '{a}'"));
            };
            match self.flags.iter().find(|d| d.name == name) {
                None => return Err(format!("unknown flag --{name}")),
                Some(d) if d.value.is_empty() => f.switches.push(name.to_string()),
                Some(_) => {
                    let v = it
                        .next()
                        .ok_or_else(|| format!("flag --{name} needs a value"))?;
                    f.pairs.push((name.to_string(), v.clone()));
                }
            }
        }
        Ok(f)
    }

    /// The names of its flags.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.flags.iter().map(|f| f.name)
    }
}

/// A usage line from a command's words, positional arguments and flags.
pub fn usage_line<'a>(name: &str, args: &str, flags: impl Iterator<Item = &'a Flag>) -> String {
    let mut line = format!("  conecrusher {name}");
    if !args.is_empty() {
        line += &format!(" {args}");
    }
    for f in flags {
        let text = match f.value {
            "" => format!("--{}", f.name),
            v => format!("--{} {v}", f.name),
        };
        line += &if f.required {
            format!(" {text}")
        } else {
            format!(" [{text}]")
        };
    }
    line
}

/// The usage text: every command's line, and the bond laws `--law` takes.
pub fn usage() -> String {
    let mut lines = vec!["usage:".to_string()];
    lines.push(run_cmd::RUN.usage());
    lines.push(run_cmd::resume_usage());
    lines.push(sweep_cmd::SWEEP.usage());
    lines.push(sweep_cmd::CHART.usage());
    lines.push(presets_cmd::PRESETS.usage());
    lines.push(replicates_cmd::REPLICATES.usage());
    lines.push(calibrate_cmd::CALIBRATE.usage());
    lines.push(surrogate_cmd::SURROGATE.usage());
    lines.push(transient_cmd::FIT_TRANSIENT.usage());
    lines.push(pack_cmd::PACK.usage());
    lines.extend(bench_cmd::BENCHES.iter().map(|c| c.usage()));
    lines.push(format!("laws: {}", conecrusher::dem::bondlaw::law_names()));
    lines.join("\n")
}

/// Parsed flags: `--name value` pairs and bare `--switch`es ([`Command::parse`]).
pub struct Flags {
    pairs: Vec<(String, String)>,
    switches: Vec<String>,
}

impl Flags {
    /// The value of flag `name` (the last one given), read as a `T`.
    pub fn get<T: std::str::FromStr>(&self, name: &str) -> Result<Option<T>, String> {
        match self.pairs.iter().rev().find(|(k, _)| k == name) {
            None => Ok(None),
            Some((_, v)) => v
                .parse::<T>()
                .map(Some)
                .map_err(|_| format!("flag --{name}: cannot read '{v}'")),
        }
    }

    /// Whether the switch `name` was given.
    pub fn has(&self, name: &str) -> bool {
        self.switches.iter().any(|s| s == name)
    }

    /// These flags without the flags `names` (a command that reads them its own way).
    pub fn without(&self, names: &[&str]) -> Flags {
        Flags {
            pairs: self
                .pairs
                .iter()
                .filter(|(k, _)| !names.contains(&k.as_str()))
                .cloned()
                .collect(),
            switches: self.switches.clone(),
        }
    }
}

/// `args` split at the first flag: the positional arguments before it (file paths, say), and
/// the flags from it on.
pub fn positional(args: &[String]) -> (&[String], &[String]) {
    let split = args
        .iter()
        .position(|a| a.starts_with("--"))
        .unwrap_or(args.len());
    args.split_at(split)
}

/// `v` if it is a positive number; an error naming flag `name` otherwise.
pub fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("--{name} must be a positive number, got {v}"))
    }
}

/// Print `r` as one JSON object when `json` is set, otherwise run `human` to print it for a
/// person.
pub fn emit<T: serde::Serialize>(json: bool, r: &T, human: impl FnOnce()) -> Result<(), String> {
    if json {
        say!("{}", serde_json::to_string(r).map_err(|e| e.to_string())?);
    } else {
        human();
    }
    Ok(())
}

/// The material of `--material FILE`, or granite.
pub fn material(f: &Flags) -> Result<Material, String> {
    match f.get::<String>("material")? {
        Some(p) => Material::from_file(&PathBuf::from(p)),
        None => Ok(Material::granite()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_usage_lists_each_command_with_exactly_the_flags_it_parses() {
        let text = usage();
        for c in bench_cmd::BENCHES.iter().chain([
            &run_cmd::RUN,
            &sweep_cmd::SWEEP,
            &sweep_cmd::CHART,
            &pack_cmd::PACK,
            &presets_cmd::PRESETS,
            &replicates_cmd::REPLICATES,
            &calibrate_cmd::CALIBRATE,
            &surrogate_cmd::SURROGATE,
            &transient_cmd::FIT_TRANSIENT,
        ]) {
            let line = text
                .lines()
                .find(|l| l.starts_with(&format!("  conecrusher {} ", c.name)))
                .unwrap_or_default();
            let listed = line.matches(" --").count() + line.matches("[--").count();
            assert_eq!(listed, c.flags.len(), "{line}");
            for f in c.flags {
                let args: Vec<String> = if f.value.is_empty() {
                    vec![format!("--{}", f.name)]
                } else {
                    vec![format!("--{}", f.name), "1".into()]
                };
                assert!(c.parse(&args).is_ok(), "{} --{}", c.name, f.name);
            }
            let e = c.parse(&["--no-such".into(), "1".into()]).err();
            assert_eq!(e.as_deref(), Some("unknown flag --no-such"));
        }
        assert!(text.contains("laws: brittle, linear-softening"), "{text}");
    }
}
