//! The FMU's Windows DLL, run as a Windows importer runs it: the C importer
//! (`tests/c/run_fmu.c`) cross-built with mingw-w64 and run under wine loads
//! `binaries/x86_64-windows/ConeCrusher.dll` from the unpacked `fmu/ConeCrusher.fmu`, its own
//! folder first, instantiates the default scene, steps it and reads the outputs. The same
//! importer built for Linux runs the Linux binary beside it.
//!
//! Wine 8.0 has no `bcryptprimitives.dll`, whose `ProcessPrng` Rust's std imports: a
//! test-only shim (`tests/c/process_prng_shim.c`, ProcessPrng over RtlGenRandom) goes beside
//! the FMU's DLL. Windows itself has the real one.
//!
//! Needs mingw-w64 and wine64 (`scripts/setup.sh` installs both) and an FMU packed with the
//! DLL (`scripts/pack.sh`); the tests fail, naming what is missing, without them.

mod common;

use common::importer::{c_source, compile, fmi3_headers, fmu_path, linux_c_importer, rows};
use common::importer::{scratch, unpack};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Communication steps of 0.02 s compared: 0.4 s of the lab scene, the feed in the chamber
/// by 0.08 s and the first product out at 0.30 s.
const STEPS: usize = 20;

/// The largest relative difference allowed between the two platforms' outputs. The two
/// builds' maths libraries (glibc's against msvcrt's `exp`, `pow`, `sin`, ...) may differ in
/// the last bit, and the DEM is chaotic (contacts and bond failures switch on thresholds), so
/// a last-bit difference can grow: the runs are bit-identical up to 0.28 s, and from the
/// revolution that ends at 0.30 s on they differ by up to 5.6e-9 (the pressure) over the
/// first 0.6 s, and after 1 s as two seeds do (docs/windows.md). The bound is 18 times the
/// difference seen, and far below what a difference in the physics gives (two seeds' power
/// and P80 differ by percents).
const TOLERANCE: f64 = 1e-7;

/// Built once for the tests of this file: the unpacked FMU, the two importers and a wine
/// prefix.
struct Setup {
    work: PathBuf,
    unpacked: PathBuf,
    linux_exe: PathBuf,
    windows_exe: PathBuf,
    wine: PathBuf,
}

fn wine() -> PathBuf {
    if let Some(w) = std::env::var_os("WINE") {
        return PathBuf::from(w);
    }
    let on_path = ["wine64", "wine"].iter().find_map(|name| {
        std::env::var_os("PATH").and_then(|p| {
            std::env::split_paths(&p)
                .map(|d| d.join(name))
                .find(|f| f.is_file())
        })
    });
    let debian = PathBuf::from("/usr/lib/wine/wine64");
    on_path
        .or(debian.is_file().then_some(debian))
        .expect("wine64 is missing: apt-get install wine64 (scripts/setup.sh installs it)")
}

/// `what` built by mingw-w64's gcc with `args` (a missing mingw is named by [`compile`]).
fn mingw(args: &[&std::ffi::OsStr], what: &str) {
    let mut cmd = Command::new("x86_64-w64-mingw32-gcc");
    cmd.args(args);
    compile(cmd, what);
}

fn setup() -> &'static Setup {
    static SETUP: OnceLock<Setup> = OnceLock::new();
    SETUP.get_or_init(|| {
        let fmu = fmu_path();
        let work = scratch("windows-dll");
        let unpacked = work.join("fmu");
        unpack(&fmu, &unpacked);
        let bin = unpacked.join("binaries/x86_64-windows");
        assert!(
            bin.join("ConeCrusher.dll").is_file(),
            "{} has no binaries/x86_64-windows/ConeCrusher.dll: run scripts/pack.sh",
            fmu.display()
        );
        let headers = fmi3_headers();
        let windows_exe = work.join("run_fmu.exe");
        mingw(
            &[
                "-O1".as_ref(),
                "-I".as_ref(),
                headers.as_os_str(),
                c_source("run_fmu.c").as_os_str(),
                "-o".as_ref(),
                windows_exe.as_os_str(),
            ],
            "the C importer for Windows",
        );
        mingw(
            &[
                "-shared".as_ref(),
                "-O1".as_ref(),
                c_source("process_prng_shim.c").as_os_str(),
                "-o".as_ref(),
                bin.join("bcryptprimitives.dll").as_os_str(),
                "-ladvapi32".as_ref(),
            ],
            "the ProcessPrng shim",
        );
        Setup {
            linux_exe: linux_c_importer(&work),
            windows_exe,
            wine: wine(),
            unpacked,
            work,
        }
    })
}

/// `Z:\...`: how a program under wine names the host's path `p`.
fn wine_path(p: &Path) -> String {
    format!("Z:{}", p.display()).replace('/', "\\")
}

/// The longest a single importer run under wine may take, s: a first run that makes the
/// prefix takes about 10 s and the lab steps a few more, so past this wine has hung (it
/// waits on a dialog or on another wine process) rather than run slowly.
const WINE_DEADLINE_S: u64 = 300;

/// Wine runs one at a time: the first run makes the prefix, and two first runs at once make
/// it twice over.
static WINE: Mutex<()> = Mutex::new(());

/// The Windows importer under wine, `steps` steps on `backend`, with the host environment
/// changed by `env`. Wine Mono and Gecko are left out of the prefix (`WINEDLLOVERRIDES`):
/// their installers ask on a dialog, which nobody answers here. A run past
/// [`WINE_DEADLINE_S`] is killed with the prefix's wine server and run once more, saying so;
/// a second hang fails the test, naming it.
fn under_wine(steps: usize, backend: &str, env: &[(&str, &str)]) -> Output {
    let _one_at_a_time = WINE.lock().unwrap_or_else(|e| e.into_inner());
    let what = format!("the Windows importer under wine ({backend}, {steps} steps)");
    wine_once(steps, backend, env)
        .or_else(|log| {
            eprintln!("{what} ran past {WINE_DEADLINE_S} s and was killed; once more\n{log}");
            wine_once(steps, backend, env)
        })
        .unwrap_or_else(|log| {
            panic!("{what} ran past {WINE_DEADLINE_S} s twice: wine hangs\n{log}")
        })
}

/// A pipe read into a buffer as it comes, so that a killed run's output so far can be taken
/// without waiting on the pipe's end.
fn collect(mut r: impl Read + Send + 'static) -> (JoinHandle<()>, Arc<Mutex<Vec<u8>>>) {
    let buf = Arc::new(Mutex::new(Vec::new()));
    let into = Arc::clone(&buf);
    let reader = std::thread::spawn(move || {
        let mut chunk = [0u8; 4096];
        while let Ok(n @ 1..) = r.read(&mut chunk) {
            into.lock()
                .unwrap_or_else(|e| e.into_inner())
                .extend_from_slice(&chunk[..n]);
        }
    });
    (reader, buf)
}

/// What [`collect`] has read so far.
fn taken(buf: &Mutex<Vec<u8>>) -> Vec<u8> {
    std::mem::take(&mut *buf.lock().unwrap_or_else(|e| e.into_inner()))
}

/// One run of the importer under wine: its output, or what it had written to stderr when it
/// was killed at the deadline.
fn wine_once(steps: usize, backend: &str, env: &[(&str, &str)]) -> Result<Output, String> {
    let s = setup();
    let prefix = s.work.join("prefix");
    let mut cmd = Command::new(&s.wine);
    cmd.arg(&s.windows_exe)
        .arg(wine_path(&s.unpacked))
        .arg(conecrusher::fmi::variables::INSTANTIATION_TOKEN)
        .arg(steps.to_string())
        .arg(backend)
        .env("WINEPREFIX", &prefix)
        .env("WINEDEBUG", "-all")
        .env("WINEDLLOVERRIDES", "mscoree,mshtml=")
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("wine starts");
    let (out_reader, out) = collect(child.stdout.take().expect("piped stdout"));
    let (err_reader, err) = collect(child.stderr.take().expect("piped stderr"));
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wine's status") {
            // A process wine started on the way (its debugger, after a crash) may hold the
            // pipes open past the importer's end: past a grace period the prefix's wine
            // server goes, and the pipes with it.
            let ended = Instant::now();
            while !(out_reader.is_finished() && err_reader.is_finished()) {
                if ended.elapsed() > Duration::from_secs(PIPE_GRACE_S) {
                    kill_wineserver(&s.wine, &prefix);
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = (out_reader.join(), err_reader.join());
            return Ok(Output {
                status,
                stdout: taken(&out),
                stderr: taken(&err),
            });
        }
        if start.elapsed() > Duration::from_secs(WINE_DEADLINE_S) {
            let _ = child.kill();
            let _ = child.wait();
            kill_wineserver(&s.wine, &prefix);
            return Err(String::from_utf8_lossy(&taken(&err)).into_owned());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// How long the importer's pipes may stay open after it ends, s.
const PIPE_GRACE_S: u64 = 30;

/// End the wine server of `prefix`, wherever this `wine` keeps it: its end ends whatever wine
/// started there, and closes their pipes.
fn kill_wineserver(wine: &Path, prefix: &Path) {
    for server in [
        wine.with_file_name("wineserver"),
        wine.with_file_name("wineserver64"),
        PathBuf::from("wineserver"),
    ] {
        let _ = Command::new(server)
            .arg("-k")
            .env("WINEPREFIX", prefix)
            .status();
    }
}

fn relative(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn the_windows_dll_under_wine_reads_what_the_linux_library_reads() {
    let s = setup();
    let linux = rows(
        &Command::new(&s.linux_exe)
            .arg(&s.unpacked)
            .arg(conecrusher::fmi::variables::INSTANTIATION_TOKEN)
            .arg(STEPS.to_string())
            .arg("cpu")
            .output()
            .expect("the Linux importer runs"),
        "the Linux importer",
    );
    let run = under_wine(STEPS, "cpu", &[]);
    // The library pins itself: its pools' threads run its code after the importer's
    // FreeLibrary (src/fmi/exports/resident.rs), and unmapped under them they fault.
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(
        log.contains("library loaded after FreeLibrary: yes"),
        "the DLL was unloaded under its threads:\n{log}"
    );
    let windows = rows(&run, "the Windows importer under wine");
    assert_eq!(linux.len(), STEPS);
    assert_eq!(windows.len(), STEPS);
    // Product has left the chamber by the end: the comparison covers the discharge too.
    assert!(linux[STEPS - 1][3] > 0.0, "no throughput by 0.4 s");
    let names = ["time", "power", "pressure", "throughput", "p80", "holdup"];
    for (l, w) in linux.iter().zip(&windows) {
        assert_eq!(l.len(), w.len());
        for (i, (a, b)) in l.iter().zip(w).enumerate() {
            assert!(a.is_finite() && b.is_finite());
            let name = names
                .get(i)
                .map_or(format!("psd[{}]", i - 6), |n| n.to_string());
            assert!(
                relative(*a, *b) <= TOLERANCE,
                "at t = {} s, {name} is {a} on Linux and {b} on Windows",
                l[0]
            );
        }
    }
}

#[test]
fn without_an_adapter_the_gpu_backend_falls_back_to_the_cpu_under_wine() {
    // No Vulkan driver for wine to hand on (the loader reads these), so neither wgpu's
    // Vulkan backend nor its DX12 one (wine's d3d12 runs on Vulkan) finds an adapter.
    let hide = [
        ("VK_ICD_FILENAMES", "/nonexistent/icd.json"),
        ("VK_DRIVER_FILES", "/nonexistent/icd.json"),
    ];
    let steps = 3;
    let gpu = under_wine(steps, "gpu", &hide);
    let log = String::from_utf8_lossy(&gpu.stderr).to_string();
    let fallback = rows(&gpu, "the Windows importer on backend gpu");
    assert!(
        log.contains("backend gpu:") && log.contains("running on the CPU"),
        "the fallback's reason is not in the log:\n{log}"
    );
    // The fallback runs the CPU engine: the same run as asking for the CPU.
    let cpu = rows(
        &under_wine(steps, "cpu", &hide),
        "the Windows importer on cpu",
    );
    assert_eq!(fallback, cpu);
}
