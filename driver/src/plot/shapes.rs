//! Curves in the plane (the material loop and its line elements, Figs 11, 12): panels of
//! equal x and y scale (a circle is drawn as a circle), at most four a row.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{self, text_h, text_w, Axes, Margins, TITLE_PT};
use super::canvas::{text, Backend, Figure, PlotResult, Px};
use super::lines::color;
use super::maps::grid_shape;
use super::ticks::{self, Axis};

/// A segment from `a` to `b` in palette colour `c`.
pub type Segment = ((f64, f64), (f64, f64), usize);

/// One panel: closed curves, segments and dots.
#[derive(Default)]
pub struct Shape {
    pub caption: String,
    pub closed: Vec<Vec<(f64, f64)>>,
    pub segments: Vec<Segment>,
    pub dots: Vec<(f64, f64)>,
}

impl Shape {
    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let seg = self.segments.iter().flat_map(|s| [s.0, s.1]);
        self.closed.iter().flatten().copied().chain(seg).chain(self.dots.iter().copied())
    }
}

/// Panels of shapes; `shared`: one range for all panels (else each its own).
pub struct Shapes {
    pub title: String,
    pub panels: Vec<Shape>,
    pub shared: bool,
    /// Plot side (points).
    pub side: f64,
    /// A key under the title: what the dots and segments are.
    pub key: Vec<(KeyMark, String)>,
}

/// How a key entry is drawn.
#[derive(Clone, Debug)]
pub enum KeyMark {
    /// A black dot (the panels' `dots`).
    Dot,
    /// Short segments in these palette colours, side by side (the panels' `segments`).
    Segments(Vec<usize>),
}

const KEY_PT: f64 = 11.0;

/// Equal-scale axes round `pts`: the same span on x and y, 8 % beyond the data.
pub fn square_axes(pts: &[(f64, f64)]) -> (Axis, Axis) {
    let ex = ticks::extent(pts.iter().map(|p| p.0));
    let ey = ticks::extent(pts.iter().map(|p| p.1));
    let (Some(ex), Some(ey)) = (ex, ey) else {
        return (ticks::linear(None, false), ticks::linear(None, false));
    };
    let mut half = 0.54 * (ex.1 - ex.0).max(ey.1 - ey.0);
    if half <= 0.0 || !half.is_finite() {
        half = if ex.0.abs().max(ey.0.abs()) > 0.0 { 0.1 * ex.0.abs().max(ey.0.abs()) } else { 1.0 };
    }
    let (cx, cy) = (0.5 * (ex.0 + ex.1), 0.5 * (ey.0 + ey.1));
    (ticks::linear(Some((cx - half, cx + half)), false), ticks::linear(Some((cy - half, cy + half)), false))
}

impl Shapes {
    fn axes_of(&self) -> Vec<(Axis, Axis)> {
        if self.shared {
            let a = square_axes(&self.panels.iter().flat_map(|p| p.points()).collect::<Vec<_>>());
            vec![a; self.panels.len()]
        } else {
            self.panels.iter().map(|p| square_axes(&p.points().collect::<Vec<_>>())).collect()
        }
    }

    /// The margins that fit every panel's labels.
    fn margins(&self, axes: &[(Axis, Axis)]) -> Margins {
        let mut m = Margins::default();
        for (p, (x, y)) in self.panels.iter().zip(axes) {
            let a = Axes { x, y, xlabel: "x", ylabel: "y", title: &p.caption }.margins();
            m = Margins {
                left: m.left.max(a.left),
                right: m.right.max(a.right),
                top: m.top.max(a.top),
                bottom: m.bottom.max(a.bottom),
            };
        }
        m
    }

    fn cell(&self, m: &Margins) -> (u32, u32) {
        ((m.left + self.side + m.right).ceil() as u32, (m.top + self.side + m.bottom).ceil() as u32)
    }

    fn title_h(&self) -> u32 {
        let key = if self.key.is_empty() { 0.0 } else { text_h(KEY_PT) + 6.0 };
        (text_h(TITLE_PT) + 12.0 + key).ceil() as u32
    }

    /// The key, centred on one row at `y` (pixels) under the title.
    fn draw_key<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px, y: i32) -> PlotResult {
        const SWATCH: f64 = 26.0;
        const GAP: f64 = 8.0;
        let width = |label: &str| SWATCH + GAP + text_w(label, KEY_PT);
        let total: f64 =
            self.key.iter().map(|(_, l)| width(l)).sum::<f64>() + 3.0 * GAP * (self.key.len() - 1) as f64;
        let (w, _) = root.dim_in_pixel();
        let mut x = w as f64 / px.0 as f64 / 2.0 - total / 2.0;
        let font = px.font(KEY_PT);
        for (mark, label) in &self.key {
            let mid = y + px.text_h(KEY_PT) / 2;
            match mark {
                KeyMark::Dot => {
                    root.draw(&Circle::new((px.px(x + SWATCH / 2.0), mid), px.px(1.5), BLACK.filled()))?;
                }
                KeyMark::Segments(colors) => {
                    let step = SWATCH / colors.len().max(1) as f64;
                    for (k, &c) in colors.iter().enumerate() {
                        let (a, b) =
                            (px.px(x + k as f64 * step + 1.0), px.px(x + (k + 1) as f64 * step - 1.0));
                        root.draw(&PathElement::new(
                            vec![(a, mid), (b, mid)],
                            color(c).stroke_width(px.upx(1.5)),
                        ))?;
                    }
                }
            }
            text(root, label, &font, (px.px(x + SWATCH + GAP), mid), (HPos::Left, VPos::Center))?;
            x += width(label) + 3.0 * GAP;
        }
        Ok(())
    }

    fn panel<DB: Backend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        px: Px,
        s: &Shape,
        (x, y): &(Axis, Axis),
        m: &Margins,
    ) -> PlotResult {
        let (cw, ch) = self.cell(m);
        let mut m = *m;
        m.right = cw as f64 - m.left - self.side;
        m.bottom = ch as f64 - m.top - self.side;
        let chart = axes::build(area, px, &m, x, y)?;
        axes::grid(&chart, px, x, y)?;
        let pa = chart.plotting_area();
        let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
        for c in &s.closed {
            let mut pts: Vec<(f64, f64)> = c.iter().copied().filter(ok).collect();
            if let Some(&f) = pts.first() {
                pts.push(f);
            }
            pa.draw(&PathElement::new(pts, color(0).stroke_width(px.upx(1.5))))?;
        }
        for &(a, b, c) in s.segments.iter().filter(|s| ok(&s.0) && ok(&s.1)) {
            pa.draw(&PathElement::new(vec![a, b], color(c).stroke_width(px.upx(1.5))))?;
        }
        for &d in s.dots.iter().filter(|d| ok(d)) {
            pa.draw(&Circle::new(d, px.px(1.5), BLACK.filled()))?;
        }
        axes::decorate(area, &chart, px, &Axes { x, y, xlabel: "x", ylabel: "y", title: &s.caption })
    }
}

impl Figure for Shapes {
    fn size(&self) -> (u32, u32) {
        let m = self.margins(&self.axes_of());
        let (cw, ch) = self.cell(&m);
        let (cols, rows) = grid_shape(self.panels.len());
        (cw * cols as u32, self.title_h() + ch * rows as u32)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult {
        let axes = self.axes_of();
        let m = self.margins(&axes);
        let (cw, ch) = self.cell(&m);
        let (cols, rows) = grid_shape(self.panels.len());
        let (w, _) = root.dim_in_pixel();
        text(root, &self.title, &px.font(TITLE_PT), (w as i32 / 2, px.px(6.0)), (HPos::Center, VPos::Top))?;
        if !self.key.is_empty() {
            self.draw_key(root, px, px.px(6.0 + text_h(TITLE_PT) + 6.0))?;
        }
        let (_, body) = root.split_vertically(px.px(self.title_h() as f64));
        let (grid, _) = body.split_vertically(px.px((ch * rows as u32) as f64));
        let (grid, _) = grid.split_horizontally(px.px((cw * cols as u32) as f64));
        for ((s, a), cell) in self.panels.iter().zip(&axes).zip(grid.split_evenly((rows, cols))) {
            self.panel(&cell, px, s, a, &m)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_axes_have_equal_spans() {
        let pts = [(0.0, 0.0), (2.0, 0.5)];
        let (x, y) = square_axes(&pts);
        assert!(((x.hi - x.lo) - (y.hi - y.lo)).abs() < 1e-12);
        assert!(x.lo < 0.0 && x.hi > 2.0);
        let (x, _) = square_axes(&[]);
        assert!(x.ticks.len() >= 3);
    }
}
