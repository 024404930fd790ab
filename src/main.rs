//! `conecrusher`: the command-line front end. It only dispatches: each command parses its
//! own flags in its module under [`cli`], and the usage text is made from their declarations.

use std::io::Write;
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rest = args.get(1..).unwrap_or(&[]);
    let result = match args.first().map(String::as_str) {
        Some("bench") => cli::bench_cmd::run(rest),
        Some("run") => cli::run_cmd::run(rest),
        Some("sweep") => cli::sweep_cmd::run(rest),
        Some("sweep-chart") => cli::sweep_cmd::chart(rest),
        Some("calibrate-surrogate") => cli::calibrate_cmd::run(rest),
        Some("surrogate") => cli::surrogate_cmd::run(rest),
        Some("fit-transient") => cli::transient_cmd::run(rest),
        Some("presets") => cli::presets_cmd::run(rest),
        Some("replicates") => cli::replicates_cmd::run(rest),
        Some("pack") => cli::pack_cmd::run(rest),
        Some("--help") | Some("-h") | Some("help") => {
            // A closed pipe (`conecrusher --help | head`) is no error.
            let _ = writeln!(std::io::stdout(), "{}", cli::usage());
            Ok(())
        }
        Some(other) => Err(format!("unknown command '{other}'\n{}", cli::usage())),
        None => Err(cli::usage()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
