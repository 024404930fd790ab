//! `conecrusher surrogate CALIBRATION.json [flags]`: the reduced-order crusher of a
//! calibration run from empty at one operating point, printing its responses at the end and
//! what it cost (its real-time factor). Inputs in engineering units, as at the FMU.

use super::run_cmd::shared::{CSS, FEED, JSON, SPEED, TIME};
use super::{emit, flag, positive, Command};
use conecrusher::surrogate::calibration::Calibration;
use conecrusher::surrogate::Inputs;
use serde::Serialize;
use std::time::Instant;

/// `surrogate`'s flags.
pub const SURROGATE: Command = Command {
    name: "surrogate",
    args: "CALIBRATION.json",
    flags: &[CSS, SPEED, FEED, TIME, flag("step", "S"), JSON],
};

/// What the run printed (engineering units).
#[derive(Serialize)]
struct Report {
    css_mm: f64,
    speed_rpm: f64,
    feed_tph: f64,
    sim_s: f64,
    step_s: f64,
    steps: u64,
    wall_s: f64,
    /// Simulated seconds per wall second.
    real_time_factor: f64,
    mantle_power_kw: f64,
    pressure_mpa: f64,
    crushing_force_kn: f64,
    throughput_tph: f64,
    p80_mm: f64,
    holdup_kg: f64,
    product_kg: f64,
    fed_kg: f64,
    mass_balance_error_kg: f64,
    sieves_mm: Vec<f64>,
    passing: Vec<f64>,
    /// Inputs outside the calibrated ranges, named with the range.
    outside_calibration: Vec<String>,
}

/// The calibration file named first in `args` (a command `name` needs one), read and checked,
/// and the flags after it.
pub fn calibration_arg<'a>(
    name: &str,
    args: &'a [String],
) -> Result<(Calibration, &'a [String]), String> {
    let (path, rest) = match args.first() {
        Some(p) if !p.starts_with("--") => (p, &args[1..]),
        _ => return Err(format!("{name} needs a calibration file")),
    };
    Ok((Calibration::read(std::path::Path::new(path))?, rest))
}

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (cal, rest) = calibration_arg("surrogate", args)?;
    let f = SURROGATE.parse(rest)?;
    let m = &cal.model;
    let r = &m.reference;
    let css_mm = positive("css", f.get::<f64>("css")?.unwrap_or(r.css_m * 1e3))?;
    let speed_rpm = f.get::<f64>("speed")?.unwrap_or(r.speed_rpm);
    if !(speed_rpm.is_finite() && speed_rpm >= 0.0) {
        return Err(format!("--speed must be ≥ 0 rpm, got {speed_rpm}"));
    }
    let feed_tph = f
        .get::<f64>("feed")?
        .unwrap_or(0.5 * (m.ranges.feed_kg_s.min + m.ranges.feed_kg_s.max) * 3.6);
    if !(feed_tph.is_finite() && feed_tph >= 0.0) {
        return Err(format!("--feed must be ≥ 0 t/h, got {feed_tph}"));
    }
    let time = positive("time", f.get::<f64>("time")?.unwrap_or(3600.0))?;
    let step = positive("step", f.get::<f64>("step")?.unwrap_or(1.0))?;
    let inputs = Inputs {
        css_m: css_mm * 1e-3,
        speed_rpm,
        feed_kg_s: feed_tph / 3.6,
        feed_passing: cal.feed_passing.clone(),
    };
    let outside: Vec<String> = m
        .ranges
        .check(&inputs)
        .iter()
        .filter(|c| c.outside)
        .map(|c| {
            format!(
                "{} {} {u} is outside the calibrated {} to {} {u}",
                c.name,
                c.value,
                c.min,
                c.max,
                u = c.unit
            )
        })
        .collect();
    for w in &outside {
        eprintln!("warning: {w}: the surrogate extrapolates");
    }
    let mut s = cal.surrogate()?;
    let clock = Instant::now();
    let steps = s.run(&inputs, time, step)?;
    let wall_s = clock.elapsed().as_secs_f64();
    let st = &s.state;
    let o = &st.outputs;
    let report = Report {
        css_mm,
        speed_rpm,
        feed_tph,
        sim_s: st.time_s,
        step_s: step,
        steps,
        wall_s,
        real_time_factor: st.time_s / wall_s.max(1e-12),
        mantle_power_kw: o.mantle_power_w * 1e-3,
        pressure_mpa: o.pressure_pa * 1e-6,
        crushing_force_kn: o.crushing_force_n * 1e-3,
        throughput_tph: o.throughput_kg_s * 3.6,
        p80_mm: o.p80_m * 1e3,
        holdup_kg: o.holdup_kg,
        product_kg: st.product_kg,
        fed_kg: st.fed_kg,
        mass_balance_error_kg: st.mass_balance_error_kg(),
        sieves_mm: cal.sieves_mm.clone(),
        passing: o.psd.clone(),
        outside_calibration: outside,
    };
    emit(f.has("json"), &report, || {
        say!(
            "surrogate of '{}' at CSS {css_mm} mm, {speed_rpm} rpm, {feed_tph} t/h, {} s in \
             steps of {step} s",
            cal.provenance.scene,
            report.sim_s
        );
        say!(
            "power {:.4} kW, pressure {:.4} MPa, crushing force {:.4} kN, throughput {:.4} t/h, \
             P80 {:.2} mm, hold-up {:.4} kg",
            report.mantle_power_kw,
            report.pressure_mpa,
            report.crushing_force_kn,
            report.throughput_tph,
            report.p80_mm,
            report.holdup_kg
        );
        say!(
            "{} steps in {:.3e} wall s: {:.3e} simulated s per wall s; mass balance error \
             {:.1e} kg",
            steps,
            wall_s,
            report.real_time_factor,
            report.mass_balance_error_kg
        );
    })
}
