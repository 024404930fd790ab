//! `conecrusher replicates RUN.. [--against RUN,..] [--json]`: runs of one setting on
//! different seeds pooled, each response's mean with its standard error over the seeds, and
//! the paired difference from another setting run on the same seeds
//! ([`conecrusher::crusher::replicates`]). It runs nothing: it reads the runs' summaries.

use super::run_cmd::shared::JSON;
use super::{emit, flag, positional, Command};
use conecrusher::crusher::replicates::{pool, Pooled};
use conecrusher::crusher::report::Summary;
use std::path::Path;

/// `replicates`'s flags.
pub const REPLICATES: Command = Command {
    name: "replicates",
    args: "RUN [RUN ..]",
    flags: &[flag("against", "RUN,RUN,.."), JSON],
};

/// The summary of a run: `RUN` is the run's folder or its `summary.json`.
fn read(run: &str) -> Result<(Summary, String), String> {
    let p = Path::new(run);
    let file = if p.is_dir() {
        p.join("summary.json")
    } else {
        p.to_path_buf()
    };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let s: Summary = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a run's summary.json: {e}", file.display()))?;
    Ok((s, run.to_string()))
}

/// `x` to four significant figures, in exponent form when very large or small.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor();
    if !(-3.0..5.0).contains(&mag) {
        return format!("{x:.3e}");
    }
    format!("{x:.*}", (3.0 - mag).max(0.0) as usize)
}

/// An optional figure, or a dash.
fn opt(x: Option<f64>) -> String {
    x.map_or("-".into(), sig)
}

/// Print the pooled responses for a person.
fn print(p: &Pooled) {
    let seeds: Vec<String> = p
        .seeds
        .iter()
        .map(|s| s.map_or("?".into(), |s| s.to_string()))
        .collect();
    say!(
        "{} replicates of '{}' at {}; seeds {}",
        p.seeds.len(),
        p.scene,
        p.setting,
        seeds.join(", ")
    );
    say!(
        "{:<40} {:>24} {:>12} {:>14} {:>8}",
        "response",
        "mean ± SE over seeds",
        "SD",
        "runs' own SE",
        "SD / own"
    );
    for r in &p.responses {
        let ratio = r.sd.zip(r.own_se).filter(|(_, o)| *o > 0.0);
        say!(
            "{:<40} {:>24} {:>12} {:>14} {:>8}",
            format!("{} ({})", r.name, r.unit),
            format!("{} ± {}", sig(r.mean), opt(r.se)),
            opt(r.sd),
            opt(r.own_se),
            ratio.map_or("-".into(), |(s, o)| format!("{:.1}", s / o))
        );
    }
    let Some(against) = &p.against else {
        return;
    };
    say!(
        "\nthese − the runs at {against} (paired by {}):",
        p.paired_by.as_deref().unwrap_or("order")
    );
    say!(
        "{:<40} {:>24} {:>12}",
        "response",
        "difference ± paired SE",
        "unpaired SE"
    );
    for r in &p.responses {
        let Some(d) = r.difference else { continue };
        say!(
            "{:<40} {:>24} {:>12}",
            format!("{} ({})", r.name, r.unit),
            format!("{} ± {}", sig(d), opt(r.difference_se)),
            opt(r.unpaired_se)
        );
    }
}

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (paths, rest) = positional(args);
    let f = REPLICATES.parse(rest)?;
    let runs = paths
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let against = match f.get::<String>("against")? {
        None => None,
        Some(list) => Some(
            list.split(',')
                .filter(|s| !s.is_empty())
                .map(read)
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    let pooled = pool(&runs, against.as_deref())?;
    if pooled.seeds.iter().any(Option::is_none) {
        eprintln!(
            "warning: a summary without its seed (written before summaries kept it): \
             its seed cannot be checked against the others'"
        );
    }
    emit(f.has("json"), &pooled, || print(&pooled))
}

#[cfg(test)]
mod tests {
    use super::sig;

    #[test]
    fn figures_keep_four_significant_digits() {
        assert_eq!(sig(0.021734), "0.02173");
        assert_eq!(sig(9.714), "9.714");
        assert_eq!(sig(1234.4), "1234");
        assert_eq!(sig(1.30e8), "1.300e8");
        assert_eq!(sig(-0.5), "-0.5000");
        assert_eq!(sig(0.0), "0");
    }
}
