//! Plots of a run folder, for papers: every figure is written as an anti-aliased PNG and an
//! SVG beside it (plotters; bundled DejaVu Sans font), atomically (temporary file, rename).
//!
//! - `u`, `rho`: u(x), ρ(x) at the plot times (Figs 4, 6);
//! - `speed`, `density`: |u| and ρ maps with a colour bar, at most four a row (Figs 8, 9); in
//!   3D one figure per view of [`volume::VIEWS`] (`speed.png` the mid-plane z = L/2, then
//!   `speed_xz.png`, `speed_yz.png` and the maximum over z, `speed_max_z.png`);
//! - `pj`, `circulation`: P·J per particle and the Kelvin circulation against t (Figs 10, 13);
//! - `loop`, `line-elements`: the material loop and its line elements (Figs 11, 12);
//! - `energy`: the relative energy error, from `energy.csv` (every step) when present,
//!   else from `diagnostics.csv`;
//! - the log-log plot of a sweep ([`sweep_plot`]);
//! - the primitives a plugin command draws its own figures with: [`canvas`] (a [`canvas::Figure`]
//!   saved as PNG and SVG), [`axes`], [`lines`] (line panels, [`lines::Stack`]), [`shapes`]
//!   (equal-scale point and curve panels) and [`ticks`].
//!
//! Ticks are nice numbers written as plain decimals, or m×10ⁿ where they must be
//! ([`ticks`]); label areas are sized from the label text ([`axes`]); spatial panels keep
//! the domain's aspect ratio. No input makes these panic: a NaN is left out of a line (or
//! shown grey on a map), an empty table gives an empty plot with default axes.

pub mod axes;
pub mod canvas;
pub mod lines;
mod maps;
mod series;
pub mod shapes;
pub mod ticks;
mod volume;

use std::path::{Path, PathBuf};

use crate::error::{CliError, CliResult};
use crate::npy;
use crate::output::step_tag;
use crate::program::Program;
use crate::scene::{self, Resolved};

use canvas::save;
use lines::{color, Line, Mark, Panel, Stack};
use maps::Maps;
use shapes::{KeyMark, Shape, Shapes};
use ticks::number;

/// The scene keys `vpm plot --set` may change: they choose what is drawn, not what was run.
pub const PLOT_KEYS: [&str; 3] = ["output.plots", "output.plot_times", "output.map_scale"];

/// Render every plot the run's scene asks for, with `set`'s [`PLOT_KEYS`] changed, into
/// `DIR/plots/`; returns the files (each PNG, then its SVG).
pub fn render(dir: &Path, set: &[String], program: Program) -> CliResult<Vec<PathBuf>> {
    let scene_path = dir.join("scene.toml");
    if !scene_path.exists() {
        return Err(CliError::input(format!("{}: not a vpm run folder (no scene.toml)", dir.display())));
    }
    for s in set {
        let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
        if !PLOT_KEYS.contains(&key) {
            return Err(CliError::input(format!(
                "plot --set {s}: {key:?} changes the run, not its plots; vpm plot changes {} (rerun, or resume --set to extend)",
                PLOT_KEYS.join(", ")
            )));
        }
    }
    let res = scene::load(&scene_path, set, program)?;
    if let Some(c) = program.folder_owner(dir, &res) {
        return c.plot(dir, &res);
    }
    let plots_dir = dir.join("plots");
    crate::output::check_subfolders(dir)?;
    std::fs::create_dir_all(&plots_dir)
        .map_err(|e| CliError::input(format!("cannot create {}: {e}", plots_dir.display())))?;
    let mut written = Vec::new();
    let rho = res.model.density_name();
    let (rho_x, rho_map, rho_bar) = (format!("{rho} ρ(x)"), format!("{rho} ρ"), format!("ρ ({rho})"));
    for name in &res.plots {
        let path = plots_dir.join(format!("{name}.png"));
        let files = match name.as_str() {
            "speed" => plot_maps(dir, &res, &path, ("u", "speed |u|", "|u| (speed)"))?,
            "density" => plot_maps(dir, &res, &path, ("rho", &rho_map, &rho_bar))?,
            _ => {
                match name.as_str() {
                    "u" => series::profiles(dir, &res, &path, ("u", "velocity u(x)", "u"))?,
                    "rho" => series::profiles(dir, &res, &path, ("rho", &rho_x, "ρ"))?,
                    "pj" => series::pj(dir, &path)?,
                    "circulation" => series::circulation(dir, &path)?,
                    "loop" => plot_loop(dir, &res, &path)?,
                    "line-elements" => plot_line_elements(dir, &res, &path)?,
                    "energy" => series::energy(dir, &path)?,
                    other => return Err(CliError::input(format!("unknown plot {other:?}"))),
                }
                vec![path]
            }
        };
        for f in files {
            let svg = f.with_extension("svg");
            written.extend([f, svg]);
        }
    }
    Ok(written)
}

/// A snapshot of the run folder; with `len`, it must hold that many values (a damaged or
/// foreign file is an error naming it, never an out-of-bounds read).
fn snapshot(dir: &Path, prefix: &str, step: u64, len: Option<usize>) -> CliResult<npy::Array> {
    let p = dir.join("snapshots").join(format!("{prefix}_{}.npy", step_tag(step)));
    if !p.exists() {
        return Err(CliError::input(missing_snapshot(dir, prefix, step)));
    }
    let a = npy::read_f64(&p, "snapshot")?;
    if let Some(len) = len.filter(|&l| l != a.data.len()) {
        return Err(CliError::input(format!(
            "snapshot {}: holds {} values; the scene's grid needs {len}",
            p.display(),
            a.data.len()
        )));
    }
    Ok(a)
}

/// No `{prefix}` snapshot at `step`: which steps the run has (plot times must be among them).
fn missing_snapshot(dir: &Path, prefix: &str, step: u64) -> String {
    let mut steps: Vec<u64> = std::fs::read_dir(dir.join("snapshots"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            name.strip_prefix(&format!("{prefix}_"))?.strip_suffix(".npy")?.parse().ok()
        })
        .collect();
    steps.sort_unstable();
    let have = match steps.len() {
        0 => "none".to_string(),
        n if n > 12 => format!(
            "{n}, at steps {} … {}",
            steps[..6].iter().map(u64::to_string).collect::<Vec<_>>().join(", "),
            steps[n - 3..].iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
        ),
        _ => format!("at steps {}", steps.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")),
    };
    format!(
        "{}: no {prefix} snapshot of step {step}; the run wrote {have} (a plot time must be one of them: output.fields writes one every output.every steps, output.plot_times one at each)",
        dir.display()
    )
}

fn time_caption(res: &Resolved, step: u64) -> String {
    format!("t = {}", number(step as f64 * res.scene.time.dt, 4))
}

/// 2D maps at the plot times: |u| of the `u` snapshots, or the scalar `rho` snapshots, on one
/// colour scale (from 0 for |u|).
fn plot_maps(
    dir: &Path,
    res: &Resolved,
    path: &Path,
    (prefix, title, what): (&str, &str, &str),
) -> CliResult<Vec<PathBuf>> {
    let d = &res.scene.domain;
    let dim = d.cells.len();
    if !(2..=3).contains(&dim) || d.length.len() != dim {
        return Err(CliError::input(format!("plot {title:?} needs a 2D or 3D domain")));
    }
    let n: Vec<usize> = d.cells.iter().map(|&c| c as usize).collect();
    let vector = prefix == "u";
    let mut fields = Vec::new();
    for s in res.plot_steps(false) {
        let a = snapshot(dir, prefix, s, Some(if vector { dim } else { 1 } * n.iter().product::<usize>()))?;
        let v: Vec<f64> = if vector {
            a.data.chunks_exact(dim).map(|v| v.iter().map(|x| x * x).sum::<f64>().sqrt()).collect()
        } else {
            a.data
        };
        fields.push((time_caption(res, s), v));
    }
    let per_panel = res.scene.output.map_scale.as_deref() == Some("per-panel");
    let maps = |title: String, panels, n: (usize, usize), l: (f64, f64), labels: (&str, &str)| Maps {
        title,
        what: what.to_string(),
        panels,
        n,
        l,
        labels: (labels.0.to_string(), labels.1.to_string()),
        from_zero: vector,
        per_panel,
    };
    if dim == 2 {
        save(path, &maps(title.to_string(), fields, (n[0], n[1]), (d.length[0], d.length[1]), ("x", "y")))?;
        return Ok(vec![path.to_path_buf()]);
    }
    let (n3, l3) = ([n[0], n[1], n[2]], [d.length[0], d.length[1], d.length[2]]);
    let mut written = Vec::new();
    for view in volume::VIEWS {
        let (a, b) = view.axes();
        let panels = fields.iter().map(|(c, v)| (c.clone(), view.apply(v, n3))).collect();
        let t = format!("{title}, {}", view.describe(l3, |x| number(x, 4)));
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or(prefix);
        let file = path.with_file_name(format!("{stem}{}.png", view.suffix()));
        save(&file, &maps(t, panels, (n3[a], n3[b]), (l3[a], l3[b]), (volume::AXES[a], volume::AXES[b])))?;
        written.push(file);
    }
    Ok(written)
}

fn pairs(v: &[f64]) -> Vec<(f64, f64)> {
    v.chunks_exact(2).map(|c| (c[0], c[1])).collect()
}

/// The material loop at the loop plot times, on one equal-scale range.
fn plot_loop(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let mut panels = Vec::new();
    for s in res.plot_steps(true) {
        let q = snapshot(dir, "loop0_q", s, None)?.data;
        panels.push(Shape { caption: time_caption(res, s), closed: vec![pairs(&q)], ..Shape::default() });
    }
    let fig = Shapes { title: "material loop".into(), panels, shared: true, side: 200.0, key: Vec::new() };
    save(path, &fig)?;
    Ok(())
}

/// The loop's line elements J·Δx⁰ (alternating colours) at the first and last loop times.
fn plot_line_elements(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let steps = res.plot_steps(true);
    let picks: Vec<u64> = match (steps.first(), steps.last()) {
        (Some(&a), Some(&b)) if a != b => vec![a, b],
        (Some(&a), _) => vec![a],
        _ => Vec::new(),
    };
    let mut panels = Vec::new();
    for s in picks {
        let q = pairs(&snapshot(dir, "loop0_q", s, None)?.data);
        let dx = pairs(&snapshot(dir, "loop0_dx", s, None)?.data);
        let segments = q
            .iter()
            .zip(&dx)
            .enumerate()
            .map(|(i, (p, d))| {
                ((p.0 - 0.5 * d.0, p.1 - 0.5 * d.1), (p.0 + 0.5 * d.0, p.1 + 0.5 * d.1), i % 2)
            })
            .collect();
        panels.push(Shape { caption: time_caption(res, s), segments, dots: q, ..Shape::default() });
    }
    let key = vec![
        (KeyMark::Dot, "loop particle Q".to_string()),
        (
            KeyMark::Segments(vec![0, 1]),
            "its line element J·Δx⁰, centred on it (neighbours alternate in colour)".to_string(),
        ),
    ];
    let fig = Shapes { title: "line elements J·Δx⁰".into(), panels, shared: false, side: 300.0, key };
    save(path, &fig)?;
    Ok(())
}

/// One curve of a sweep plot: its runs' x and error, the fitted line (slope, intercept of
/// log e against log x) and a legend label (`None` for a sweep of one series).
pub struct SweepCurve<'a> {
    pub label: Option<&'a str>,
    pub xs: &'a [f64],
    pub ys: &'a [f64],
    pub fit: Option<(f64, f64)>,
}

/// The log-log plot of a sweep: each curve's runs and fitted line, and a dashed reference of
/// slope ±`order` through the first curve's first run.
pub fn sweep_plot(
    dir: &Path,
    (xlabel, ylabel): (&str, &str),
    curves: &[SweepCurve<'_>],
    order: Option<f64>,
) -> CliResult<Vec<PathBuf>> {
    let all_x: Vec<f64> = curves.iter().flat_map(|c| c.xs.iter().copied()).collect();
    let pos = ticks::extent(all_x.iter().copied().filter(|x| *x > 0.0));
    let along =
        |x0: f64, x1: f64| -> Vec<f64> { (0..=32).map(|k| x0 * (x1 / x0).powf(k as f64 / 32.0)).collect() };
    let mut lines = Vec::new();
    for (g, c) in curves.iter().enumerate() {
        let runs = c.label.map_or("runs".to_string(), |l| l.to_string());
        lines.push(Line::new(runs, c.xs.to_vec(), c.ys.to_vec(), color(2 * g)).mark(Mark::Dots));
        if let (Some((slope, icpt)), Some((x0, x1))) = (c.fit, pos) {
            let fx = along(x0, x1);
            let fy = fx.iter().map(|&x| (icpt + slope * x.ln()).exp()).collect();
            let name = match c.label {
                Some(l) => format!("{l} fit: slope {}", number(slope, 3)),
                None => format!("fit: slope {}", number(slope, 3)),
            };
            lines.push(Line::new(name, fx, fy, color(2 * g + 1)));
        }
    }
    let first = curves.first().and_then(|c| {
        c.xs.iter().zip(c.ys).find(|(x, y)| **x > 0.0 && **y > 0.0 && x.is_finite() && y.is_finite())
    });
    let falling = !curves.first().and_then(|c| c.fit).is_some_and(|(s, _)| s > 0.0);
    if let (Some(p), Some((&xa, &ya)), Some((x0, x1))) = (order, first, pos) {
        // The error falls with resolution (x in cells) and grows with a step (x in Δt): the
        // reference takes the first fitted slope's sign (falling without a fit).
        let slope = if falling { -p.abs() } else { p.abs() };
        let fx = along(x0, x1);
        let fy = fx.iter().map(|&x| ya * (x / xa).powf(slope)).collect();
        let name = format!("order {}: slope {}", number(p, 3), number(slope, 3));
        lines.push(Line::new(name, fx, fy, color(7)).mark(Mark::Dashed));
    }
    let mut panel = Panel::new(format!("{ylabel} against {xlabel}"), xlabel, ylabel, lines);
    panel.log = (true, true);
    panel.x_tight = false;
    // A tick at each run's x (a sweep has a few), so every point reads off its axis.
    let mut ticks_at = all_x.clone();
    ticks_at.sort_by(f64::total_cmp);
    ticks_at.dedup();
    if ticks_at.len() <= 10 {
        panel.x_ticks_at = ticks_at;
    }
    // Wide enough for the title "y label against x label" of the shipped sweeps.
    save(&dir.join("sweep.png"), &Stack { panels: vec![panel], width: 760, panel_h: 480 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder under the system temporary folder.
    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vpm-plot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn assert_written(files: &[PathBuf]) {
        for f in files {
            let b = std::fs::read(f).unwrap();
            match f.extension().and_then(|e| e.to_str()) {
                Some("png") => assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display()),
                _ => assert!(b.starts_with(b"<svg") && b.ends_with(b"</svg>\n"), "{}", f.display()),
            }
        }
    }

    #[test]
    fn bad_data_gives_valid_plots() {
        let d = tmp("bad");
        let nan = f64::NAN;
        let panels = vec![
            Panel::new("empty", "t", "y", vec![]),
            Panel::new("NaN", "t", "y", vec![Line::new("a", vec![nan, 1.0], vec![nan, nan], color(0))]),
            Panel::new(
                "one point and infinities",
                "t",
                "y",
                vec![
                    Line::new("a", vec![1.0], vec![2.0], color(0)),
                    Line::new("b", vec![f64::INFINITY, 0.0], vec![1.0, f64::NEG_INFINITY], color(1)),
                ],
            ),
        ];
        assert_written(&save(&d.join("lines.png"), &Stack { panels, width: 400, panel_h: 200 }).unwrap());
        assert_written(
            &sweep_plot(
                &d,
                ("x", "y"),
                &[SweepCurve { label: None, xs: &[-1.0, 0.0], ys: &[nan, 2.0], fit: Some((nan, nan)) }],
                Some(nan),
            )
            .unwrap(),
        );
        let maps = Maps {
            title: "maps".into(),
            what: "|u|".into(),
            panels: vec![("a".into(), vec![nan; 4]), ("b".into(), vec![0.0; 3])],
            n: (2, 2),
            l: (1.0, 0.0),
            labels: ("x".into(), "y".into()),
            from_zero: true,
            per_panel: false,
        };
        assert_written(&save(&d.join("maps.png"), &maps).unwrap());
        let own = Maps {
            per_panel: true,
            panels: maps.panels.clone(),
            title: "own".into(),
            what: "|u|".into(),
            ..maps
        };
        assert_written(&save(&d.join("own.png"), &own).unwrap());
        let none = Maps { panels: vec![], ..own };
        assert_written(&save(&d.join("none.png"), &none).unwrap());
        let shapes = Shapes {
            title: "shapes".into(),
            panels: vec![Shape::default(), Shape { dots: vec![(0.5, nan), (1.0, 1.0)], ..Shape::default() }],
            shared: false,
            side: 100.0,
            key: vec![(KeyMark::Dot, "a dot".into()), (KeyMark::Segments(vec![0, 1, 2]), String::new())],
        };
        assert_written(&save(&d.join("shapes.png"), &shapes).unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn many_series_keep_the_legend_inside_the_figure() {
        let d = tmp("legend");
        let lines = (0..40)
            .map(|k| Line::new(format!("series {k}"), vec![0.0, 1.0], vec![0.0, k as f64], color(k)))
            .collect();
        let fig = Stack { panels: vec![Panel::new("many", "x", "y", lines)], width: 500, panel_h: 300 };
        assert_written(&save(&d.join("many.png"), &fig).unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }
}
