//! The grid sums of a [`Density`] and their first derivatives by forward-mode AD.
//!
//! Every cell $c$ (the box above node $c$) has the $2^D$ corners $c + \sum_a b_a e_a$,
//! $b \in \{0,1\}^D$. At a quadrature point $x_q$ of the cell the point variables
//! $p = (u, \nabla u, \rho, \nabla\rho)$ are linear in the corner values,
//! $p_{f,j}(x_q) = \sum_{\text{corners } s} W^q_{j,s}\, F_{f,s}$ for each field $f$
//! ($u_0 \dots u_{D-1}, \rho$) and $j = 0$ (value) or $1 + a$ ($\partial_a$), so
//! $$\frac{\partial L}{\partial F_{f,s}} = \sum_{c,q} w_q V \sum_j \frac{\partial\ell}{\partial p_{f,j}} W^q_{j,s}.$$
//! The derivatives of $\ell$ in its point variables are one evaluation of $\ell$ on
//! [`Dual`] numbers seeded along the variables asked for (second derivatives:
//! [`super::hessian`]).
//!
//! **Used variables.** At construction the gradient of each part is probed at three
//! pseudo-random points; a point variable whose derivative is zero at all three (e.g.
//! $\nabla u$ in shallow water's node part, $\rho$ in a cell part without it) is taken as
//! unused and never seeded. A NaN derivative counts as used.
//!
//! **Parallel and deterministic.** Every pass computes each cell's contributions to its
//! $2^D$ corners in parallel (the points of a cell summed in a fixed order), then each node
//! sums the contributions of its $2^D$ cells in a fixed order; sums over cells are
//! sequential. The result does not depend on the thread count, bit for bit.

use std::ops::Range;

use rayon::prelude::*;

use super::dual::{Dual, Real};
use super::{Density, Point};
use crate::grid::Grid;

/// Largest number of point variables, $(D+1)^2$ for $D \le 3$.
pub(crate) const MAX_P: usize = 16;
/// Largest number of cell corners, $2^D$ for $D \le 3$.
pub(crate) const MAX_C: usize = 8;
/// Cells (or nodes) per rayon task.
pub(crate) const TASK: usize = 256;
/// Per cell: the contributions `[corner][field]` (fields $u_0 \dots u_{D-1}, \rho$).
pub(crate) type CellAcc = [[f64; 4]; MAX_C];

/// Which variables a derivative is taken with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Part {
    /// The velocity components and their gradients (output `D × nodes`, component-major).
    Velocity,
    /// The density and its gradient (output `nodes`).
    Density,
}

/// Which function of the density a quadrature point evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Cell = 0,
    Node = 1,
}

/// One quadrature point of the reference cell.
#[derive(Clone, Debug)]
pub(crate) struct RulePoint {
    pub kind: Kind,
    /// Weight as a fraction of the cell volume.
    pub weight: f64,
    /// `interp[j][s]`: weight of corner `s` in point variable `j` (value, then ∂_a).
    pub interp: [[f64; MAX_C]; 4],
}

/// The quadrature points, the cell corners and the sums over the grid.
#[derive(Clone, Debug)]
pub(crate) struct Evaluator<const D: usize> {
    pub nodes: usize,
    pub vol: f64,
    pub points: Vec<RulePoint>,
    /// `corners[c * 2^D + s]`: node of corner `s` of cell `c`.
    corners: Vec<usize>,
    /// `owners[k * 2^D + s]`: the cell whose corner `s` is node `k`.
    owners: Vec<usize>,
    /// The point variables each kind depends on (indexed by `Kind as usize`).
    pub vars: [Vec<usize>; 2],
}

fn bit(s: usize, a: usize) -> bool {
    (s >> a) & 1 == 1
}

/// Pseudo-random values in `[-0.5, 0.5)`.
pub(crate) fn pseudo_random(len: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

impl<const D: usize> Evaluator<D> {
    /// The 2-point Gauss rule per axis for the `cell` part, the node rule for the `node` part.
    pub(crate) fn new<L: Density<D>>(grid: &Grid<D>, dens: &L) -> Self {
        let parts = dens.parts();
        let h = grid.spacing();
        let nc = 1usize << D;
        let mut points = Vec::new();
        if parts.cell {
            let g = 0.5 / 3f64.sqrt();
            for q in 0..nc {
                let xi: [f64; D] = std::array::from_fn(|a| if bit(q, a) { 0.5 + g } else { 0.5 - g });
                let mut interp = [[0.0; MAX_C]; 4];
                for s in 0..nc {
                    let f1 = |a: usize| if bit(s, a) { xi[a] } else { 1.0 - xi[a] };
                    interp[0][s] = (0..D).map(f1).product();
                    for a in 0..D {
                        let d = if bit(s, a) { 1.0 } else { -1.0 } / h[a];
                        interp[1 + a][s] = d * (0..D).filter(|&b| b != a).map(f1).product::<f64>();
                    }
                }
                points.push(RulePoint { kind: Kind::Cell, weight: 1.0 / nc as f64, interp });
            }
        }
        if parts.node {
            let mut interp = [[0.0; MAX_C]; 4];
            interp[0][0] = 1.0;
            for a in 0..D {
                interp[1 + a][0] = -1.0 / h[a];
                interp[1 + a][1 << a] = 1.0 / h[a];
            }
            points.push(RulePoint { kind: Kind::Node, weight: 1.0, interp });
        }
        let cells = grid.cells();
        let mut corners = Vec::with_capacity(grid.nodes() * nc);
        for c in 0..grid.nodes() {
            let base = grid.unflat(c);
            for s in 0..nc {
                corners.push(grid.flat(std::array::from_fn(|a| (base[a] + bit(s, a) as usize) % cells[a])));
            }
        }
        let mut owners = vec![0; corners.len()];
        for (i, &k) in corners.iter().enumerate() {
            owners[k * nc + i % nc] = i / nc;
        }
        let vars = [Kind::Cell, Kind::Node].map(|kind| {
            let on = match kind {
                Kind::Cell => parts.cell,
                Kind::Node => parts.node,
            };
            if on {
                Self::probe(dens, kind)
            } else {
                Vec::new()
            }
        });
        Self { nodes: grid.nodes(), vol: grid.cell_volume(), points, corners, owners, vars }
    }

    pub(crate) const NP: usize = (D + 1) * (D + 1);

    /// The point variables whose derivative is not zero at three pseudo-random points.
    fn probe<L: Density<D>>(dens: &L, kind: Kind) -> Vec<usize> {
        let limit = if dens.uses_density() { Self::NP } else { D * (D + 1) };
        let mut used = [false; MAX_P];
        for seed in 0..3u64 {
            let r = pseudo_random(MAX_P, 31 + seed);
            let mut x = [Dual::<f64, MAX_P>::cst(0.0); MAX_P];
            for (i, xi) in x.iter_mut().enumerate().take(limit) {
                let v = if i == D * (D + 1) { 1.0 + r[i] } else { 2.0 * r[i] };
                *xi = Dual::var(v, i);
            }
            let l = Self::call(dens, kind, &x);
            for (u, e) in used.iter_mut().zip(&l.eps).take(limit) {
                *u |= *e != 0.0;
            }
        }
        (0..limit).filter(|&i| used[i]).collect()
    }

    /// The point variables of `part` (a range of indices).
    pub(crate) fn part_vars(part: Part) -> Range<usize> {
        match part {
            Part::Velocity => 0..D * (D + 1),
            Part::Density => D * (D + 1)..Self::NP,
        }
    }

    /// The fields of `part` in a [`CellAcc`].
    pub(crate) fn part_fields(part: Part) -> Range<usize> {
        match part {
            Part::Velocity => 0..D,
            Part::Density => D..D + 1,
        }
    }

    /// Whether the node part is pointwise: present, and reading no differences
    /// ([`super::pointwise`]).
    pub(crate) fn pointwise(&self) -> bool {
        self.points.iter().any(|p| p.kind == Kind::Node)
            && self.vars[Kind::Node as usize].iter().all(|i| i % (D + 1) == 0)
    }

    /// Whether the points of `kind` depend on a variable of `part`.
    pub(crate) fn touches(&self, kind: Kind, part: Part) -> bool {
        let r = Self::part_vars(part);
        self.vars[kind as usize].iter().any(|i| r.contains(i))
    }

    /// Corner values of every field of cell `c` (`rho` empty: zero density).
    pub(crate) fn gather(&self, c: usize, u: &[f64], rho: &[f64]) -> [[f64; MAX_C]; 4] {
        let mut out = [[0.0; MAX_C]; 4];
        let n = self.nodes;
        for (s, &k) in self.corners[c << D..(c + 1) << D].iter().enumerate() {
            for f in 0..D {
                out[f][s] = u[f * n + k];
            }
            out[D][s] = rho.get(k).copied().unwrap_or(0.0);
        }
        out
    }

    /// The point variables at `pt` from corner values.
    pub(crate) fn point_vars(pt: &RulePoint, fields: &[[f64; MAX_C]; 4]) -> [f64; MAX_P] {
        let mut p = [0.0; MAX_P];
        for f in 0..=D {
            for j in 0..=D {
                p[f * (D + 1) + j] = (0..1 << D).map(|s| pt.interp[j][s] * fields[f][s]).sum();
            }
        }
        p
    }

    pub(crate) fn call<T: Real, L: Density<D>>(dens: &L, kind: Kind, p: &[T; MAX_P]) -> T {
        let point = Point::<T, D> {
            u: std::array::from_fn(|f| p[f * (D + 1)]),
            grad_u: std::array::from_fn(|f| std::array::from_fn(|a| p[f * (D + 1) + 1 + a])),
            rho: p[D * (D + 1)],
            grad_rho: std::array::from_fn(|a| p[D * (D + 1) + 1 + a]),
        };
        match kind {
            Kind::Cell => dens.cell(&point),
            Kind::Node => dens.node(&point),
        }
    }

    /// Add $w V \sum_j g_{f,j} W_{j,s}$ for the fields `fields` into `acc`.
    pub(crate) fn add_point(
        &self,
        pt: &RulePoint,
        g: &[f64; MAX_P],
        fields: Range<usize>,
        acc: &mut CellAcc,
    ) {
        let wv = pt.weight * self.vol;
        for f in fields {
            let gf = &g[f * (D + 1)..(f + 1) * (D + 1)];
            for (s, a) in acc.iter_mut().enumerate().take(1 << D) {
                let v: f64 = gf.iter().zip(&pt.interp).map(|(x, w)| x * w[s]).sum();
                a[f] += wv * v;
            }
        }
    }

    /// `out` (the fields `fields`, component-major) $= \sum_c$ the corner contributions
    /// `cell(c, acc)` adds, in parallel and in a fixed order (module docs).
    pub(crate) fn assemble<F>(&self, fields: Range<usize>, out: &mut [f64], cell: F)
    where
        F: Fn(usize, &mut CellAcc) + Sync,
    {
        let nc = 1 << D;
        let mut contrib = vec![[0.0f64; 4]; self.nodes * nc];
        contrib.par_chunks_mut(nc * TASK).enumerate().for_each(|(t, chunk)| {
            for (i, cc) in chunk.chunks_mut(nc).enumerate() {
                let mut acc = [[0.0; 4]; MAX_C];
                cell(t * TASK + i, &mut acc);
                cc.copy_from_slice(&acc[..nc]);
            }
        });
        let n = self.nodes;
        for (fi, f) in fields.enumerate() {
            out[fi * n..(fi + 1) * n].par_chunks_mut(TASK).enumerate().for_each(|(t, o)| {
                for (i, ok) in o.iter_mut().enumerate() {
                    let k = t * TASK + i;
                    *ok = (0..nc).map(|s| contrib[self.owners[k * nc + s] * nc + s][f]).sum();
                }
            });
        }
    }

    /// $L = V\sum_{c,q} w_q\,\ell(p_q)$, and the first node and value where $\ell$ is not finite.
    pub(crate) fn value<L: Density<D>>(&self, dens: &L, u: &[f64], rho: &[f64]) -> Result<f64, (usize, f64)> {
        let mut per_cell = vec![0.0; self.nodes];
        per_cell.par_chunks_mut(TASK).enumerate().for_each(|(t, chunk)| {
            for (i, out) in chunk.iter_mut().enumerate() {
                let fields = self.gather(t * TASK + i, u, rho);
                let mut total = 0.0;
                for pt in &self.points {
                    let l = Self::call(dens, pt.kind, &Self::point_vars(pt, &fields));
                    total += if l.is_finite() { pt.weight * l } else { l };
                }
                *out = total;
            }
        });
        if let Some(c) = per_cell.iter().position(|l| !l.is_finite()) {
            let fields = self.gather(c, u, rho);
            let bad = self
                .points
                .iter()
                .map(|pt| Self::call(dens, pt.kind, &Self::point_vars(pt, &fields)))
                .find(|l: &f64| !l.is_finite())
                .unwrap_or(per_cell[c]);
            return Err((c, bad));
        }
        Ok(per_cell.iter().sum::<f64>() * self.vol)
    }

    /// `out = ∂L/∂(part)` (overwritten). A pointwise node part is not assembled: each node
    /// adds its own term.
    pub(crate) fn gradient<L: Density<D>>(
        &self,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        self.gradient_assembled(dens, u, rho, part, out);
        let seeds: Vec<usize> = self.vars[Kind::Node as usize]
            .iter()
            .copied()
            .filter(|i| Self::part_vars(part).contains(i))
            .collect();
        if self.pointwise() && !seeds.is_empty() {
            self.add_pointwise_gradient(dens, u, rho, part, &seeds, out);
        }
    }

    /// `out` = the assembled terms of `∂L/∂(part)`: all but a pointwise node part.
    pub(crate) fn gradient_assembled<L: Density<D>>(
        &self,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        let range = Self::part_vars(part);
        let seeds: [Vec<usize>; 2] =
            self.vars.clone().map(|v| v.into_iter().filter(|i| range.contains(i)).collect());
        let pointwise = self.pointwise();
        // A pointwise node part is added node by node instead.
        let skipped = |kind: Kind| pointwise && kind == Kind::Node;
        let assembled = |kind: Kind| !(seeds[kind as usize].is_empty() || skipped(kind));
        if assembled(Kind::Cell) || assembled(Kind::Node) {
            self.assemble(Self::part_fields(part), out, |c, acc| {
                let fields = self.gather(c, u, rho);
                for pt in self.points.iter().filter(|pt| assembled(pt.kind)) {
                    let p = Self::point_vars(pt, &fields);
                    let mut g = [0.0; MAX_P];
                    dispatch_grad(dens, pt.kind, &p, &seeds[pt.kind as usize], &mut g);
                    self.add_point(pt, &g, Self::part_fields(part), acc);
                }
            });
        } else {
            out.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// `out += ∂L_node/∂(part)` of a pointwise node part, node by node.
    fn add_pointwise_gradient<L: Density<D>>(
        &self,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        part: Part,
        seeds: &[usize],
        out: &mut [f64],
    ) {
        let pt = self.points.iter().find(|p| p.kind == Kind::Node).expect("a node part");
        let (n, fr, wv) = (self.nodes, Self::part_fields(part), pt.weight * self.vol);
        let mut per_node = vec![[0.0f64; 4]; n];
        per_node.par_chunks_mut(TASK).enumerate().for_each(|(t, chunk)| {
            for (i, o) in chunk.iter_mut().enumerate() {
                let p = Self::point_vars(pt, &self.gather(t * TASK + i, u, rho));
                let mut g = [0.0; MAX_P];
                dispatch_grad(dens, Kind::Node, &p, seeds, &mut g);
                for f in fr.clone() {
                    o[f - fr.start] = wv * g[f * (D + 1)];
                }
            }
        });
        for (fi, o) in out.chunks_exact_mut(n).enumerate() {
            o.iter_mut().zip(&per_node).for_each(|(x, v)| *x += v[fi]);
        }
    }
}

/// $\partial\ell/\partial p_i$ for $i$ in `seeds` on `Dual<f64, W>` (`W ≥ seeds.len()`).
fn grad_w<const W: usize, const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    seeds: &[usize],
    out: &mut [f64; MAX_P],
) {
    let mut x = [Dual::<f64, W>::cst(0.0); MAX_P];
    for (xi, &pi) in x.iter_mut().zip(p) {
        *xi = Dual::cst(pi);
    }
    for (slot, &i) in seeds.iter().enumerate() {
        x[i] = Dual::var(p[i], slot);
    }
    let l = Evaluator::<D>::call(dens, kind, &x);
    for (slot, &i) in seeds.iter().enumerate() {
        out[i] = l.eps[slot];
    }
}

/// The smallest compiled width that holds `count` tangents.
macro_rules! by_width {
    ($count:expr, $f:ident, $($arg:expr),*) => {
        match $count {
            0 | 1 => $f::<1, D, L>($($arg),*),
            2 => $f::<2, D, L>($($arg),*),
            3 => $f::<3, D, L>($($arg),*),
            4 => $f::<4, D, L>($($arg),*),
            5 | 6 => $f::<6, D, L>($($arg),*),
            7..=9 => $f::<9, D, L>($($arg),*),
            10..=12 => $f::<12, D, L>($($arg),*),
            _ => $f::<16, D, L>($($arg),*),
        }
    };
}
pub(crate) use by_width;

fn dispatch_grad<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    seeds: &[usize],
    out: &mut [f64; MAX_P],
) {
    by_width!(seeds.len(), grad_w, dens, kind, p, seeds, out)
}
