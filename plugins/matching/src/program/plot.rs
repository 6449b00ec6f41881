//! The plots of a `vpm match` run folder: the shapes (template, target, the template shot
//! to T, and the grid lines carried by the flow) on equal-scale axes (2D; in 3D projected
//! onto the x–y plane, said in the title; surfaces shaded from two directions,
//! `plot_surface.rs`), and the optimiser's
//! convergence (objective, energy, data term and gradient norm against the iteration; for
//! exact shooting the residual max |Q(T) − Y|).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use vpm_driver::kit::{read_f64, read_particles, short};
use vpm_driver::plot::axes::{self, text_w, Axes, TICK_PT};
use vpm_driver::plot::canvas::{save, text, Backend, Figure, PlotResult, Px};
use vpm_driver::plot::lines::{color, Line, Mark, Panel, Stack};
use vpm_driver::plot::shapes::square_axes;
use vpm_driver::plot::ticks::Axis;
use vpm_driver::{CliError, CliResult, Csv, Resolved};

use super::plot_surface::{surface, SurfaceFigure, COLORS};
use super::section::Matching;
use crate::TriangleMesh;

/// One curve of the shape panel.
struct Curve {
    label: String,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    closed: bool,
    style: Style,
}

/// How a curve is drawn: joined (solid or dashed, with a width) or as points.
#[derive(Clone, Copy, PartialEq)]
enum Style {
    Solid(f64),
    Dashed,
    Dots,
    Rings,
}

/// The shape panel: grid lines (grey, thin), curves, a legend on the right.
struct ShapeFigure {
    title: String,
    grid: Vec<Vec<(f64, f64)>>,
    /// The grid lines' legend entry.
    grid_label: String,
    curves: Vec<Curve>,
    side: f64,
}

const GRID_GREY: RGBColor = RGBColor(150, 150, 150);
const LEGEND_W: f64 = 24.0 + 8.0;
/// Radii (points) of landmark dots and target rings.
const DOT: f64 = 2.5;
const RING: f64 = 4.5;

impl ShapeFigure {
    fn axes(&self) -> (Axis, Axis) {
        let pts: Vec<(f64, f64)> = self
            .grid
            .iter()
            .flatten()
            .chain(self.curves.iter().flat_map(|c| c.pts.iter()))
            .copied()
            .collect();
        square_axes(&pts)
    }

    fn legend_w(&self) -> f64 {
        let labels = self.curves.iter().map(|c| c.label.as_str()).chain([self.grid_label.as_str()]);
        LEGEND_W + labels.map(|l| text_w(l, TICK_PT)).fold(0.0, f64::max) + 8.0
    }

    fn margins(&self) -> axes::Margins {
        let (x, y) = self.axes();
        Axes { x: &x, y: &y, xlabel: "x", ylabel: "y", title: &self.title }.margins()
    }

    fn legend<DB: Backend>(&self, area: &DrawingArea<DB, Shift>, px: Px, (x0, y0): (i32, i32)) -> PlotResult {
        let font = px.font(TICK_PT);
        let row = px.px(1.6 * TICK_PT);
        let mut entries: Vec<(&str, RGBColor, Style)> =
            self.curves.iter().map(|c| (c.label.as_str(), c.color, c.style)).collect();
        if !self.grid.is_empty() {
            entries.push((self.grid_label.as_str(), GRID_GREY, Style::Solid(1.0)));
        }
        for (k, (label, c, style)) in entries.into_iter().enumerate() {
            let y = y0 + row / 2 + k as i32 * row;
            let (a, b) = (x0 + px.px(4.0), x0 + px.px(24.0));
            match style {
                Style::Dots => area.draw(&Circle::new(((a + b) / 2, y), px.px(DOT), c.filled()))?,
                Style::Rings => {
                    area.draw(&Circle::new(((a + b) / 2, y), px.px(RING), c.stroke_width(px.upx(1.5))))?
                }
                Style::Solid(w) => {
                    area.draw(&PathElement::new(vec![(a, y), (b, y)], c.stroke_width(px.upx(w))))?
                }
                Style::Dashed => {
                    let dash = DashedLineSeries::new(
                        [(a, y), (b, y)],
                        px.px(5.0),
                        px.px(3.0),
                        c.stroke_width(px.upx(1.8)),
                    );
                    for e in dash {
                        area.draw(&e)?;
                    }
                }
            }
            text(area, label, &font, (b + px.px(6.0), y), (HPos::Left, VPos::Center))?;
        }
        Ok(())
    }
}

impl Figure for ShapeFigure {
    fn size(&self) -> (u32, u32) {
        let m = self.margins();
        let w = m.left + self.side + m.right + self.legend_w();
        ((w.ceil()) as u32, (m.top + self.side + m.bottom).ceil() as u32)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult {
        let (x, y) = self.axes();
        let mut m = self.margins();
        m.right += self.legend_w();
        let chart = axes::build(root, px, &m, &x, &y)?;
        axes::grid(&chart, px, &x, &y)?;
        let pa = chart.plotting_area();
        let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
        for line in &self.grid {
            let pts: Vec<(f64, f64)> = line.iter().filter(ok).copied().collect();
            pa.draw(&PathElement::new(pts, GRID_GREY.stroke_width(px.upx(0.7))))?;
        }
        for c in &self.curves {
            let mut pts: Vec<(f64, f64)> = c.pts.iter().filter(ok).copied().collect();
            if c.closed {
                if let Some(&f) = pts.first() {
                    pts.push(f);
                }
            }
            match c.style {
                Style::Dots => {
                    for &p in &pts {
                        pa.draw(&Circle::new(p, px.px(DOT), c.color.filled()))?;
                    }
                }
                Style::Rings => {
                    for &p in &pts {
                        pa.draw(&Circle::new(p, px.px(RING), c.color.stroke_width(px.upx(1.5))))?;
                    }
                }
                Style::Solid(w) => pa.draw(&PathElement::new(pts, c.color.stroke_width(px.upx(w))))?,
                Style::Dashed => {
                    let style = c.color.stroke_width(px.upx(1.8));
                    for e in DashedLineSeries::new(pts, px.px(5.0), px.px(3.0), style) {
                        pa.draw(&e)?;
                    }
                }
            }
        }
        axes::decorate(
            root,
            &chart,
            px,
            &Axes { x: &x, y: &y, xlabel: "x", ylabel: "y", title: &self.title },
        )?;
        let (_, y0, x1, _) = axes::plot_rect(root, &chart);
        self.legend(root, px, (x1 + px.px(8.0), y0))
    }
}

/// Points of `d` coordinates (flat) as their (x, y): the points themselves in 2D, their
/// projection onto the x–y plane in 3D.
fn xy(v: &[f64], d: usize) -> Vec<(f64, f64)> {
    v.chunks_exact(d).map(|c| (c[0], c[1])).collect()
}

/// The grid lines of `final/grid_lines.npy` (lines, points, d), if written, as (x, y).
fn grid_lines(dir: &Path) -> CliResult<Vec<Vec<(f64, f64)>>> {
    let p = dir.join("final").join("grid_lines.npy");
    if !p.exists() {
        return Ok(Vec::new());
    }
    let a = read_f64(&p, "grid lines")?;
    let (per, d) = match a.shape.as_slice() {
        &[_, per, d] if per > 0 && (d == 2 || d == 3) => (per, d),
        _ => return Ok(Vec::new()),
    };
    Ok(a.data.chunks_exact(d * per).map(|line| xy(line, d)).collect())
}

/// The shapes figure of a match run folder: template, target and the template shot to T, with
/// the grid lines carried by the flow; in 3D all projected onto the x–y plane (the title says
/// so; the grid lines lie in the plane z = the middle of the shapes' z range).
fn shape_figure(dir: &Path, res: &Resolved, m: &Matching) -> CliResult<ShapeFigure> {
    let d = res.dim;
    let template = read_particles(Path::new(&m.template_file), "matching.template_file", d)?;
    let target = read_particles(Path::new(&m.target_file), "matching.target_file", d)?;
    let q = read_particles(&dir.join("final").join("q.npy"), "final/q.npy", d)?;
    let curves = m.kind == "curves";
    let closed = curves && m.closed;
    let curve = |label: &str, v: &[f64], c: usize, style: Style| Curve {
        label: label.to_string(),
        pts: xy(v, d),
        color: color(c),
        closed,
        style,
    };
    let styles = if curves {
        [Style::Dashed, Style::Solid(3.0), Style::Solid(1.5)]
    } else {
        [Style::Dots, Style::Rings, Style::Dots]
    };
    let mut title = if curves {
        format!("curves matched through currents (σ = {})", short(m.sigma))
    } else if m.sigma == 0.0 {
        "landmarks, exact shooting (σ = 0)".to_string()
    } else {
        format!("landmarks matched (σ = {})", short(m.sigma))
    };
    let mut grid_label = "deformed grid".to_string();
    if d == 3 {
        title.push_str(", projected onto the x–y plane");
        // The plane of the grid lines, as `solve.rs` chose it.
        let z = template.iter().chain(&target).skip(2).step_by(3);
        let (lo, hi) = z.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
        let z = format!("{:.4}", (lo + hi) / 2.0);
        grid_label = format!("deformed grid of z = {}", z.trim_end_matches('0').trim_end_matches('.'));
    }
    Ok(ShapeFigure {
        title,
        grid: grid_lines(dir)?,
        grid_label,
        curves: vec![
            curve("template Q₀", &template, 0, styles[0]),
            curve("target Y", &target, 3, styles[1]),
            curve("matched Q(T)", &q, 2, styles[2]),
        ],
        side: 420.0,
    })
}

/// The surfaces figure of a match run folder: template, target and matched from two views.
fn surface_figure(dir: &Path, m: &Matching) -> CliResult<SurfaceFigure> {
    let mesh =
        |points_key: &str, points: &str, key: &str, faces: &Option<String>| -> CliResult<TriangleMesh> {
            let v = read_particles(Path::new(points), points_key, 3)?;
            super::inputs::mesh(key, faces.as_deref().unwrap_or_default(), &v)
        };
    let t = mesh(
        "matching.template_file",
        &m.template_file,
        "matching.template_faces_file",
        &m.template_faces_file,
    )?;
    let y = mesh("matching.target_file", &m.target_file, "matching.target_faces_file", &m.target_faces_file)?;
    let q = read_particles(&dir.join("final").join("q.npy"), "final/q.npy", 3)?;
    let [ct, cy, cq] = COLORS;
    Ok(SurfaceFigure {
        title: format!(
            "surfaces matched through currents (σ = {}): template {} faces, target {} faces; black: the target's outline",
            short(m.sigma),
            t.faces.len(),
            y.faces.len()
        ),
        surfaces: [
            surface("template Q₀", t.points, t.faces.clone(), ct),
            surface("target Y", y.points, y.faces, cy),
            surface("matched Q(T)", q, t.faces, cq),
        ],
        side: 260.0,
    })
}

/// The shapes figure (2D; 3D projected onto the x–y plane) and the convergence figure of a
/// match run folder; returns the files (each PNG, then its SVG).
pub fn render(dir: &Path, res: &Resolved) -> CliResult<Vec<PathBuf>> {
    let Ok(m) = Matching::of(res) else { return Ok(Vec::new()) };
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots)
        .map_err(|e| CliError::input(format!("cannot create {}: {e}", plots.display())))?;
    let mut written = Vec::new();
    if m.kind == "surfaces" {
        written.extend(save(&plots.join("matching.png"), &surface_figure(dir, &m)?)?);
    } else if res.dim >= 2 {
        written.extend(save(&plots.join("matching.png"), &shape_figure(dir, res, &m)?)?);
    }
    written.extend(convergence(dir, &plots.join("convergence.png"), m.gtol)?);
    Ok(written)
}

/// The objective, its parts and the gradient norm (or the exact-shooting residual) against
/// the iteration, from `matching.csv`.
fn convergence(dir: &Path, path: &Path, gtol: f64) -> CliResult<Vec<PathBuf>> {
    let t = Csv::read(&dir.join("matching.csv"))?;
    let it = t.col("iteration").unwrap_or_default();
    let tol = |label: &str| {
        let n = it.len().max(1);
        let xs = vec![it.first().copied().unwrap_or(0.0), it.last().copied().unwrap_or(n as f64)];
        Line::new(label, xs, vec![gtol; 2], color(7)).mark(Mark::Dashed)
    };
    let log_panel = |title: &str, ylabel: &str, lines: Vec<Line>| {
        let mut p = Panel::new(title, "iteration", ylabel, lines);
        p.log = (false, true);
        p.x_tight = false;
        p
    };
    let panels = if let Some(r) = t.col("residual") {
        let lines =
            vec![Line::new("max |Q(T) − Y|", it.clone(), r, color(0)).mark(Mark::Dots), tol("tolerance")];
        vec![log_panel("exact shooting (Gauss–Newton)", "residual", lines)]
    } else {
        let col = |n: &str| t.col(n).unwrap_or_default();
        let values = vec![
            Line::new("objective J", it.clone(), col("objective"), color(0)),
            Line::new("energy E(P₀)", it.clone(), col("energy"), color(1)),
            Line::new("data term D", it.clone(), col("data"), color(2)),
        ];
        let grad = vec![Line::new("|∇J|", it.clone(), col("grad_norm"), color(3)), tol("gtol")];
        vec![log_panel("objective J = E + D", "value", values), log_panel("gradient norm", "|∇J|₂", grad)]
    };
    save(path, &Stack { panels, width: 560, panel_h: 300 })
}
