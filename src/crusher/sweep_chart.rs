//! The fidelity sweep's chart (PNG): each machine response against what it cost, one point per
//! run of `conecrusher sweep`, labelled with its cells per rock, one colour per softened-rock
//! factor. Cost is wall seconds per simulated second on a log axis; the last panel is that
//! cost against the cells per rock, both on log axes.

use super::chart::{err, font, log_axis};
use super::report::Summary;
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, BLACK, CYAN];

/// A response of a run, in the unit its panel shows.
type Response = fn(&Summary) -> f64;

/// The runs grouped by softened-rock factor, in the order first met.
fn groups(rows: &[Summary]) -> Vec<(f64, Vec<&Summary>)> {
    let mut g: Vec<(f64, Vec<&Summary>)> = Vec::new();
    for r in rows {
        match g.iter_mut().find(|(s, _)| *s == r.material_scale) {
            Some((_, v)) => v.push(r),
            None => g.push((r.material_scale, vec![r])),
        }
    }
    g
}

/// A log range around positive values (a decade each way for a single one).
fn log_range(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = xs
        .filter(|x| *x > 0.0 && x.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    if hi <= lo * 1.01 {
        (lo / 3.0, hi * 3.0)
    } else {
        (lo / 1.3, hi * 1.3)
    }
}

/// Draw the axes (described `x_desc`, `y_desc`) and each group's points of `y` against `x`
/// on `c`: a line per group, each point labelled with its cells per rock.
fn draw_groups<'a, Y>(
    c: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<WithKeyPoints<LogCoord<f64>>, Y>>,
    (x_desc, y_desc): (&str, &str),
    rows: &[Summary],
    x: &dyn Fn(&Summary) -> f64,
    y: &dyn Fn(&Summary) -> f64,
) -> Result<(), String>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    for (k, (s, runs)) in groups(rows).iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let mut pts: Vec<(f64, f64)> = runs.iter().map(|r| (x(r), y(r))).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(format!("s = {s}"))
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], colour.stroke_width(2))
            });
        c.draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled())))
            .map_err(err)?;
        c.draw_series(runs.iter().map(|r| {
            Text::new(
                format!(" {}", r.cells_per_rock),
                (x(r), y(r)),
                ("sans-serif", 15).into_font().color(&colour),
            )
        }))
        .map_err(err)?;
    }
    // Upper middle: the points sit near the ends of the padded cost axis.
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// One panel: `y` of every run against `x` (log), `y` on a log axis when `log_y`.
#[allow(clippy::too_many_arguments)]
fn panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    rows: &[Summary],
    x: &dyn Fn(&Summary) -> f64,
    y: &dyn Fn(&Summary) -> f64,
    log_y: bool,
) -> Result<(), String> {
    let (x0, x1) = log_range(rows.iter().map(x));
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70);
    if log_y {
        let (y0, y1) = log_range(rows.iter().map(y));
        let mut c = builder
            .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))
            .map_err(err)?;
        draw_groups(&mut c, (x_desc, y_desc), rows, x, y)
    } else {
        let ys: Vec<f64> = rows.iter().map(y).filter(|v| v.is_finite()).collect();
        let hi = ys.iter().copied().fold(0.0, f64::max);
        let lo = ys.iter().copied().fold(0.0, f64::min);
        let pad = 0.15 * (hi - lo).max(1e-12);
        let mut c = builder
            .build_cartesian_2d(log_axis(x0, x1), (lo - pad)..(hi + pad))
            .map_err(err)?;
        draw_groups(&mut c, (x_desc, y_desc), rows, x, y)
    }
}

/// Write the sweep's chart of `rows` (one summary per run) to `path`.
pub fn write_sweep_chart(rows: &[Summary], path: &Path) -> Result<(), String> {
    if rows.is_empty() {
        return Err("no runs to chart".into());
    }
    font()?;
    let root = BitMapBackend::new(path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((2, 3));
    let cost = |r: &Summary| r.wall_s / r.sim_s.max(1e-12);
    let cost_desc = "wall s per simulated s";
    let responses: [(&str, &str, Response); 5] = [
        ("power draw", "kW", |r| r.power_kw),
        ("hydrostatic pressure", "MPa", |r| r.pressure_mpa),
        ("crushing force", "kN", |r| r.crushing_force_kn),
        ("throughput", "t/h", |r| r.throughput_tph),
        ("P80", "mm", |r| r.p80_mm),
    ];
    for (k, (title, unit, f)) in responses.iter().enumerate() {
        panel(&panels[k], title, cost_desc, unit, rows, &cost, f, false)?;
    }
    panel(
        &panels[5],
        "cost against cells per rock",
        "cells per rock",
        cost_desc,
        rows,
        &|r| r.cells_per_rock as f64,
        &cost,
        true,
    )?;
    root.present().map_err(err)?;
    Ok(())
}
