//! The run's chart (PNG): the product PSD and the per-revolution power, pressure, throughput,
//! P80 and hold-up. Text needs a TrueType font; the first of a few common system fonts is read
//! at run time (Debian: fonts-dejavu-core), and without one no chart is written and the caller
//! is told why.

use super::report::Window;
use super::sim::Crusher;
use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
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
pub(crate) fn font() -> Result<(), String> {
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
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("chart: {e:?}")
}

/// A log axis over `lo..hi` labelled at 1, 2 and 5 of each decade (at the decades alone over
/// more than three, where the labels would run into each other), with light grid lines at
/// every integer multiple (plotters' own log axis labels only the decades, which a narrow
/// range seldom spans).
pub(super) fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    let wide = (hi / lo).log10() > 3.0;
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in 1..10 {
            let v = decade * m as f64;
            if v >= lo && v <= hi {
                light.push(v);
                if m == 1 || (!wide && matches!(m, 2 | 5)) {
                    bold.push(v);
                }
            }
        }
        decade *= 10.0;
    }
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// A log axis's label for `x` (one of its 1, 2, 5 points): plain from 0.01 to 10,000
/// (`0.05`, `200`), in exponent form beyond (`2e7`), so that no label runs to nine digits.
pub(super) fn tick(x: f64) -> String {
    if x != 0.0 && !(0.01..1e5).contains(&x.abs()) {
        let e = x.abs().log10().floor();
        let m = x / 10f64.powf(e);
        return format!("{}e{}", (m * 10.0).round() / 10.0, e);
    }
    format!("{}", (x * 1e6).round() / 1e6)
}

/// One time-series panel over 0..`t1` s.
fn series(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    (title, unit): (&str, &str),
    t1: f64,
    pts: &[(f64, f64)],
    colour: &RGBColor,
) -> Result<(), String> {
    let hi = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let lo = pts.iter().map(|p| p.1).fold(0.0, f64::min);
    let pad = 0.1 * (hi - lo).max(1e-12);
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t1.max(1e-3), (lo - pad)..(hi + pad))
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

/// Write the chart of `c` to `path`, its PSD that of the product of the summary's `window`.
pub fn write_chart(c: &Crusher, window: Window, path: &Path) -> Result<(), String> {
    font()?;
    let root = BitMapBackend::new(path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 3));
    let revs = &c.sensors.revolutions;
    // Every time panel spans the whole run, whatever points it has.
    let t1 = revs.last().map_or(0.0, |r| r.t_end);
    let at = |f: &dyn Fn(&super::sensors::Revolution) -> f64| -> Vec<(f64, f64)> {
        revs.iter().map(|r| (r.t_end, f(r))).collect()
    };
    // PSD of the summary's window, on a log sieve axis.
    let s = c.summary_over(0.0, window);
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
        .build_cartesian_2d(log_axis(smin, smax), 0.0..100.0)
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
        ("power at the mantle", "kW"),
        t1,
        &at(&|r| r.power_w / 1e3),
        &RED,
    )?;
    series(
        &panels[2],
        ("hydrostatic pressure", "MPa"),
        t1,
        &at(&|r| r.pressure_pa / 1e6),
        &BLACK,
    )?;
    series(
        &panels[3],
        ("throughput", "t/h"),
        t1,
        &at(&|r| r.throughput_kg_s * 3.6),
        &GREEN,
    )?;
    // P80 only where a revolution had product (it has none to take a P80 of otherwise).
    let p80: Vec<(f64, f64)> = revs
        .iter()
        .filter_map(|r| r.p80_m.map(|p| (r.t_end, p * 1e3)))
        .collect();
    series(
        &panels[4],
        ("P80 per revolution (with product)", "mm"),
        t1,
        &p80,
        &MAGENTA,
    )?;
    series(
        &panels[5],
        ("hold-up", "kg"),
        t1,
        &at(&|r| r.holdup_kg),
        &CYAN,
    )?;
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::coord::ranged1d::{BoldPoints, LightPoints};

    /// The labels fall at 1, 2 and 5 of each decade inside the range, and the light grid
    /// at every integer multiple.
    #[test]
    fn a_log_axis_is_labelled_at_one_two_and_five_of_each_decade() {
        let a = log_axis(14.0, 260.0);
        assert_eq!(
            a.key_points(BoldPoints(100)),
            vec![20.0, 50.0, 100.0, 200.0]
        );
        let light = a.key_points(LightPoints::new(100, 100));
        assert_eq!(light.first(), Some(&20.0));
        assert_eq!(light.last(), Some(&200.0));
        assert_eq!(light.len(), 8 + 2);
        assert_eq!(log_axis(3.0, 9.0).key_points(BoldPoints(100)), vec![5.0]);
    }

    #[test]
    fn a_label_is_plain_or_in_exponent_form_never_nine_digits() {
        assert_eq!(tick(200.0), "200");
        assert_eq!(tick(0.05), "0.05");
        assert_eq!(tick(5000.0), "5000");
        assert_eq!(tick(2e7), "2e7");
        assert_eq!(tick(5e7), "5e7");
        assert_eq!(tick(1e8), "1e8");
        assert_eq!(tick(0.002), "2e-3");
    }
}
