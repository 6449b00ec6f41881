//! 2D colour maps of a grid field at several times (|u| "speed", ρ "density"; Figs 8, 9; the
//! slices and projections of a 3D field, [`super::volume`]):
//! at most four panels a row, each drawn with the domain's aspect ratio (a circle stays a
//! circle), one shared colour scale and a colour bar with its ticks on the right, or (per
//! panel) each panel its own scale and bar.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{self, text_h, Axes, Margins, TITLE_PT};
use super::canvas::{text, Backend, Figure, PlotResult, Px};
use super::ticks::{self, Axis};

/// Panels a row, at most.
pub const MAX_COLS: usize = 4;
const BAR_W: f64 = 14.0;
const BAR_GAP: f64 = 18.0;

/// A viridis colour map on [0, 1] (nine stops, linear between); grey for a non-finite value.
pub fn colormap(v: f64) -> RGBColor {
    const S: [(f64, f64, f64); 9] = [
        (68., 1., 84.),
        (71., 44., 122.),
        (59., 81., 139.),
        (44., 113., 142.),
        (33., 144., 141.),
        (39., 173., 129.),
        (92., 200., 99.),
        (170., 220., 50.),
        (253., 231., 37.),
    ];
    if !v.is_finite() {
        return RGBColor(200, 200, 200);
    }
    let v = v.clamp(0.0, 1.0) * 8.0;
    let i = (v.floor() as usize).min(7);
    let f = v - i as f64;
    let (a, b) = (S[i], S[i + 1]);
    let m = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// The grid of panels: columns and rows for `n` panels.
/// As few rows as [`MAX_COLS`] allows, then as few columns as fill them: 9 panels are 3 × 3,
/// 5 are 3 + 2, 7 are 4 + 3 (not 4 + 4 + 1 or a 4 × 3 grid with three empty cells).
pub fn grid_shape(n: usize) -> (usize, usize) {
    let n = n.max(1);
    let rows = n.div_ceil(MAX_COLS);
    (n.div_ceil(rows), rows)
}

/// Plot width and height (points) for a domain `l0 × l1` at about `base` points a side,
/// with the domain's aspect ratio (clamped to 1:8 for very long domains).
pub fn plot_size(l: (f64, f64), base: f64) -> (f64, f64) {
    let r = if l.0 > 0.0 && l.1 > 0.0 { (l.1 / l.0).clamp(0.125, 8.0) } else { 1.0 };
    (base / r.sqrt(), base * r.sqrt())
}

/// Maps of node values on an `n.0 × n.1` periodic grid (axis 1 fastest) over `l.0 × l.1`.
pub struct Maps {
    pub title: String,
    /// The colour bar's label.
    pub what: String,
    /// (caption, values) per panel.
    pub panels: Vec<(String, Vec<f64>)>,
    pub n: (usize, usize),
    pub l: (f64, f64),
    /// The axis labels, across and up (`("x", "y")` for a 2D domain).
    pub labels: (String, String),
    /// The colour scale starts at 0 (magnitudes).
    pub from_zero: bool,
    /// Each panel its own colour range and bar (else one shared by all).
    pub per_panel: bool,
}

struct Layout {
    cols: usize,
    rows: usize,
    plot: (f64, f64),
    cell: (u32, u32),
    margins: Margins,
    title_h: u32,
    bar_col: u32,
    x: Axis,
    y: Axis,
    /// The colour scale of each panel (all the same one unless per panel).
    scales: Vec<Axis>,
}

impl Maps {
    fn layout(&self) -> Layout {
        let (cols, rows) = grid_shape(self.panels.len());
        // A side that is not a positive length (never from a valid scene) is drawn as 1.
        let side = |l: f64| if l > 0.0 && l.is_finite() { l } else { 1.0 };
        let l = (side(self.l.0), side(self.l.1));
        let plot = plot_size(l, if cols > 2 { 220.0 } else { 270.0 });
        let x = ticks::linear(Some((0.0, l.0)), false);
        let y = ticks::linear(Some((0.0, l.1)), false);
        let scale_of = |values: &mut dyn Iterator<Item = f64>| {
            let ext = ticks::extent(values);
            let ext =
                if self.from_zero { ext.map(|(_, b)| (0.0, if b > 0.0 { b } else { 1.0 })) } else { ext };
            ticks::linear(ext, false)
        };
        let scales: Vec<Axis> = if self.per_panel {
            self.panels.iter().map(|p| scale_of(&mut p.1.iter().copied())).collect()
        } else {
            let shared = scale_of(&mut self.panels.iter().flat_map(|p| p.1.iter().copied()));
            vec![shared; self.panels.len().max(1)]
        };
        let caption = self.panels.iter().map(|p| p.0.as_str()).max_by_key(|c| c.len()).unwrap_or("");
        let (xl, yl) = (self.labels.0.as_str(), self.labels.1.as_str());
        let margins = Axes { x: &x, y: &y, xlabel: xl, ylabel: yl, title: caption }.margins();
        let cell = (
            (margins.left + plot.0 + margins.right).ceil() as u32,
            (margins.top + plot.1 + margins.bottom).ceil() as u32,
        );
        let bar_w = scales.iter().map(|s| axes::right_axis_width(s, &self.what)).fold(0.0, f64::max);
        let bar_col = (BAR_GAP + BAR_W + bar_w).ceil() as u32;
        // Per panel, each cell holds its bar: the cell is wider, the figure has no bar column.
        let cell = if self.per_panel { (cell.0 + bar_col, cell.1) } else { cell };
        let title_h = (text_h(TITLE_PT) + 12.0).ceil() as u32;
        Layout { cols, rows, plot, cell, margins, title_h, bar_col, x, y, scales }
    }

    /// One panel: the map as an image filling the plotting area, then the axes.
    fn panel<DB: Backend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        px: Px,
        lay: &Layout,
        k: usize,
    ) -> PlotResult {
        let (caption, values) = (&self.panels[k].0, &self.panels[k].1);
        let scale = &lay.scales[k];
        let mut m = lay.margins;
        m.right = lay.cell.0 as f64 - m.left - lay.plot.0;
        m.bottom = lay.cell.1 as f64 - m.top - lay.plot.1;
        let chart = axes::build(area, px, &m, &lay.x, &lay.y)?;
        let (x0, y0, x1, y1) = axes::plot_rect(area, &chart);
        let (w, h) = ((x1 - x0 + 1).max(1) as u32, (y1 - y0 + 1).max(1) as u32);
        let img = self.image(values, (w, h), scale);
        if let Some(e) = BitMapElement::with_owned_buffer((lay.x.lo, lay.y.hi), (w, h), img) {
            chart.plotting_area().draw(&e)?;
        }
        let (xl, yl) = (self.labels.0.as_str(), self.labels.1.as_str());
        let a = Axes { x: &lay.x, y: &lay.y, xlabel: xl, ylabel: yl, title: caption };
        axes::decorate(area, &chart, px, &a)?;
        if self.per_panel {
            let (_, bar) = area.split_horizontally(x1 + 1);
            self.bar(&bar, px, (y0, y1), scale)?;
        }
        Ok(())
    }

    /// `values` sampled at the pixel centres of a `w × h` image (nearest node, periodic).
    fn image(&self, values: &[f64], (w, h): (u32, u32), scale: &Axis) -> Vec<u8> {
        let (n0, n1) = self.n;
        let span = scale.hi - scale.lo;
        let mut buf = Vec::with_capacity((w * h * 3) as usize);
        for j in 0..h {
            let fy = 1.0 - (j as f64 + 0.5) / h as f64;
            let i1 = ((fy * n1 as f64).round() as usize) % n1.max(1);
            for i in 0..w {
                let fx = (i as f64 + 0.5) / w as f64;
                let i0 = ((fx * n0 as f64).round() as usize) % n0.max(1);
                let v = values.get(i0 * n1 + i1).copied().unwrap_or(f64::NAN);
                let c = colormap((v - scale.lo) / span);
                buf.extend_from_slice(&[c.0, c.1, c.2]);
            }
        }
        buf
    }

    /// The colour bar from `top` to `bottom` (pixels of `area`), with its axis.
    fn bar<DB: Backend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        px: Px,
        (top, bottom): (i32, i32),
        scale: &Axis,
    ) -> PlotResult {
        let x0 = px.px(BAR_GAP);
        let x1 = x0 + px.px(BAR_W);
        let (w, h) = ((x1 - x0).max(1) as u32, (bottom - top).max(1) as u32);
        let mut buf = Vec::with_capacity((w * h * 3) as usize);
        for j in 0..h {
            let c = colormap(1.0 - (j as f64 + 0.5) / h as f64);
            for _ in 0..w {
                buf.extend_from_slice(&[c.0, c.1, c.2]);
            }
        }
        if let Some(e) = BitMapElement::with_owned_buffer((x0, top), (w, h), buf) {
            area.draw(&e)?;
        }
        area.draw(&Rectangle::new([(x0, top), (x1, bottom)], BLACK.stroke_width(px.upx(0.8))))?;
        let span = scale.hi - scale.lo;
        let to_px = |v: f64| bottom - ((v - scale.lo) / span * (bottom - top) as f64).round() as i32;
        axes::right_axis(area, px, (x1, &to_px), scale, &self.what)
    }
}

impl Figure for Maps {
    fn size(&self) -> (u32, u32) {
        let l = self.layout();
        let bar = if self.per_panel { 0 } else { l.bar_col };
        (l.cell.0 * l.cols as u32 + bar, l.title_h + l.cell.1 * l.rows as u32)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult {
        let lay = self.layout();
        let (w, _) = root.dim_in_pixel();
        let tf = px.font(TITLE_PT);
        text(root, &self.title, &tf, (w as i32 / 2, px.px(6.0)), (HPos::Center, VPos::Top))?;
        let (_, body) = root.split_vertically(px.px(lay.title_h as f64));
        let (grid, bar) = body.split_horizontally(px.px((lay.cell.0 * lay.cols as u32) as f64));
        let cells = grid.split_evenly((lay.rows, lay.cols));
        for (k, cell) in cells.iter().enumerate().take(self.panels.len()) {
            self.panel(cell, px, &lay, k)?;
        }
        if self.per_panel {
            return Ok(());
        }
        let top = px.px(lay.margins.top);
        let bottom = px.px((lay.rows as u32 - 1) as f64 * lay.cell.1 as f64 + lay.margins.top + lay.plot.1);
        self.bar(&bar, px, (top, bottom), &lay.scales[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_have_at_most_four_columns_and_no_empty_row() {
        assert_eq!(grid_shape(1), (1, 1));
        assert_eq!(grid_shape(4), (4, 1));
        assert_eq!(grid_shape(5), (3, 2));
        assert_eq!(grid_shape(7), (4, 2));
        assert_eq!(grid_shape(9), (3, 3), "Fig 11's nine loops");
        assert_eq!(grid_shape(10), (4, 3));
        assert_eq!(grid_shape(0), (1, 1));
        for n in 1..40 {
            let (c, r) = grid_shape(n);
            assert!(c <= MAX_COLS && c * r >= n && c * (r - 1) < n, "{n}: {c} x {r}");
            assert!(c * r - n < r, "{n}: {c} x {r} leaves a column empty");
        }
    }

    #[test]
    fn plots_keep_the_domain_aspect() {
        let (w, h) = plot_size((2.0, 1.0), 200.0);
        assert!((w / h - 2.0).abs() < 1e-12);
        let (w, h) = plot_size((1.0, 1.0), 200.0);
        assert_eq!((w, h), (200.0, 200.0));
    }

    #[test]
    fn colormap_ends_and_bad_values() {
        assert_eq!(colormap(0.0), RGBColor(68, 1, 84));
        assert_eq!(colormap(1.0), RGBColor(253, 231, 37));
        assert_eq!(colormap(f64::NAN), RGBColor(200, 200, 200));
    }
}
