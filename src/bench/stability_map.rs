//! The stability atlas as a map (PNG): the time-step matrix as a grid of bond law and cells
//! (rows) against the time-step safety (columns), each square coloured by how the run ended
//! and marked with its energy error, the fitted order beside each row; the other cases listed
//! below it, coloured the same way.

use super::stability::{Atlas, Case, Outcome, GUARD};
use crate::crusher::chart::{err, font};
use plotters::prelude::*;
use std::path::Path;

/// The colour of an outcome.
fn colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Finished => RGBColor(120, 200, 120),
        Outcome::Stopped => RGBColor(250, 190, 90),
        Outcome::Wrong => RGBColor(230, 90, 90),
        Outcome::Panicked => RGBColor(60, 60, 60),
    }
}

/// The short text in a square: the energy error, or what stopped it.
fn mark(c: &Case) -> String {
    match (c.outcome, c.energy_error_rel) {
        (Outcome::Stopped, _)
            if c.message
                .as_deref()
                .is_some_and(|m| m.contains("exceeds the estimated critical")) =>
        {
            "refused".into()
        }
        (Outcome::Stopped, _) => "stopped".into(),
        (Outcome::Panicked, _) => "PANIC".into(),
        (_, Some(e)) => format!("{:.2} %", 100.0 * e),
        (_, None) => "-".into(),
    }
}

/// Write the map of `atlas` to `path`.
pub fn write_atlas_map(atlas: &Atlas, path: &Path) -> Result<(), String> {
    font()?;
    let in_grid = |c: &&Case| c.group == "time step" || c.group == GUARD;
    let grid: Vec<&Case> = atlas.cases.iter().filter(in_grid).collect();
    let others: Vec<&Case> = atlas.cases.iter().filter(|c| !in_grid(c)).collect();
    // Columns: each safety as a user runs it, then the guard's cases past the refusal.
    let mut columns: Vec<(f64, bool)> = Vec::new();
    let mut rows: Vec<(String, usize)> = Vec::new();
    for c in &grid {
        let key = (c.safety, c.group == GUARD);
        if !columns.contains(&key) {
            columns.push(key);
        }
        if !rows.iter().any(|r| r.0 == c.law && r.1 == c.cells) {
            rows.push((c.law.clone(), c.cells));
        }
    }
    let (left, top, w, h, line) = (230i32, 80i32, 110i32, 30i32, 24i32);
    columns.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.total_cmp(&b.0)));
    let width = (left + w * columns.len() as i32 + 160).max(1100);
    let height = top + h * (rows.len() as i32 + 1) + 60 + line * (others.len() as i32 + 2);
    let root = BitMapBackend::new(path, (width as u32, height as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let text = |s: &str, x: i32, y: i32, size: i32| {
        root.draw(&Text::new(
            s.to_string(),
            (x, y),
            ("sans-serif", size).into_font(),
        ))
        .map_err(err)
    };
    text(
        &format!(
            "stability atlas: finished (green, energy error ≤ {:.0} %), stopped by a check \
             (orange), wrong (red), panicked (black)",
            100.0 * atlas.energy_bound
        ),
        10,
        10,
        20,
    )?;
    text(
        "time-step matrix: impacts at the stated speed, energy error |in − out| / in; p: fitted order in dt; \
         guard only: a safety above 1 run past its refusal",
        10,
        40,
        16,
    )?;
    for (k, (s, guard)) in columns.iter().enumerate() {
        let x = left + w * k as i32 + 10;
        text(
            &format!("safety {s}"),
            x,
            top - if *guard { 18 } else { 0 },
            16,
        )?;
        if *guard {
            text("guard only", x, top, 14)?;
        }
    }
    for (r, (law, cells)) in rows.iter().enumerate() {
        let y = top + h * (r as i32 + 1);
        text(&format!("{law}, {cells} cells"), 10, y + 7, 15)?;
        for (k, (s, guard)) in columns.iter().enumerate() {
            let Some(c) = grid.iter().find(|c| {
                &c.law == law && c.cells == *cells && c.safety == *s && (c.group == GUARD) == *guard
            }) else {
                continue;
            };
            let x = left + w * k as i32;
            root.draw(&Rectangle::new(
                [(x, y), (x + w - 4, y + h - 4)],
                colour(c.outcome).filled(),
            ))
            .map_err(err)?;
            text(&mark(c), x + 8, y + 6, 14)?;
        }
        let order = atlas
            .orders
            .iter()
            .find(|o| &o.law == law && o.cells == *cells)
            .and_then(|o| o.order)
            .map_or("p: -".to_string(), |p| format!("p = {p:.2}"));
        text(&order, left + w * columns.len() as i32 + 10, y + 7, 15)?;
    }
    let mut y = top + h * (rows.len() as i32 + 1) + 30;
    text("the other cases", 10, y, 18)?;
    for c in others {
        y += line;
        root.draw(&Rectangle::new(
            [(10, y), (28, y + 18)],
            colour(c.outcome).filled(),
        ))
        .map_err(err)?;
        let detail = match (&c.message, c.energy_error_rel) {
            (Some(m), _) => m.chars().take(110).collect::<String>(),
            (None, Some(e)) => format!("energy error {:.2} %", 100.0 * e),
            (None, None) => format!("mass balance error {:.1e} kg", c.mass_error_kg),
        };
        let coarse = if c.coarse_nodes > 0 {
            format!(" [{} nodes failed as brittle: too coarse]", c.coarse_nodes)
        } else {
            String::new()
        };
        text(
            &format!("{}: {}: {detail}{coarse}", c.group, c.name),
            36,
            y + 2,
            14,
        )?;
    }
    root.present().map_err(err)?;
    Ok(())
}
