//! The run's chart (PNG): the product PSD and the per-revolution power, pressure, throughput,
//! P80 and hold-up. Text needs a TrueType font; the first of a few common system fonts is read
//! at run time (Debian: fonts-dejavu-core), and without one no chart is written and the caller
//! is told why.

use super::sim::Crusher;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Register a system font under "sans-serif" once per process.
pub(super) fn font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        for p in FONTS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("cannot use the font {p}"));
            }
        }
        Err(format!(
            "no TrueType font found (looked for {}; install fonts-dejavu-core)",
            FONTS.join(", ")
        ))
    })
    .clone()
}

/// A plotters error as the chart's error text.
pub(super) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("chart: {e:?}")
}

/// One time-series panel.
fn series(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    unit: &str,
    pts: &[(f64, f64)],
    colour: &RGBColor,
) -> Result<(), String> {
    let t1 = pts.iter().map(|p| p.0).fold(0.0, f64::max).max(1e-3);
    let hi = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let lo = pts.iter().map(|p| p.1).fold(0.0, f64::min);
    let pad = 0.1 * (hi - lo).max(1e-12);
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t1, (lo - pad)..(hi + pad))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc("time (s)")
        .y_desc(unit)
        .draw()
        .map_err(err)?;
    c.draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
        .map_err(err)?;
    c.draw_series(pts.iter().map(|p| Circle::new(*p, 3, colour.filled())))
        .map_err(err)?;
    Ok(())
}

/// Write the chart of `c` to `path`.
pub fn write_chart(c: &Crusher, path: &Path) -> Result<(), String> {
    font()?;
    let root = BitMapBackend::new(path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 3));
    let revs = &c.sensors.revolutions;
    let at = |f: &dyn Fn(&super::sensors::Revolution) -> f64| -> Vec<(f64, f64)> {
        revs.iter().map(|r| (r.t_end, f(r))).collect()
    };
    // PSD of the summary's window, on a log sieve axis.
    let s = c.summary(0.0);
    let sieves: Vec<f64> = s.psd.sieves_mm.clone();
    let (smin, smax) = (
        sieves.first().copied().unwrap_or(1.0).max(1e-3),
        sieves.last().copied().unwrap_or(10.0).max(1e-3) * 1.05,
    );
    let mut psd = ChartBuilder::on(&panels[0])
        .caption(
            format!("product PSD (P80 {:.2} mm)", s.p80_mm),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d((smin..smax).log_scale(), 0.0..100.0)
        .map_err(err)?;
    psd.configure_mesh()
        .x_desc("sieve size (mm)")
        .y_desc("cumulative passing (%)")
        .draw()
        .map_err(err)?;
    let pts: Vec<(f64, f64)> = sieves
        .iter()
        .zip(&s.psd.passing)
        .map(|(x, p)| (*x, 100.0 * p))
        .collect();
    psd.draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(2)))
        .map_err(err)?;
    psd.draw_series(pts.iter().map(|p| Circle::new(*p, 3, BLUE.filled())))
        .map_err(err)?;
    series(
        &panels[1],
        "power draw",
        "kW",
        &at(&|r| r.power_w / 1e3),
        &RED,
    )?;
    series(
        &panels[2],
        "hydrostatic pressure",
        "MPa",
        &at(&|r| r.pressure_pa / 1e6),
        &BLACK,
    )?;
    series(
        &panels[3],
        "throughput",
        "t/h",
        &at(&|r| r.throughput_kg_s * 3.6),
        &GREEN,
    )?;
    series(
        &panels[4],
        "P80 per revolution",
        "mm",
        &at(&|r| r.p80_m.map_or(0.0, |p| p * 1e3)),
        &MAGENTA,
    )?;
    series(&panels[5], "hold-up", "kg", &at(&|r| r.holdup_kg), &CYAN)?;
    root.present().map_err(err)?;
    Ok(())
}
