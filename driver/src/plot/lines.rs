//! Line (and marker) charts: one or more panels stacked vertically, each with its own axes,
//! and a legend placed in the panel corner that covers the fewest data points, or outside on
//! the right when every corner would cover some.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::axes::{self, text_h, text_w, Axes, Margins};
use super::canvas::{text, Backend, Figure, PlotResult, Px};
use super::ticks::{self, Axis};

const LEGEND_PT: f64 = 11.0;
const SWATCH: f64 = 22.0;
const PAD: f64 = 6.0;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    Solid,
    Dashed,
    Dots,
}

/// One series: label (empty: not in the legend), points, colour, mark.
#[derive(Clone, Debug)]
pub struct Line {
    pub label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub color: RGBColor,
    pub mark: Mark,
}

impl Line {
    pub fn new(label: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>, color: RGBColor) -> Self {
        Self { label: label.into(), xs, ys, color, mark: Mark::Solid }
    }
    pub fn mark(mut self, mark: Mark) -> Self {
        self.mark = mark;
        self
    }
}

/// One panel of lines.
pub struct Panel {
    pub title: String,
    pub xlabel: String,
    pub ylabel: String,
    pub lines: Vec<Line>,
    /// Logarithmic axes (points with a coordinate ≤ 0 are left out).
    pub log: (bool, bool),
    /// The x axis ends at the data (time, space) rather than 5 % beyond.
    pub x_tight: bool,
    /// A legend when the lines need one (off: a panel below one whose legend names the same
    /// lines).
    pub legend: bool,
    /// x ticks at these values instead of round ones (a sweep's few runs: a tick at each).
    pub x_ticks_at: Vec<f64>,
}

impl Panel {
    pub fn new(title: impl Into<String>, xlabel: &str, ylabel: &str, lines: Vec<Line>) -> Self {
        let (title, xlabel, ylabel) = (title.into(), xlabel.to_string(), ylabel.to_string());
        Self {
            title,
            xlabel,
            ylabel,
            lines,
            log: (false, false),
            x_tight: true,
            legend: true,
            x_ticks_at: Vec::new(),
        }
    }

    /// Without a legend.
    pub fn no_legend(mut self) -> Self {
        self.legend = false;
        self
    }

    /// The plotted (finite, log-transformed where asked) points of each line.
    fn points(&self) -> Vec<Vec<(f64, f64)>> {
        let tf = |v: f64, log: bool| {
            if log {
                if v > 0.0 {
                    v.log10()
                } else {
                    f64::NAN
                }
            } else {
                v
            }
        };
        self.lines
            .iter()
            .map(|l| {
                l.xs.iter()
                    .zip(&l.ys)
                    .map(|(&x, &y)| (tf(x, self.log.0), tf(y, self.log.1)))
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect()
            })
            .collect()
    }

    fn axes(&self, pts: &[Vec<(f64, f64)>]) -> (Axis, Axis) {
        let ex = ticks::extent(pts.iter().flatten().map(|p| p.0));
        let ey = ticks::extent(pts.iter().flatten().map(|p| p.1));
        let un = |e: Option<(f64, f64)>| e.map(|(a, b)| (10f64.powf(a), 10f64.powf(b)));
        let mut x = if self.log.0 { ticks::log(un(ex)) } else { ticks::linear(ex, !self.x_tight) };
        let mut at: Vec<f64> =
            self.x_ticks_at.iter().copied().filter(|&v| v.is_finite() && (!self.log.0 || v > 0.0)).collect();
        // Ascending (the axis draws labels left to right, leaving out one that would touch).
        at.sort_by(f64::total_cmp);
        at.dedup();
        if !at.is_empty() {
            x.labels = at.iter().map(|&v| crate::outputs::approx(v)).collect();
            x.ticks = at.iter().map(|&v| if self.log.0 { v.log10() } else { v }).collect();
        }
        let y = if self.log.1 { ticks::log(un(ey)) } else { ticks::linear(ey, true) };
        (x, y)
    }

    /// The legend for a plot `max_h` points tall, or None when no line needs one (a single
    /// line: the axis label says what it is). Entries that do not fit are summed up in a
    /// last row.
    fn legend(&self, max_h: f64) -> Option<Legend> {
        let labelled: Vec<&Line> = self.lines.iter().filter(|l| !l.label.is_empty()).collect();
        if !self.legend || labelled.is_empty() || (labelled.len() == 1 && self.lines.len() == 1) {
            return None;
        }
        let row = text_h(LEGEND_PT);
        let fit = (((max_h - 2.0 * PAD) / row).floor() as usize).max(1);
        let (shown, more) =
            if labelled.len() > fit { (fit.saturating_sub(1).max(1), true) } else { (labelled.len(), false) };
        let more = more.then(|| format!("… and {} more", labelled.len() - shown));
        let w =
            labelled[..shown].iter().map(|l| SWATCH + PAD + text_w(&l.label, LEGEND_PT)).fold(0.0, f64::max);
        let w = more.as_ref().map_or(w, |m| w.max(text_w(m, LEGEND_PT)));
        let rows = shown + usize::from(more.is_some());
        Some(Legend { size: (PAD * 2.0 + w, PAD * 2.0 + row * rows as f64), at: None, shown, more })
    }

    /// The layout of this panel in an area of `size` points with at least margins `base`
    /// and `legend_col` points reserved on the right for an outside legend.
    fn plan(&self, size: (f64, f64), base: &Margins, legend_col: f64) -> Plan {
        let pts = self.points();
        let (x, y) = self.axes(&pts);
        let mut m = *base;
        m.right += legend_col;
        let rect = (m.left, m.top, size.0 - m.right, size.1 - m.bottom);
        let legend = self.legend(rect.3 - rect.1).map(|mut l| {
            let (sx, sy) = ((rect.2 - rect.0) / (x.hi - x.lo), (rect.3 - rect.1) / (y.hi - y.lo));
            let to_pt = |p: &(f64, f64)| (rect.0 + (p.0 - x.lo) * sx, rect.3 - (p.1 - y.lo) * sy);
            l.at = emptiest_corner(rect, l.size, PAD, &pts, &to_pt);
            l
        });
        Plan { x, y, pts, m, legend }
    }

    fn margins(&self) -> Margins {
        let pts = self.points();
        let (x, y) = self.axes(&pts);
        Axes { x: &x, y: &y, xlabel: &self.xlabel, ylabel: &self.ylabel, title: &self.title }.margins()
    }

    /// Draw into `area` as planned.
    fn draw<DB: Backend>(&self, area: &DrawingArea<DB, Shift>, px: Px, plan: &Plan) -> PlotResult {
        let Plan { x, y, pts, m, legend } = plan;
        let a = Axes { x, y, xlabel: &self.xlabel, ylabel: &self.ylabel, title: &self.title };
        let chart = axes::build(area, px, m, x, y)?;
        axes::grid(&chart, px, x, y)?;
        for (line, p) in self.lines.iter().zip(pts) {
            draw_line(&chart, px, line, p)?;
        }
        axes::decorate(area, &chart, px, &a)?;
        if let Some(l) = legend {
            let (_, y0, x1, _) = axes::plot_rect(area, &chart);
            let at = l.at.map_or((x1 + px.px(PAD), y0), |c| (px.px(c.0), px.px(c.1)));
            draw_legend(area, px, at, l, &self.lines)?;
        }
        Ok(())
    }
}

/// A point or a size in points.
type Pt = (f64, f64);

/// A panel's axes, plotted points, margins and legend, in points.
struct Plan {
    x: Axis,
    y: Axis,
    pts: Vec<Vec<Pt>>,
    m: Margins,
    legend: Option<Legend>,
}

/// A legend: its size, its top-left corner inside the plot (None: outside on the right),
/// how many labelled lines it lists, and the summary row of those left out.
struct Legend {
    size: Pt,
    at: Option<Pt>,
    shown: usize,
    more: Option<String>,
}

fn draw_line<DB: Backend>(chart: &axes::Chart<'_, DB>, px: Px, line: &Line, p: &[(f64, f64)]) -> PlotResult {
    let width = px.upx(1.5);
    let style = line.color.stroke_width(width);
    let pa = chart.plotting_area();
    match line.mark {
        Mark::Solid => {
            let (columns, _) = pa.dim_in_pixel();
            if p.len() > columns as usize {
                let band = envelope(
                    p,
                    columns.max(1) as usize,
                    chart.x_range(),
                    chart.y_range(),
                    pa.dim_in_pixel(),
                    width,
                );
                pa.draw(&Polygon::new(band, line.color.filled()))?;
            } else {
                // Segment by segment, with round joins: a wide polyline's mitred joins reach
                // far beyond a sharp turn (a series that oscillates every step drew spikes
                // across the title and ticks of the PNG).
                for w in p.windows(2) {
                    pa.draw(&PathElement::new(vec![w[0], w[1]], style))?;
                }
                if width > 1 {
                    for &q in p.iter().skip(1).take(p.len().saturating_sub(2)) {
                        pa.draw(&Circle::new(q, width / 2, line.color.filled()))?;
                    }
                }
            }
        }
        Mark::Dashed => {
            let dash = DashedLineSeries::new(p.iter().copied(), px.px(6.0), px.px(4.0), style);
            for e in dash {
                pa.draw(&e)?;
            }
        }
        Mark::Dots => {
            for &q in p {
                pa.draw(&Circle::new(q, px.px(3.5), line.color.filled()))?;
            }
        }
    }
    Ok(())
}

/// A series denser than the plot's pixel columns, as the polygon it covers: in each of
/// `columns` columns the smallest and the largest value there (and the segments crossing it),
/// widened to at least the line's `width` pixels, upper edge left to right then lower edge
/// back. A smooth curve draws as a line of that width; one that oscillates every step draws
/// as the band it fills, with its envelope exact to a pixel.
fn envelope(
    p: &[(f64, f64)],
    columns: usize,
    xr: std::ops::Range<f64>,
    yr: std::ops::Range<f64>,
    (_, h): (u32, u32),
    width: u32,
) -> Vec<(f64, f64)> {
    let span = (xr.end - xr.start).max(f64::MIN_POSITIVE);
    let col = |x: f64| (((x - xr.start) / span * columns as f64).floor().max(0.0) as usize).min(columns - 1);
    let mut lo = vec![f64::INFINITY; columns];
    let mut hi = vec![f64::NEG_INFINITY; columns];
    let mut put = |c: usize, y: f64| {
        lo[c] = lo[c].min(y);
        hi[c] = hi[c].max(y);
    };
    for (k, &(x, y)) in p.iter().enumerate() {
        let c = col(x);
        put(c, y);
        // The segment to the next point covers the columns between them.
        if let Some(&(x1, y1)) = p.get(k + 1) {
            let c1 = col(x1);
            let (a, b) = (c.min(c1), c.max(c1));
            for m in a + 1..b {
                let xm = xr.start + (m as f64 + 0.5) / columns as f64 * span;
                let f = if x1 != x { ((xm - x) / (x1 - x)).clamp(0.0, 1.0) } else { 0.0 };
                put(m, y + f * (y1 - y));
            }
        }
    }
    let half = 0.5 * width as f64 * (yr.end - yr.start) / h.max(1) as f64;
    let x_of = |c: usize| xr.start + (c as f64 + 0.5) / columns as f64 * span;
    let filled: Vec<usize> = (0..columns).filter(|&c| lo[c] <= hi[c]).collect();
    let clamp = |y: f64| y.clamp(yr.start, yr.end);
    let mut band: Vec<(f64, f64)> = filled.iter().map(|&c| (x_of(c), clamp(hi[c] + half))).collect();
    band.extend(filled.iter().rev().map(|&c| (x_of(c), clamp(lo[c] - half))));
    band
}

/// The top-left corner of a legend box of `size` in the corner of `rect` (inset by
/// `inset`) that holds no data point nor segment sample; None when each corner holds some.
fn emptiest_corner(
    rect: (f64, f64, f64, f64),
    size: (f64, f64),
    inset: f64,
    pts: &[Vec<Pt>],
    to_pt: &dyn Fn(&Pt) -> Pt,
) -> Option<Pt> {
    let (x0, y0, x1, y1) = rect;
    let (w, h) = size;
    if w + 2.0 * inset > x1 - x0 || h + 2.0 * inset > y1 - y0 {
        return None;
    }
    let corners = [
        (x1 - inset - w, y0 + inset),
        (x0 + inset, y0 + inset),
        (x1 - inset - w, y1 - inset - h),
        (x0 + inset, y1 - inset - h),
    ];
    let mut hit = [false; 4];
    let mut test = |(u, v): (f64, f64)| {
        for (c, &(cx, cy)) in corners.iter().enumerate() {
            hit[c] |= u >= cx - inset && u <= cx + w + inset && v >= cy - inset && v <= cy + h + inset;
        }
    };
    for line in pts {
        let p: Vec<(f64, f64)> = line.iter().map(to_pt).collect();
        // Sample each segment, so that a line crossing a corner counts between its points.
        for s in p.windows(2) {
            let (a, b) = (s[0], s[1]);
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 2.0).clamp(1.0, 200.0) as usize;
            (0..n).for_each(|k| {
                let f = k as f64 / n as f64;
                test((a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f));
            });
        }
        if let Some(&q) = p.last() {
            test(q);
        }
    }
    (0..4).find(|&c| !hit[c]).map(|c| corners[c])
}

fn draw_legend<DB: Backend>(
    area: &DrawingArea<DB, Shift>,
    px: Px,
    (lx, ly): (i32, i32),
    legend: &Legend,
    lines: &[Line],
) -> PlotResult {
    let (pw, ph) = (px.px(legend.size.0), px.px(legend.size.1));
    area.draw(&Rectangle::new([(lx, ly), (lx + pw, ly + ph)], WHITE.mix(0.9).filled()))?;
    area.draw(&Rectangle::new(
        [(lx, ly), (lx + pw, ly + ph)],
        RGBColor(120, 120, 120).stroke_width(px.upx(0.6)),
    ))?;
    let font = px.font(LEGEND_PT);
    let row = text_h(LEGEND_PT);
    let cy = |k: usize| ly + px.px(PAD + row * (k as f64 + 0.5));
    for (k, l) in lines.iter().filter(|l| !l.label.is_empty()).take(legend.shown).enumerate() {
        let cy = cy(k);
        let (sx0, sx1) = (lx + px.px(PAD), lx + px.px(PAD + SWATCH));
        let style = l.color.stroke_width(px.upx(1.5));
        match l.mark {
            Mark::Solid => area.draw(&PathElement::new(vec![(sx0, cy), (sx1, cy)], style))?,
            Mark::Dashed => {
                let mid = (sx0 + sx1) / 2;
                let g = px.px(2.0);
                area.draw(&PathElement::new(vec![(sx0, cy), (mid - g, cy)], style))?;
                area.draw(&PathElement::new(vec![(mid + g, cy), (sx1, cy)], style))?;
            }
            Mark::Dots => area.draw(&Circle::new(((sx0 + sx1) / 2, cy), px.px(3.5), l.color.filled()))?,
        }
        text(area, &l.label, &font, (sx1 + px.px(PAD), cy), (HPos::Left, VPos::Center))?;
    }
    if let Some(m) = &legend.more {
        text(area, m, &font, (lx + px.px(PAD), cy(legend.shown)), (HPos::Left, VPos::Center))?;
    }
    Ok(())
}

/// Panels stacked vertically, each `panel_h` points tall, `width` points wide, their plot
/// areas aligned; an outside legend gets a column on the right of every panel.
pub struct Stack {
    pub panels: Vec<Panel>,
    pub width: u32,
    pub panel_h: u32,
}

impl Stack {
    fn plans(&self) -> Vec<Plan> {
        let size = (self.width as f64, self.panel_h as f64);
        let own: Vec<Margins> = self.panels.iter().map(Panel::margins).collect();
        let (left, right) = own.iter().fold((0.0f64, 0.0f64), |(l, r), m| (l.max(m.left), r.max(m.right)));
        let base = |m: &Margins| Margins { left, right, ..*m };
        let mut col = 0.0;
        for _ in 0..3 {
            let plans: Vec<Plan> =
                self.panels.iter().zip(&own).map(|(p, m)| p.plan(size, &base(m), col)).collect();
            let need = plans
                .iter()
                .filter_map(|p| p.legend.as_ref().filter(|l| l.at.is_none()).map(|l| l.size.0 + PAD))
                .fold(0.0, f64::max);
            if need <= col {
                return plans;
            }
            col = need;
        }
        self.panels.iter().zip(&own).map(|(p, m)| p.plan(size, &base(m), col)).collect()
    }
}

impl Figure for Stack {
    fn size(&self) -> (u32, u32) {
        (self.width, self.panel_h * self.panels.len().max(1) as u32)
    }
    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult {
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for ((p, plan), a) in self.panels.iter().zip(self.plans()).zip(&areas) {
            p.draw(a, px, &plan)?;
        }
        Ok(())
    }
}

/// The ten-colour palette (Tableau), by index.
pub fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_legend_is_cut_to_the_plot_height() {
        let lines =
            (0..40).map(|k| Line::new(format!("s{k}"), vec![0.0, 1.0], vec![0.0, k as f64], color(k)));
        let fig =
            Stack { panels: vec![Panel::new("many", "x", "y", lines.collect())], width: 500, panel_h: 300 };
        let plan = &fig.plans()[0];
        let l = plan.legend.as_ref().unwrap();
        assert!(l.shown < 40 && l.more.as_deref() == Some(&*format!("… and {} more", 40 - l.shown)));
        assert!(l.size.1 <= 300.0 - plan.m.top - plan.m.bottom);
        assert!(l.at.is_none(), "a tall legend goes outside");
    }

    #[test]
    fn a_dense_series_draws_as_its_envelope_inside_the_axes() {
        // 10 000 points oscillating every step between 0 and 1 over 100 pixel columns: each
        // column spans [0, 1] widened by half the 2-pixel line width (0.5 % of the axis).
        let p: Vec<(f64, f64)> = (0..10_000).map(|k| (k as f64, (k % 2) as f64)).collect();
        let band = envelope(&p, 100, 0.0..10_000.0, -0.1..1.1, (100, 240), 2);
        assert_eq!(band.len(), 200, "an upper and a lower edge of 100 columns");
        let half = 0.5 * 2.0 * 1.2 / 240.0;
        for (c, &(x, y)) in band[..100].iter().enumerate() {
            assert!((x - (c as f64 + 0.5) * 100.0).abs() < 1e-9);
            assert!((y - (1.0 + half)).abs() < 1e-12, "upper edge {y}");
        }
        assert!(band[100..].iter().all(|&(_, y)| (y + half).abs() < 1e-12), "lower edge");
        // Never beyond the axes, whatever the data.
        let wild: Vec<(f64, f64)> =
            (0..500).map(|k| (k as f64, if k % 2 == 0 { -1e9 } else { 1e9 })).collect();
        let band = envelope(&wild, 50, 0.0..500.0, -1.0..1.0, (50, 100), 9);
        assert!(band.iter().all(|&(_, y)| (-1.0..=1.0).contains(&y)));
        // A smooth curve is a line of the line's width; columns between two far points are
        // filled by the segment joining them.
        let sparse = [(0.0, 0.0), (10.0, 1.0)];
        let band = envelope(&sparse, 10, 0.0..10.0, 0.0..1.0, (10, 100), 2);
        assert_eq!(band.len(), 20);
        for (c, &(_, y)) in band[..10].iter().enumerate().take(9).skip(1) {
            assert!((y - ((c as f64 + 0.5) / 10.0 + 0.01)).abs() < 1e-12, "column {c}: {y}");
        }
    }

    #[test]
    fn the_legend_avoids_corners_with_data() {
        // A line along the top edge: both upper corners hold data, the lower right is free.
        let pts = vec![vec![(0.0, 100.0), (50.0, 100.0), (100.0, 100.0), (100.0, 50.0)]];
        let id = |p: &(f64, f64)| (p.0, 100.0 - p.1);
        let c = emptiest_corner((0.0, 0.0, 100.0, 100.0), (20.0, 10.0), 2.0, &pts, &id);
        assert_eq!(c, Some((78.0, 88.0)));
        // A box too large for the plot goes outside.
        assert_eq!(emptiest_corner((0.0, 0.0, 10.0, 10.0), (20.0, 10.0), 2.0, &pts, &id), None);
    }
}
