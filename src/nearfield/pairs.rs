//! Near pairs by cells, and the correction's kernel entries per ordered pair.
//!
//! Particles are bucketed by grid cell (a stable counting sort, so the order of every row is
//! fixed by the particle indices and the result does not depend on the thread count); the
//! row of particle $a$ lists every $b$ (itself included) with minimum-image distance
//! $r = |Q_a - Q_b| < r_c$ and the entry
//! $\delta K_{ab} = S(r)\,(G(Q_a - Q_b) - K_h(Q_a, Q_b))$ with its derivatives in both
//! arguments. The self entry is $G(0) - K_h(Q_a, Q_a)$ where $G(0)$ is finite (the exact
//! gradient there taken as 0, its symmetric value), and 0 otherwise. In the grid form
//! ([`super::NearForm::Grid`]) $K_h$ is left out of every entry: $S\,G$ and $G(0)$.

use rayon::prelude::*;

use super::kernel::{ExactKernel, Switch};
use super::mesh::{MeshKernel, MeshPair, Window};
use crate::basis::Weights1d;

/// One ordered pair: the other particle, $\delta K$ and $\nabla_1\delta K$ (what the
/// velocity, its gradient and the energy need).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry<const D: usize> {
    pub b: usize,
    pub value: f64,
    pub g1: [f64; D],
}

/// The second-order part of an ordered pair (for the derivative in the positions):
/// $\nabla_2\delta K$, $\nabla_1\nabla_1\delta K$ (`h11[j][k]` $=\partial_{1k}\partial_{1j}$)
/// and $\nabla_2\nabla_1\delta K$ (`h21[j][k]` $=\partial_{2k}\partial_{1j}$).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Second<const D: usize> {
    pub g2: [f64; D],
    pub h11: [[f64; D]; D],
    pub h21: [[f64; D]; D],
}

/// The rows of near pairs at one set of positions.
#[derive(Clone, Debug, Default)]
pub(crate) struct PairTable<const D: usize> {
    pub start: Vec<usize>,
    pub entries: Vec<Entry<D>>,
    /// Parallel to `entries` when built with second derivatives, else empty.
    pub second: Vec<Second<D>>,
    /// The positions the table was built at (a rebuild at the same ones is skipped).
    built_at: Vec<f64>,
    order: Vec<usize>,
    cell_start: Vec<usize>,
    cell_of: Vec<usize>,
    weights: Vec<Weights1d>,
}

/// What building a table needs besides the positions.
pub(crate) struct PairContext<'a, const D: usize> {
    pub mesh: &'a MeshKernel<D>,
    pub kernel: &'a dyn ExactKernel<D>,
    pub switch: Switch,
    /// The entries are the exact $S\,G$ alone (the grid form: $K_h$ is left out, its
    /// switched part is on the grid).
    pub exact_only: bool,
}

impl<const D: usize> PairTable<D> {
    /// Whether the table was last built at `q`.
    pub fn is_built_at(&self, q: &[f64]) -> bool {
        self.built_at == q && self.start.len() == q.len() / D + 1
    }

    /// Rebuild the table at positions `q` (`n D`), with the second-order part if `second`
    /// (nothing is done if it was last built at the same positions with at least as much).
    pub fn build(&mut self, ctx: &PairContext<'_, D>, q: &[f64], second: bool) {
        let n = q.len() / D;
        let have_second = self.second.len() == self.entries.len();
        if self.built_at == q && self.start.len() == n + 1 && (have_second || !second) {
            return;
        }
        self.bucket(ctx, q);
        ctx.mesh.weights_of(q, &mut self.weights);
        let reach = self.reach(ctx);
        let view = Cells { order: &self.order, cell_start: &self.cell_start, cell_of: &self.cell_of };
        let counts: Vec<usize> =
            (0..n).into_par_iter().map(|a| view.visit(ctx, q, a, reach, |_, _, _| {})).collect();
        self.start.clear();
        self.start.push(0);
        for c in &counts {
            self.start.push(self.start.last().unwrap() + c);
        }
        let total = *self.start.last().unwrap();
        self.entries.clear();
        self.entries.resize(total, Entry { b: 0, value: 0.0, g1: [0.0; D] });
        self.second.clear();
        let blank = Second { g2: [0.0; D], h11: [[0.0; D]; D], h21: [[0.0; D]; D] };
        self.second.resize(if second { total } else { 0 }, blank);
        let mut rows: Vec<(&mut [Entry<D>], &mut [Second<D>])> = Vec::with_capacity(n);
        let (mut rest, mut rest2) = (self.entries.as_mut_slice(), self.second.as_mut_slice());
        for c in &counts {
            let (row, tail) = rest.split_at_mut(*c);
            let (row2, tail2) = rest2.split_at_mut(if second { *c } else { 0 });
            rows.push((row, row2));
            rest = tail;
            rest2 = tail2;
        }
        let weights = &self.weights;
        rows.into_par_iter().enumerate().for_each_init(Window::default, |win, (a, (row, row2))| {
            let wa = &weights[a * D..a * D + D];
            if !second && !ctx.exact_only {
                ctx.mesh.window(wa, reach, win);
            }
            let mut i = 0;
            view.visit(ctx, q, a, reach, |b, d, r| {
                let wb = &weights[b * D..b * D + D];
                let zero = MeshPair {
                    value: 0.0,
                    g1: [0.0; D],
                    g2: [0.0; D],
                    h11: [[0.0; D]; D],
                    h21: [[0.0; D]; D],
                };
                let first = if second || ctx.exact_only { None } else { ctx.mesh.pair_from_window(win, wb) };
                let m = match first {
                    Some((value, g1)) => MeshPair { value, g1, ..zero },
                    None if ctx.exact_only => zero,
                    None => ctx.mesh.pair(wa, wb, second),
                };
                let (e, s2) = entry(ctx, &m, (a, b), d, r, second);
                row[i] = e;
                if second {
                    row2[i] = s2;
                }
                i += 1;
            });
        });
        self.built_at.clear();
        self.built_at.extend_from_slice(q);
    }

    /// Cell of each particle and the particles of each cell (stable counting sort).
    fn bucket(&mut self, ctx: &PairContext<'_, D>, q: &[f64]) {
        let grid = ctx.mesh.grid();
        let (cells, h) = (grid.cells(), grid.spacing());
        let n = q.len() / D;
        self.cell_of.clear();
        self.cell_of.extend(q.chunks_exact(D).map(|x| {
            let idx: [usize; D] =
                std::array::from_fn(|a| ((x[a] / h[a]).floor() as i64).rem_euclid(cells[a] as i64) as usize);
            grid.flat(idx)
        }));
        self.cell_start.clear();
        self.cell_start.resize(grid.nodes() + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c + 1] += 1;
        }
        for c in 0..grid.nodes() {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let mut fill = self.cell_start.clone();
        self.order.clear();
        self.order.resize(n, 0);
        for (a, &c) in self.cell_of.iter().enumerate() {
            self.order[fill[c]] = a;
            fill[c] += 1;
        }
    }

    /// Cells to search each way along each axis.
    fn reach(&self, ctx: &PairContext<'_, D>) -> [usize; D] {
        let h = ctx.mesh.grid().spacing();
        std::array::from_fn(|a| (ctx.switch.rc / h[a]).ceil() as usize)
    }
}

/// A read-only view of the buckets.
struct Cells<'a> {
    order: &'a [usize],
    cell_start: &'a [usize],
    cell_of: &'a [usize],
}

impl Cells<'_> {
    /// Call `f(b, d, r)` for every `b` within the cutoff of `a` (minimum image), in a fixed
    /// order; returns how many.
    fn visit<const D: usize>(
        &self,
        ctx: &PairContext<'_, D>,
        q: &[f64],
        a: usize,
        reach: [usize; D],
        mut f: impl FnMut(usize, [f64; D], f64),
    ) -> usize {
        let grid = ctx.mesh.grid();
        let (cells, len) = (grid.cells(), grid.length());
        let home = grid.unflat(self.cell_of[a]);
        // Offsets per axis; all cells of an axis once where the window covers it.
        let span: [usize; D] = std::array::from_fn(|k| (2 * reach[k] + 1).min(cells[k]));
        let total: usize = span.iter().product();
        let xa = &q[a * D..a * D + D];
        let mut count = 0;
        for flat in 0..total {
            let mut rest = flat;
            let idx: [usize; D] = std::array::from_fn(|k| {
                let o = rest % span[k];
                rest /= span[k];
                if span[k] == cells[k] {
                    o
                } else {
                    (home[k] as i64 + o as i64 - reach[k] as i64).rem_euclid(cells[k] as i64) as usize
                }
            });
            let c = grid.flat(idx);
            for &b in &self.order[self.cell_start[c]..self.cell_start[c + 1]] {
                let xb = &q[b * D..b * D + D];
                let d: [f64; D] = std::array::from_fn(|k| {
                    let v = xa[k] - xb[k];
                    v - len[k] * (v / len[k]).round()
                });
                let r = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                if r < ctx.switch.rc {
                    f(b, d, r);
                    count += 1;
                }
            }
        }
        count
    }
}

/// The entry of the ordered pair $(a, b)$ (their mesh kernel `m`) at displacement `d`,
/// distance `r`, with its second-order part if `second`.
fn entry<const D: usize>(
    ctx: &PairContext<'_, D>,
    m: &MeshPair<D>,
    (a, b): (usize, usize),
    d: [f64; D],
    r: f64,
    second: bool,
) -> (Entry<D>, Second<D>) {
    let mut e = Entry { b, value: 0.0, g1: [0.0; D] };
    let mut s2 = Second { g2: [0.0; D], h11: [[0.0; D]; D], h21: [[0.0; D]; D] };
    if a == b {
        // The exact self-interaction replaces the mesh's where G(0) is finite; its gradient
        // is 0 by symmetry, so only the mesh's position dependence is left.
        if let Some(g0) = ctx.kernel.self_value() {
            e.value = g0 - m.value;
            for j in 0..D {
                e.g1[j] = -m.g1[j];
                s2.g2[j] = -m.g2[j];
                for k in 0..D {
                    s2.h11[j][k] = -m.h11[j][k];
                    s2.h21[j][k] = -m.h21[j][k];
                }
            }
        }
        return (e, s2);
    }
    // f = G − K_h and its derivatives in x (1) and y (2); G depends on d = x − y.
    let exact = r > 0.0;
    let (g, dg) = if exact {
        ctx.kernel.value_and_gradient(d)
    } else {
        (ctx.kernel.self_value().unwrap_or(0.0), [0.0; D])
    };
    let f = g - m.value;
    let f1: [f64; D] = std::array::from_fn(|j| dg[j] - m.g1[j]);
    let (s, ds, d2s) = ctx.switch.eval(r);
    let unit: [f64; D] = std::array::from_fn(|j| if exact { d[j] / r } else { 0.0 });
    e.value = s * f;
    for j in 0..D {
        e.g1[j] = ds * unit[j] * f + s * f1[j];
    }
    if !second {
        return (e, s2);
    }
    let hg = if exact { ctx.kernel.hessian(d) } else { [[0.0; D]; D] };
    let f2: [f64; D] = std::array::from_fn(|j| -dg[j] - m.g2[j]);
    for j in 0..D {
        s2.g2[j] = -ds * unit[j] * f + s * f2[j];
        for k in 0..D {
            let delta = if j == k { 1.0 } else { 0.0 };
            let ee = unit[j] * unit[k];
            let curv = if exact { ds * (delta - ee) / r * f } else { 0.0 };
            let f11 = hg[j][k] - m.h11[j][k];
            let f21 = -hg[j][k] - m.h21[j][k];
            s2.h11[j][k] = d2s * ee * f + curv + ds * (unit[j] * f1[k] + unit[k] * f1[j]) + s * f11;
            s2.h21[j][k] = -d2s * ee * f - curv + ds * (unit[j] * f2[k] - unit[k] * f1[j]) + s * f21;
        }
    }
    (e, s2)
}
