//! Curves in the plane (the material loop and its line elements, Figs 11, 12): panels of
//! equal x and y scale (a circle is drawn as a circle), at most four a row.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{self, text_h, Axes, Margins, TITLE_PT};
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
}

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
        (text_h(TITLE_PT) + 12.0).ceil() as u32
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
