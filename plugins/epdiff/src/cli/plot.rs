//! PNG plots of a run folder (plotters, bitmap backend, bundled DejaVu Sans font):
//! u(x) at chosen times (Figs 4, 6), |u| maps (Figs 8, 9), P·J and circulation against
//! time (Figs 10, 13), the loop and its line elements (Figs 11, 12), the energy error.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;

use super::error::{CliError, CliResult};
use super::npy;
use super::output::step_tag;
use super::scene::{self, Resolved};

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
            let _ = plotters::style::register_font("sans-serif", style, FONT);
        }
    });
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;
/// A labelled line: (label, xs, ys).
type Series = (String, Vec<f64>, Vec<f64>);

/// A CSV table: header and rows of numbers (empty cells are NaN).
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn read(path: &Path) -> CliResult<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::input(format!("cannot read {}: {e}", path.display())))?;
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
        let rows = lines
            .filter(|l| !l.is_empty())
            .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap_or(f64::NAN)).collect::<Vec<_>>())
            .filter(|r| r.len() == header.len())
            .collect();
        Ok(Self { header, rows })
    }
    fn col(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    C[i % C.len()]
}

/// A viridis-like colour map on [0, 1].
fn colormap(v: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(68., 1., 84.), (59., 82., 139.), (33., 145., 140.), (94., 201., 98.), (253., 231., 37.)];
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (v.floor() as usize).min(3);
    let f = v - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let m = |x: f64, y: f64| (x + (y - x) * f) as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-300 {
        let pad = if lo.abs() > 0.0 { 0.5 * lo.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Render into a temporary PNG then rename, so a killed run leaves whole files.
fn render_png(path: &Path, size: (u32, u32), draw: impl FnOnce(&Path) -> PlotResult) -> CliResult<()> {
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}.png",
        path.file_stem().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    let _ = size;
    draw(&tmp).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CliError::run(format!("cannot render {}: {e}", path.display()))
    })?;
    std::fs::rename(&tmp, path).map_err(|e| CliError::run(format!("cannot write {}: {e}", path.display())))
}

/// One line chart: several (label, xs, ys) series.
fn line_chart(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> PlotResult {
    let (x0, x1) = range(series.iter().flat_map(|s| s.1.iter().copied()));
    let (y0, y1) = range(series.iter().flat_map(|s| s.2.iter().copied()));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .label_style(("sans-serif", 14))
        .y_label_formatter(&|v| format!("{v:.3e}"))
        .draw()?;
    for (i, (label, xs, ys)) in series.iter().enumerate() {
        let c = color(i);
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .zip(ys)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(&x, &y)| (x, y))
            .collect();
        let s = chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?;
        if !label.is_empty() {
            s.label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
    }
    if series.iter().any(|s| !s.0.is_empty()) && series.len() > 1 {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// Render every plot the run's scene asks for into `DIR/plots/`; returns the files.
pub fn render(dir: &Path) -> CliResult<Vec<PathBuf>> {
    register_font();
    let scene_path = dir.join("scene.toml");
    if !scene_path.exists() {
        return Err(CliError::input(format!("{}: not a vpm run folder (no scene.toml)", dir.display())));
    }
    let res = scene::load(&scene_path, &[])?;
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir)
        .map_err(|e| CliError::input(format!("cannot create {}: {e}", plots_dir.display())))?;
    let mut written = Vec::new();
    for name in &res.plots {
        let path = plots_dir.join(format!("{name}.png"));
        match name.as_str() {
            "u" => plot_u(dir, &res, &path)?,
            "speed" => plot_speed(dir, &res, &path)?,
            "pj" => plot_pj(dir, &path)?,
            "circulation" => plot_circulation(dir, &path)?,
            "loop" => plot_loop(dir, &res, &path)?,
            "line-elements" => plot_line_elements(dir, &res, &path)?,
            "energy" => plot_energy(dir, &path)?,
            other => return Err(CliError::input(format!("unknown plot {other:?}"))),
        }
        written.push(path);
    }
    Ok(written)
}

/// A snapshot of the run folder; with `len`, it must hold that many values (a damaged or
/// foreign file is an error naming it, never an out-of-bounds read).
fn snapshot(dir: &Path, prefix: &str, step: u64, len: Option<usize>) -> CliResult<npy::Array> {
    let p = dir.join("snapshots").join(format!("{prefix}_{}.npy", step_tag(step)));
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

fn plot_u(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let n = res.scene.domain.cells[0] as usize;
    let h = res.scene.domain.length[0] / n as f64;
    let mut series = Vec::new();
    for s in res.plot_steps(false) {
        let u = snapshot(dir, "u", s, Some(n))?;
        let xs: Vec<f64> = (0..=n).map(|k| k as f64 * h).collect();
        let mut ys = u.data.clone();
        ys.push(u.data[0]);
        series.push((format!("t = {:.3}", s as f64 * res.scene.time.dt), xs, ys));
    }
    render_png(path, (900, 600), |tmp| {
        let root = BitMapBackend::new(tmp, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        line_chart(&root, "velocity u(x)", "x", "u", &series)?;
        root.present()?;
        Ok(())
    })
}

fn plot_speed(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let (n0, n1) = (res.scene.domain.cells[0] as usize, res.scene.domain.cells[1] as usize);
    let (l0, l1) = (res.scene.domain.length[0], res.scene.domain.length[1]);
    let steps = res.plot_steps(false);
    let mut maps = Vec::new();
    for &s in &steps {
        let u = snapshot(dir, "u", s, Some(2 * n0 * n1))?;
        let speed: Vec<f64> = u.data.chunks_exact(2).map(|v| v[0].hypot(v[1])).collect();
        maps.push((s, speed));
    }
    let vmax = maps.iter().flat_map(|m| m.1.iter().copied()).fold(0.0f64, f64::max).max(1e-300);
    let panel = 420u32;
    let width = panel * maps.len().max(1) as u32;
    render_png(path, (width, panel + 40), |tmp| {
        let root = BitMapBackend::new(tmp, (width, panel + 40)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&format!("|u| (colour scale 0 .. {vmax:.3})"), ("sans-serif", 20))?;
        let areas = root.split_evenly((1, maps.len().max(1)));
        for ((s, speed), area) in maps.iter().zip(&areas) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("t = {:.3}", *s as f64 * res.scene.time.dt), ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(24)
                .y_label_area_size(36)
                .build_cartesian_2d(0.0..l0, 0.0..l1)?;
            chart.configure_mesh().disable_mesh().label_style(("sans-serif", 12)).draw()?;
            let (h0, h1) = (l0 / n0 as f64, l1 / n1 as f64);
            chart.draw_series((0..n0 * n1).map(|k| {
                let (i0, i1) = (k / n1, k % n1);
                let x = i0 as f64 * h0 - 0.5 * h0;
                let y = i1 as f64 * h1 - 0.5 * h1;
                let c = colormap(speed[k] / vmax);
                Rectangle::new([(x.max(0.0), y.max(0.0)), ((x + h0).min(l0), (y + h1).min(l1))], c.filled())
            }))?;
        }
        root.present()?;
        Ok(())
    })
}

fn plot_pj(dir: &Path, path: &Path) -> CliResult<()> {
    let t = Table::read(&dir.join("pj.csv"))?;
    let ts = t.col("t").unwrap_or_default();
    let mut comps: [Vec<Series>; 2] = [Vec::new(), Vec::new()];
    for (k, h) in t.header.iter().enumerate().skip(2) {
        let c: usize = h.rsplit('_').next().and_then(|c| c.parse().ok()).unwrap_or(0);
        let ys: Vec<f64> = t.rows.iter().map(|r| r[k]).collect();
        let y0 = ys.first().copied().unwrap_or(0.0);
        let dev: Vec<f64> = ys.iter().map(|y| y - y0).collect();
        let particle = h.trim_start_matches("pj_").rsplit_once('_').map_or("", |x| x.0).to_string();
        if c < 2 {
            comps[c].push((format!("particle {particle}"), ts.clone(), dev));
        }
    }
    let d = if comps[1].is_empty() { 1 } else { 2 };
    render_png(path, (900, 400 * d as u32), |tmp| {
        let root = BitMapBackend::new(tmp, (900, 400 * d as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((d, 1));
        for (c, area) in areas.iter().enumerate() {
            let title = format!("(P·J)_{} − (P·J)_{}(0) per particle", ["x", "y"][c], ["x", "y"][c]);
            line_chart(area, &title, "t", "deviation", &comps[c])?;
        }
        root.present()?;
        Ok(())
    })
}

fn plot_circulation(dir: &Path, path: &Path) -> CliResult<()> {
    let t = Table::read(&dir.join("diagnostics.csv"))?;
    let ts = t.col("t").unwrap_or_default();
    let mut series = Vec::new();
    let mut c0s = Vec::new();
    for h in t.header.iter().filter(|h| h.starts_with("circulation")) {
        let ys = t.col(h).unwrap_or_default();
        let c0 = ys.first().copied().unwrap_or(0.0);
        c0s.push(format!("{c0:.6e}"));
        let scale = if c0 != 0.0 { c0.abs() } else { 1.0 };
        series.push((h.clone(), ts.clone(), ys.iter().map(|y| (y - c0) / scale).collect()));
    }
    render_png(path, (900, 500), |tmp| {
        let root = BitMapBackend::new(tmp, (900, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let title = format!("Kelvin circulation (C − C₀)/|C₀|, C₀ = {}", c0s.join(", "));
        line_chart(&root, &title, "t", "relative change", &series)?;
        root.present()?;
        Ok(())
    })
}

fn plot_energy(dir: &Path, path: &Path) -> CliResult<()> {
    let t = Table::read(&dir.join("diagnostics.csv"))?;
    let ts = t.col("t").unwrap_or_default();
    let e = t.col("energy").unwrap_or_default();
    let e0 = e.first().copied().unwrap_or(0.0);
    let scale = if e0 != 0.0 { e0.abs() } else { 1.0 };
    let err: Vec<f64> = e.iter().map(|x| (x - e0) / scale).collect();
    render_png(path, (900, 500), |tmp| {
        let root = BitMapBackend::new(tmp, (900, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let title = format!("energy error (E − E₀)/|E₀|, E₀ = {e0:.6e}");
        line_chart(&root, &title, "t", "relative error", &[(String::new(), ts, err)])?;
        root.present()?;
        Ok(())
    })
}

fn loop_steps(res: &Resolved) -> Vec<u64> {
    res.plot_steps(true)
}

fn plot_loop(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let steps = loop_steps(res);
    let mut shapes = Vec::new();
    for &s in &steps {
        shapes.push((s, snapshot(dir, "loop0_q", s, None)?.data));
    }
    let cols = (shapes.len() as f64).sqrt().ceil().max(1.0) as usize;
    let rows = shapes.len().div_ceil(cols).max(1);
    let (x0, x1) = range(shapes.iter().flat_map(|s| s.1.iter().step_by(2).copied()));
    let (y0, y1) = range(shapes.iter().flat_map(|s| s.1.iter().skip(1).step_by(2).copied()));
    let panel = 320u32;
    let size = (panel * cols as u32, panel * rows as u32);
    render_png(path, size, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        for ((s, q), area) in shapes.iter().zip(root.split_evenly((rows, cols))) {
            let mut chart = ChartBuilder::on(&area)
                .caption(format!("t = {:.3}", *s as f64 * res.scene.time.dt), ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(24)
                .y_label_area_size(36)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart.configure_mesh().label_style(("sans-serif", 11)).draw()?;
            let mut pts: Vec<(f64, f64)> = q.chunks_exact(2).map(|c| (c[0], c[1])).collect();
            if let Some(&f) = pts.first() {
                pts.push(f);
            }
            chart.draw_series(LineSeries::new(pts, color(0).stroke_width(2)))?;
        }
        root.present()?;
        Ok(())
    })
}

fn plot_line_elements(dir: &Path, res: &Resolved, path: &Path) -> CliResult<()> {
    let steps = loop_steps(res);
    let picks: Vec<u64> = match (steps.first(), steps.last()) {
        (Some(&a), Some(&b)) if a != b => vec![a, b],
        (Some(&a), _) => vec![a],
        _ => Vec::new(),
    };
    let mut data = Vec::new();
    for &s in &picks {
        data.push((s, snapshot(dir, "loop0_q", s, None)?.data, snapshot(dir, "loop0_dx", s, None)?.data));
    }
    let size = (480 * data.len().max(1) as u32, 500);
    render_png(path, size, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        for ((s, q, dx), area) in data.iter().zip(root.split_evenly((1, data.len().max(1)))) {
            let (x0, x1) = range(q.iter().step_by(2).copied());
            let (y0, y1) = range(q.iter().skip(1).step_by(2).copied());
            let mut chart = ChartBuilder::on(&area)
                .caption(
                    format!("line elements J·Δx⁰, t = {:.3}", *s as f64 * res.scene.time.dt),
                    ("sans-serif", 16),
                )
                .margin(8)
                .x_label_area_size(24)
                .y_label_area_size(36)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart.configure_mesh().label_style(("sans-serif", 11)).draw()?;
            chart.draw_series(q.chunks_exact(2).zip(dx.chunks_exact(2)).enumerate().map(|(i, (p, d))| {
                PathElement::new(
                    vec![(p[0] - 0.5 * d[0], p[1] - 0.5 * d[1]), (p[0] + 0.5 * d[0], p[1] + 0.5 * d[1])],
                    color(i % 2).stroke_width(2),
                )
            }))?;
            chart.draw_series(q.chunks_exact(2).map(|p| Circle::new((p[0], p[1]), 2, BLACK.filled())))?;
        }
        root.present()?;
        Ok(())
    })
}
