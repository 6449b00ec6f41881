//! The shapes figure of a surface match: template, target and the template shot to T,
//! each drawn from two directions (from +z onto the x–y plane, from −y onto the x–z plane)
//! as orthographic views on equal-scale axes in the box's coordinates.
//!
//! A view keeps two axes (across, up) and looks along the third; every face is a filled
//! triangle shaded by Lambert's law, $k = 0.3 + 0.7\max(0, \hat n\cdot\ell)$, with the light
//! $\ell$ from the viewer's upper left, drawn far to near (painter's algorithm; the faces of
//! a closed surface that turn away from the viewer are left out). The matched panel carries
//! the target's outline in black: the target's edges between a face turned towards the
//! viewer and one turned away (and its boundary edges), so the fit can be read off.

use std::collections::HashMap;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use vpm_driver::plot::axes::{self, text_h, Axes, Margins, TITLE_PT};
use vpm_driver::plot::canvas::{text, Backend, Figure, PlotResult, Px};
use vpm_driver::plot::lines::color;
use vpm_driver::plot::shapes::square_axes;
use vpm_driver::plot::ticks::Axis;

use crate::TriangleMesh;

/// One direction of view: the axes kept across and up, and the unit vector towards the
/// viewer.
#[derive(Clone, Copy)]
struct View {
    across: usize,
    up: usize,
    toward: [f64; 3],
    name: &'static str,
}

const VIEWS: [View; 2] = [
    View { across: 0, up: 1, toward: [0.0, 0.0, 1.0], name: "seen from +z" },
    View { across: 0, up: 2, toward: [0.0, -1.0, 0.0], name: "seen from −y" },
];

const AXES: [&str; 3] = ["x", "y", "z"];

/// A surface of the figure: its label, vertices, faces and colour.
pub struct Surface {
    pub label: String,
    pub points: Vec<f64>,
    pub faces: Vec<[usize; 3]>,
    pub color: RGBColor,
}

/// Template, target and matched surfaces, each from both views (a row a view).
pub struct SurfaceFigure {
    pub title: String,
    /// Template, target, matched; the target's outline is drawn on the last.
    pub surfaces: [Surface; 3],
    /// Plot side (points).
    pub side: f64,
}

fn at(x: &[f64], i: usize) -> [f64; 3] {
    [x[3 * i], x[3 * i + 1], x[3 * i + 2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The area normal of face `f` with vertices `x`.
fn normal(x: &[f64], &[a, b, c]: &[usize; 3]) -> [f64; 3] {
    let (pa, pb, pc) = (at(x, a), at(x, b), at(x, c));
    let (u, v) = ([0, 1, 2].map(|k| pb[k] - pa[k]), [0, 1, 2].map(|k| pc[k] - pa[k]));
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

impl Surface {
    /// The mesh of this surface (for its closedness).
    fn mesh(&self) -> TriangleMesh {
        TriangleMesh { points: Vec::new(), faces: self.faces.clone() }
    }

    /// The faces to draw from `view`, far to near, each with its shading factor.
    fn painted(&self, view: &View) -> Vec<([usize; 3], f64)> {
        let closed = self.mesh().is_closed();
        let t = view.toward;
        let mut light = t;
        light[view.up] += 0.5;
        light[view.across] -= 0.4;
        let ln = dot(light, light).sqrt();
        let mut out: Vec<([usize; 3], f64, f64)> = Vec::with_capacity(self.faces.len());
        for f in &self.faces {
            let n = normal(&self.points, f);
            let len = dot(n, n).sqrt();
            let facing = dot(n, t);
            if len == 0.0 || !len.is_finite() || (closed && facing <= 0.0) {
                continue;
            }
            // A face seen from behind (open surfaces) is lit on its far side.
            let sign = if facing < 0.0 { -1.0 } else { 1.0 };
            let lambert = (sign * dot(n, light) / (len * ln)).max(0.0);
            let depth: f64 = f.iter().map(|&i| dot(at(&self.points, i), t)).sum();
            out.push((*f, 0.3 + 0.7 * lambert, depth));
        }
        out.sort_by(|a, b| a.2.total_cmp(&b.2));
        out.into_iter().map(|(f, k, _)| (f, k)).collect()
    }

    /// The outline seen from `view`: edges between a face turned towards the viewer and one
    /// turned away, and edges of one face only.
    fn outline(&self, view: &View) -> Vec<(usize, usize)> {
        let mut edges: HashMap<(usize, usize), (i32, i32)> = HashMap::new();
        for f in &self.faces {
            let facing = dot(normal(&self.points, f), view.toward) > 0.0;
            for (i, j) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                let e = edges.entry((i.min(j), i.max(j))).or_insert((0, 0));
                if facing {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
        }
        edges.into_iter().filter(|(_, (a, b))| (*a > 0 && *b > 0) || a + b == 1).map(|(e, _)| e).collect()
    }

    fn projected(&self, view: &View) -> Vec<(f64, f64)> {
        self.points.chunks_exact(3).map(|p| (p[view.across], p[view.up])).collect()
    }
}

impl SurfaceFigure {
    /// The axes of each view, shared by its three panels.
    fn axes_of(&self) -> Vec<(Axis, Axis)> {
        VIEWS
            .iter()
            .map(|v| square_axes(&self.surfaces.iter().flat_map(|s| s.projected(v)).collect::<Vec<_>>()))
            .collect()
    }

    fn caption(&self, s: &Surface, v: &View) -> String {
        format!("{}, {}", s.label, v.name)
    }

    fn margins(&self, axes: &[(Axis, Axis)]) -> Margins {
        let mut m = Margins::default();
        for ((x, y), v) in axes.iter().zip(&VIEWS) {
            for s in &self.surfaces {
                let title = self.caption(s, v);
                let a = Axes { x, y, xlabel: AXES[v.across], ylabel: AXES[v.up], title: &title }.margins();
                m = Margins {
                    left: m.left.max(a.left),
                    right: m.right.max(a.right),
                    top: m.top.max(a.top),
                    bottom: m.bottom.max(a.bottom),
                };
            }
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
        (k, view): (usize, &View),
        (x, y): &(Axis, Axis),
        m: &Margins,
    ) -> PlotResult {
        let s = &self.surfaces[k];
        let chart = axes::build(area, px, m, x, y)?;
        axes::grid(&chart, px, x, y)?;
        let pa = chart.plotting_area();
        let xy = s.projected(view);
        let base = s.color;
        for (f, shade) in s.painted(view) {
            let c = RGBColor(
                (base.0 as f64 * shade) as u8,
                (base.1 as f64 * shade) as u8,
                (base.2 as f64 * shade) as u8,
            );
            let tri: Vec<(f64, f64)> = f.iter().map(|&i| xy[i]).collect();
            pa.draw(&Polygon::new(tri.clone(), c.filled()))?;
            // The face's own edges in its colour close the hairline seams between faces (one
            // segment each: a joined path would draw miter spikes at the corners of slivers).
            for e in 0..3 {
                pa.draw(&PathElement::new([tri[e], tri[(e + 1) % 3]], c.stroke_width(px.upx(0.3))))?;
            }
        }
        if k == 2 {
            let target = &self.surfaces[1];
            let txy = target.projected(view);
            for (i, j) in target.outline(view) {
                pa.draw(&PathElement::new([txy[i], txy[j]], BLACK.stroke_width(px.upx(1.0))))?;
            }
        }
        let title = self.caption(s, view);
        axes::decorate(
            area,
            &chart,
            px,
            &Axes { x, y, xlabel: AXES[view.across], ylabel: AXES[view.up], title: &title },
        )
    }
}

impl Figure for SurfaceFigure {
    fn size(&self) -> (u32, u32) {
        let (cw, ch) = self.cell(&self.margins(&self.axes_of()));
        (3 * cw, self.title_h() + 2 * ch)
    }

    fn draw<DB: Backend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> PlotResult {
        let axes = self.axes_of();
        let m = self.margins(&axes);
        let (cw, ch) = self.cell(&m);
        let (w, _) = root.dim_in_pixel();
        text(root, &self.title, &px.font(TITLE_PT), (w as i32 / 2, px.px(6.0)), (HPos::Center, VPos::Top))?;
        let (_, body) = root.split_vertically(px.px(self.title_h() as f64));
        let (grid, _) = body.split_vertically(px.px(2.0 * ch as f64));
        let (grid, _) = grid.split_horizontally(px.px(3.0 * cw as f64));
        let cells = grid.split_evenly((2, 3));
        for (c, cell) in cells.iter().enumerate() {
            let (row, k) = (c / 3, c % 3);
            let mut mm = m;
            mm.right = cw as f64 - m.left - self.side;
            mm.bottom = ch as f64 - m.top - self.side;
            self.panel(cell, px, (k, &VIEWS[row]), &axes[row], &mm)?;
        }
        Ok(())
    }
}

/// The palette colours of template, target and matched (as the curves' figure uses).
pub const COLORS: [usize; 3] = [0, 3, 2];

/// A surface of the figure in palette colour `c`.
pub fn surface(label: &str, points: Vec<f64>, faces: Vec<[usize; 3]>, c: usize) -> Surface {
    Surface { label: label.to_string(), points, faces, color: color(c) }
}
