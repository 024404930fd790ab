//! The fidelity sweep's chart (PNG): speed against accuracy. Each machine response of each run
//! of `conecrusher sweep` is drawn as its relative difference from a reference run (the
//! sweep's finest, or one the user names) with an error bar of one standard error of the
//! difference (both runs' errors), against the run's cost ([`Cost`]: wall seconds or
//! cell-steps per simulated second) on a log axis. Points are labelled with their cells per rock, one colour per softened-rock
//! factor and time-step safety; the Pareto front (no run cheaper and closer) is ringed. The last panel is the
//! largest of the five differences, with its front joined: the presets are read off it.

use super::accuracy::{pareto, relative, Cost, Difference, RESPONSES};
use super::chart::{err, font, log_axis, tick};
use super::report::Summary;
use crate::surrogate::summary::SURROGATE;
use plotters::prelude::*;
use std::path::Path;

const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, BLACK, CYAN];

/// The runs grouped by softened-rock factor, time-step safety and resolution (whole rocks,
/// refinement), in the order first met,
/// each with its legend (the safety named only where the runs differ in it).
fn groups(rows: &[Summary]) -> Vec<(String, Vec<usize>)> {
    let one_safety = rows
        .iter()
        .all(|r| r.time_step_safety == rows[0].time_step_safety);
    let mut g: Vec<((f64, f64, String), Vec<usize>)> = Vec::new();
    let mut surrogate = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        if r.law == SURROGATE {
            surrogate.push(i);
            continue;
        }
        let key = (r.material_scale, r.time_step_safety, r.resolution_words());
        match g.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(i),
            None => g.push((key, vec![i])),
        }
    }
    let mut named: Vec<(String, Vec<usize>)> = g
        .into_iter()
        .map(|((s, f, res), v)| {
            let name = if one_safety {
                format!("s = {s}{res}")
            } else {
                format!("s = {s}, safety {f}{res}")
            };
            (name, v)
        })
        .collect();
    if !surrogate.is_empty() {
        named.push(("reduced-order crusher (S)".into(), surrogate));
    }
    named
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

/// One run's point of a panel: cost, difference in per cent, its error in per cent.
#[derive(Clone, Copy)]
struct Point {
    cost: f64,
    y: f64,
    se: Option<f64>,
}

/// One panel: `points[i]` is run `i`'s (none where it has no difference); the Pareto front
/// of cost against |y| is ringed, and joined when `join_front`.
fn panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    rows: &[Summary],
    points: &[Option<Point>],
    join_front: bool,
) -> Result<(), String> {
    let have: Vec<Point> = points.iter().flatten().copied().collect();
    let (x0, x1) = log_range(have.iter().map(|p| p.cost));
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for p in &have {
        let e = p.se.unwrap_or(0.0);
        lo = lo.min(p.y - e);
        hi = hi.max(p.y + e);
    }
    let pad = 0.15 * (hi - lo).max(1e-9);
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(log_axis(x0, x1), (lo - pad)..(hi + pad))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(x_desc)
        .x_label_formatter(&|x| tick(*x))
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    c.draw_series(LineSeries::new(
        vec![(x0, 0.0), (x1, 0.0)],
        BLACK.mix(0.4).stroke_width(1),
    ))
    .map_err(err)?;
    for (k, (s, members)) in groups(rows).iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let mut pts: Vec<(f64, f64)> = members
            .iter()
            .filter_map(|&i| points[i].map(|p| (p.cost, p.y)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(s.clone())
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 20, py)], colour.stroke_width(2))
            });
        c.draw_series(members.iter().filter_map(|&i| {
            let p = points[i]?;
            let e = p.se?;
            Some(ErrorBar::new_vertical(
                p.cost,
                p.y - e,
                p.y,
                p.y + e,
                colour.stroke_width(1),
                8,
            ))
        }))
        .map_err(err)?;
        c.draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled())))
            .map_err(err)?;
        c.draw_series(members.iter().filter_map(|&i| {
            let p = points[i]?;
            Some(Text::new(
                if rows[i].law == SURROGATE {
                    " S".to_string()
                } else {
                    format!(" {}", rows[i].cells_per_rock)
                },
                (p.cost, p.y),
                ("sans-serif", 15).into_font().color(&colour),
            ))
        }))
        .map_err(err)?;
    }
    let cost_error: Vec<(f64, f64)> = points
        .iter()
        .map(|p| p.map_or((f64::NAN, f64::NAN), |p| (p.cost, p.y.abs())))
        .collect();
    let mut front: Vec<(f64, f64)> = pareto(&cost_error)
        .iter()
        .zip(points)
        .filter_map(|(on, p)| p.filter(|_| *on).map(|p| (p.cost, p.y)))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    if join_front {
        c.draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(1)))
            .map_err(err)?;
    }
    c.draw_series(
        front
            .iter()
            .map(|p| Circle::new(*p, 9, BLACK.stroke_width(2))),
    )
    .map_err(err)?
    .label("Pareto front")
    .legend(|(px, py)| Circle::new((px + 10, py), 6, BLACK.stroke_width(2)));
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// The differences of every run from `reference` for one response: per cent and its error.
/// The reference, when it is one of the runs, differs from itself by exactly 0: no bar.
fn differences(rows: &[Summary], reference: &Summary, k: usize, cost: Cost) -> Vec<Option<Point>> {
    let f = RESPONSES[k].2;
    rows.iter()
        .map(|r| {
            let c = cost.of(r);
            if !(c.is_finite() && c > 0.0) {
                return None;
            }
            relative(f(r), f(reference)).map(|Difference { rel, se }| Point {
                cost: c,
                y: 100.0 * rel,
                se: se
                    .filter(|_| !std::ptr::eq(r, reference))
                    .map(|e| 100.0 * e),
            })
        })
        .collect()
}

/// Write the sweep's chart of `rows` (one summary per run) to `path`, each response relative
/// to `reference`, described in the title as `reference_name`, against `cost`. A run without
/// that cost (the reduced-order crusher's work) is left off.
pub fn write_sweep_chart(
    rows: &[Summary],
    reference: &Summary,
    reference_name: &str,
    cost: Cost,
    path: &Path,
) -> Result<(), String> {
    if rows.is_empty() {
        return Err("no runs to chart".into());
    }
    font()?;
    let root = BitMapBackend::new(path, (1500, 940)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            &format!(
                "difference from {reference_name}; bars: one standard error of the difference"
            ),
            ("sans-serif", 22),
        )
        .map_err(err)?;
    let panels = root.split_evenly((2, 3));
    let all: Vec<Vec<Option<Point>>> = (0..RESPONSES.len())
        .map(|k| differences(rows, reference, k, cost))
        .collect();
    for (k, (name, _, _)) in RESPONSES.iter().enumerate() {
        panel(
            &panels[k],
            name,
            cost.axis(),
            "% from the reference",
            rows,
            &all[k],
            false,
        )?;
    }
    // The largest of the five, without error bars: the accuracy a preset promises.
    let worst: Vec<Option<Point>> = (0..rows.len())
        .map(|i| {
            let ys: Vec<f64> = all.iter().filter_map(|d| d[i].map(|p| p.y.abs())).collect();
            (!ys.is_empty()).then(|| Point {
                cost: cost.of(&rows[i]),
                y: ys.iter().copied().fold(0.0, f64::max),
                se: None,
            })
        })
        .collect();
    panel(
        &panels[5],
        "largest difference of the five",
        cost.axis(),
        "|% from the reference|",
        rows,
        &worst,
        true,
    )?;
    root.present().map_err(err)?;
    Ok(())
}
