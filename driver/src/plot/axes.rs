//! Panels with axes: the room the tick labels, axis labels and title need (measured from
//! the text, so nothing overlaps), the plotting area, grid lines, the frame, ticks and labels.
//!
//! Layout is in points (f64); drawing converts with [`Px`]. A panel is
//! `left | plot | right` across and `top | plot | bottom` down.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::canvas::{text, Backend, PlotResult, Px};
use super::ticks::Axis;

/// Font sizes (points).
pub const TITLE_PT: f64 = 14.0;
pub const DESC_PT: f64 = 13.0;
pub const TICK_PT: f64 = 11.0;
/// Tick mark length and the gaps between decorations (points).
const TICK_LEN: f64 = 4.0;
const GAP: f64 = 4.0;

/// Width of `s` at `pt` points, in points (measured at a fine scale).
pub fn text_w(s: &str, pt: f64) -> f64 {
    Px(16).text_w(s, pt) as f64 / 16.0
}

/// Line height of text at `pt` points, in points.
pub fn text_h(pt: f64) -> f64 {
    1.2 * pt
}

/// The widest of `labels` at `pt` points.
pub fn max_w(labels: &[String], pt: f64) -> f64 {
    labels.iter().map(|l| text_w(l, pt)).fold(0.0, f64::max)
}

/// The margins round a plotting area (points).
#[derive(Clone, Copy, Debug, Default)]
pub struct Margins {
    pub left: f64,
    pub right: f64,
    pub top: f64,
    pub bottom: f64,
}

/// One panel's axes and text.
pub struct Axes<'a> {
    pub x: &'a Axis,
    pub y: &'a Axis,
    pub xlabel: &'a str,
    pub ylabel: &'a str,
    pub title: &'a str,
}

impl Axes<'_> {
    /// The margins the decorations need: the y tick labels and the rotated y label on the
    /// left, the x tick labels and x label below, the title on top, and room on the right
    /// for half the last x tick label.
    pub fn margins(&self) -> Margins {
        let ylab = if self.ylabel.is_empty() { 0.0 } else { text_h(DESC_PT) + GAP };
        let xlab = if self.xlabel.is_empty() { 0.0 } else { text_h(DESC_PT) + GAP };
        let title = if self.title.is_empty() { 0.5 * text_h(TICK_PT) } else { text_h(TITLE_PT) + 2.0 * GAP };
        let last_x = self.x.labels.last().map_or(0.0, |l| 0.5 * text_w(l, TICK_PT));
        Margins {
            left: GAP + ylab + max_w(&self.y.labels, TICK_PT) + GAP + TICK_LEN,
            right: last_x.max(GAP) + GAP,
            top: title,
            bottom: TICK_LEN + GAP + text_h(TICK_PT) + xlab + GAP,
        }
    }
}

pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The chart whose plotting area is `area` less `m`, spanning the axes' ranges.
pub fn build<'a, DB: Backend>(
    area: &'a DrawingArea<DB, Shift>,
    px: Px,
    m: &Margins,
    x: &Axis,
    y: &Axis,
) -> Result<Chart<'a, DB>, Box<dyn std::error::Error>> {
    let (w, h) = area.dim_in_pixel();
    // Keep at least a pixel of plotting area whatever the margins.
    let l = px.px(m.left).min(w as i32 - 2).max(0);
    let r = px.px(m.right).min(w as i32 - 2 - l).max(0);
    let t = px.px(m.top).min(h as i32 - 2).max(0);
    let b = px.px(m.bottom).min(h as i32 - 2 - t).max(0);
    let chart = ChartBuilder::on(area)
        .margin_left(l)
        .margin_right(r)
        .margin_top(t)
        .margin_bottom(b)
        .build_cartesian_2d(x.lo..x.hi, y.lo..y.hi)?;
    Ok(chart)
}

/// The plotting area's pixel rectangle relative to `area`: (x0, y0, x1, y1).
pub fn plot_rect<DB: Backend>(area: &DrawingArea<DB, Shift>, chart: &Chart<'_, DB>) -> (i32, i32, i32, i32) {
    let (bx, by) = area.get_base_pixel();
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    (xr.start - bx, yr.start - by, xr.end - 1 - bx, yr.end - 1 - by)
}

/// Light grid lines at the ticks (draw before the data).
pub fn grid<DB: Backend>(chart: &Chart<'_, DB>, px: Px, x: &Axis, y: &Axis) -> PlotResult {
    let style = RGBColor(0, 0, 0).mix(0.12).stroke_width(px.upx(0.5));
    let pa = chart.plotting_area();
    for &t in &x.ticks {
        pa.draw(&PathElement::new(vec![(t, y.lo), (t, y.hi)], style))?;
    }
    for &t in &y.ticks {
        pa.draw(&PathElement::new(vec![(x.lo, t), (x.hi, t)], style))?;
    }
    Ok(())
}

/// The frame, ticks, tick labels, axis labels and title (draw after the data).
pub fn decorate<DB: Backend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart<'_, DB>,
    px: Px,
    a: &Axes,
) -> PlotResult {
    let (x0, y0, x1, y1) = plot_rect(area, chart);
    let line = BLACK.stroke_width(px.upx(0.8));
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], line))?;
    let tick = px.px(TICK_LEN);
    let gap = px.px(GAP);
    let font = px.font(TICK_PT);
    let to_px = |xv: f64, yv: f64| {
        let (bx, by) = area.get_base_pixel();
        let (u, v) = chart.backend_coord(&(xv, yv));
        (u - bx, v - by)
    };
    // A label that would touch the previous one is left out (its tick stays).
    let mut last = i32::MIN;
    for (t, l) in a.x.ticks.iter().zip(&a.x.labels) {
        let (u, _) = to_px(*t, a.y.lo);
        area.draw(&PathElement::new(vec![(u, y1), (u, y1 + tick)], line))?;
        let half = px.text_w(l, TICK_PT) / 2;
        if u - half > last + gap {
            text(area, l, &font, (u, y1 + tick + gap), (HPos::Center, VPos::Top))?;
            last = u + half;
        }
    }
    let mut last = i32::MAX;
    for (t, l) in a.y.ticks.iter().zip(&a.y.labels) {
        let (_, v) = to_px(a.x.lo, *t);
        area.draw(&PathElement::new(vec![(x0 - tick, v), (x0, v)], line))?;
        if v + px.text_h(TICK_PT) / 2 < last {
            text(area, l, &font, (x0 - tick - gap, v), (HPos::Right, VPos::Center))?;
            last = v - px.text_h(TICK_PT) / 2;
        }
    }
    let desc = px.font(DESC_PT);
    if !a.xlabel.is_empty() {
        let yl = y1 + tick + gap + px.text_h(TICK_PT) + gap;
        text(area, a.xlabel, &desc, ((x0 + x1) / 2, yl), (HPos::Center, VPos::Top))?;
    }
    if !a.ylabel.is_empty() {
        let wl = px.px(max_w(&a.y.labels, TICK_PT));
        let xl = x0 - tick - gap - wl - gap - px.text_h(DESC_PT);
        let rot = desc.transform(FontTransform::Rotate270);
        text(area, a.ylabel, &rot, (xl.max(0), (y0 + y1) / 2), (HPos::Center, VPos::Top))?;
    }
    if !a.title.is_empty() {
        let tf = px.font(TITLE_PT);
        text(area, a.title, &tf, ((x0 + x1) / 2, y0 - gap), (HPos::Center, VPos::Bottom))?;
    }
    Ok(())
}

/// A right-hand axis (colour bars): ticks and labels to the right of `x1`, label beyond.
pub fn right_axis<DB: Backend>(
    area: &DrawingArea<DB, Shift>,
    px: Px,
    (x1, to_px): (i32, &dyn Fn(f64) -> i32),
    y: &Axis,
    ylabel: &str,
) -> PlotResult {
    let line = BLACK.stroke_width(px.upx(0.8));
    let (tick, gap) = (px.px(TICK_LEN), px.px(GAP));
    let font = px.font(TICK_PT);
    let mut v_range = (i32::MAX, i32::MIN);
    for (t, l) in y.ticks.iter().zip(&y.labels) {
        let v = to_px(*t);
        v_range = (v_range.0.min(v), v_range.1.max(v));
        area.draw(&PathElement::new(vec![(x1, v), (x1 + tick, v)], line))?;
        text(area, l, &font, (x1 + tick + gap, v), (HPos::Left, VPos::Center))?;
    }
    if !ylabel.is_empty() {
        // Read from bottom to top, as the left axis's label is.
        let xl = x1 + tick + gap + px.px(max_w(&y.labels, TICK_PT)) + gap + px.text_h(DESC_PT);
        let mid = (to_px(y.lo) + to_px(y.hi)) / 2;
        let rot = px.font(DESC_PT).transform(FontTransform::Rotate270);
        text(area, ylabel, &rot, (xl, mid), (HPos::Center, VPos::Top))?;
    }
    Ok(())
}

/// Width a right-hand axis needs beyond the bar (points).
pub fn right_axis_width(y: &Axis, ylabel: &str) -> f64 {
    let lab = if ylabel.is_empty() { 0.0 } else { text_h(DESC_PT) + GAP };
    TICK_LEN + GAP + max_w(&y.labels, TICK_PT) + GAP + lab + GAP
}
