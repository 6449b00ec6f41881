//! The plots read from a run folder as lines: u(x) and ρ(x) at the plot times (Figs 4, 6),
//! P·J per particle (Fig 10), the Kelvin circulation (Fig 13) and the energy error.

use std::path::Path;

use super::canvas::save;
use super::lines::{color, Line, Mark, Panel, Stack};
use super::snapshot;
use super::ticks::number;
use crate::csv::Csv;
use crate::error::{CliError, CliResult};
use crate::scene::Resolved;

/// Figure width and panel height of the line charts (points).
const WIDTH: u32 = 640;
const HEIGHT: u32 = 400;

fn one(panel: Panel) -> Stack {
    Stack { panels: vec![panel], width: WIDTH, panel_h: HEIGHT }
}

/// 1D snapshots `(prefix, title, y label)` at the plot times, one line each; exact
/// solutions, where the model has them, dashed in the same colour.
pub fn profiles(
    dir: &Path,
    res: &Resolved,
    path: &Path,
    (prefix, title, ylabel): (&str, &str, &str),
) -> CliResult<()> {
    let n = res.scene.domain.cells[0] as usize;
    let h = res.scene.domain.length[0] / n as f64;
    let mut lines = Vec::new();
    let mut refs = Vec::new();
    for (k, s) in res.plot_steps(false).into_iter().enumerate() {
        let u = snapshot(dir, prefix, s, Some(n))?;
        let xs: Vec<f64> = (0..=n).map(|k| k as f64 * h).collect();
        let points: Vec<[f64; 1]> = xs.iter().map(|&x| [x]).collect();
        let mut ys = u.data.clone();
        ys.push(u.data.first().copied().unwrap_or(f64::NAN));
        let t = s as f64 * res.scene.time.dt;
        let tl = number(t, 4);
        if let Some(r) = (t > 0.0)
            .then(|| crate::model::ModelFor::<1>::reference(res.model.as_ref(), prefix, res, t, &points))
            .flatten()
        {
            refs.push(Line::new(format!("exact, t = {tl}"), xs.clone(), r, color(k)).mark(Mark::Dashed));
        }
        lines.push(Line::new(format!("t = {tl}"), xs, ys, color(k)));
    }
    lines.extend(refs);
    save(path, &one(Panel::new(title, "x", ylabel, lines)))?;
    Ok(())
}

/// (P·J)_c − (P·J)_c(0) against t per sampled particle, one panel per component.
pub fn pj(dir: &Path, path: &Path) -> CliResult<()> {
    let t = Csv::read(&dir.join("pj.csv"))?;
    let ts = t.col("t").unwrap_or_default();
    let mut comps: [Vec<Line>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (k, h) in t.header.iter().enumerate().skip(2) {
        let Some((particle, c)) = h.strip_prefix("pj_").and_then(|r| r.rsplit_once('_')) else {
            continue;
        };
        let Ok(c) = c.parse::<usize>() else { continue };
        if c > 2 {
            continue;
        }
        let ys: Vec<f64> = t.rows.iter().map(|r| r[k]).collect();
        let y0 = ys.first().copied().unwrap_or(0.0);
        let i = comps[c].len();
        let dev = ys.iter().map(|y| y - y0).collect();
        comps[c].push(Line::new(format!("particle {particle}"), ts.clone(), dev, color(i)));
    }
    // One panel per component the log has (1D: one, 2D: two, 3D: three).
    let d = comps.iter().rposition(|c| !c.is_empty()).map_or(1, |last| last + 1);
    let panels = comps
        .into_iter()
        .take(d)
        .zip(["x", "y", "z"])
        .enumerate()
        .map(|(k, (lines, c))| {
            // No-break spaces: the PNG's glyph layout drops a plain space after "P·J".
            let title = if d == 1 {
                "P·J\u{a0}of each particle".to_string()
            } else {
                format!("P·J\u{a0}of each particle, {c} component")
            };
            let panel = Panel::new(title, "t", "P·J − (P·J)₀", lines);
            // One legend: the panels show the same particles in the same colours.
            if k == 0 {
                panel
            } else {
                panel.no_legend()
            }
        })
        .collect();
    save(path, &Stack { panels, width: WIDTH, panel_h: 340 })?;
    Ok(())
}

/// (C − C₀)/|C₀| against t for each loop.
pub fn circulation(dir: &Path, path: &Path) -> CliResult<()> {
    let t = Csv::read(&dir.join("diagnostics.csv"))?;
    let ts = t.col("t").unwrap_or_default();
    let mut lines = Vec::new();
    let mut c0s = Vec::new();
    for (i, h) in t.header.iter().filter(|h| h.starts_with("circulation")).enumerate() {
        let ys = t.col(h).unwrap_or_default();
        let c0 = ys.first().copied().unwrap_or(0.0);
        c0s.push(number(c0, 4));
        let scale = if c0 != 0.0 && c0.is_finite() { c0.abs() } else { 1.0 };
        lines.push(Line::new(h.clone(), ts.clone(), ys.iter().map(|y| (y - c0) / scale).collect(), color(i)));
    }
    let title = format!("Kelvin circulation, C₀ = {}", c0s.join(", "));
    save(path, &one(Panel::new(title, "t", "circulation change (C − C₀)/|C₀|", lines)))?;
    Ok(())
}

/// The energy column against t: from `energy.csv` (step,t,energy at every step) when the
/// run wrote one, else from `diagnostics.csv` (at the output cadence).
fn energy_series(dir: &Path) -> CliResult<(Vec<f64>, Vec<f64>, &'static str)> {
    for (file, note) in [("energy.csv", "every step"), ("diagnostics.csv", "output steps")] {
        let p = dir.join(file);
        if !p.exists() {
            continue;
        }
        let t = Csv::read(&p)?;
        if let (Some(ts), Some(e)) = (t.col("t"), t.col("energy")) {
            return Ok((ts, e, note));
        }
    }
    Err(CliError::input(format!("{}: no energy column in energy.csv or diagnostics.csv", dir.display())))
}

/// |E − E₀|/|E₀| against t.
pub fn energy(dir: &Path, path: &Path) -> CliResult<()> {
    let (ts, e, note) = energy_series(dir)?;
    let e0 = e.first().copied().unwrap_or(0.0);
    let scale = if e0 != 0.0 && e0.is_finite() { e0.abs() } else { 1.0 };
    let err = e.iter().map(|x| (x - e0).abs() / scale).collect();
    let title = format!("energy error, E₀ = {} (sampled at {note})", number(e0, 6));
    let line = Line::new("", ts, err, color(0));
    save(path, &one(Panel::new(title, "t", "relative energy error |E − E₀|/|E₀|", vec![line])))?;
    Ok(())
}
