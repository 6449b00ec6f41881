//! Second derivatives: the point Hessians of a [`Density`], computed once per state and
//! reused by every Hessian–vector product at that state.
//!
//! At each quadrature point $q$ of each cell the Hessian $\partial^2\ell/\partial p_i\partial p_j$
//! over the point variables the part uses ([`super::eval`]) is one evaluation of $\ell$ on
//! duals of duals, `Dual<Dual<f64, W>, W>`, both levels seeded along the same $W$ variables.
//! [`PointHessians`] keeps them with the state $(u, \rho)$ they belong to (compared bit
//! for bit); a product $\partial^2 L\cdot(\delta u, \delta\rho)$ at that state is then
//! $$\Big(\frac{\partial^2 L}{\partial F_{f,s}\,\partial(\cdot)}\cdot\delta\Big) = \sum_{c,q} w_q V \sum_j \Big(\sum_{i} \frac{\partial^2\ell}{\partial p_{f,j}\partial p_i}\, \delta p_i(x_q)\Big) W^q_{j,s},$$
//! a gather, a small matrix–vector product and a scatter per point, with no evaluation of
//! $\ell$. The Newton solves of the stage and of the inverse Legendre map call many
//! products per state, the reason for the cache. The same blocks give the diagonal of
//! $\partial^2L/\partial u^2$ for the Jacobi preconditioner.

use rayon::prelude::*;

use super::dual::{Dual, Real};
use super::eval::{by_width, CellAcc, Evaluator, Kind, Part, MAX_P, TASK};
use super::Density;

/// The point Hessians at one state $(u, \rho)$.
#[derive(Clone, Debug, Default)]
pub(crate) struct PointHessians {
    key_u: Vec<u64>,
    key_rho: Vec<u64>,
    valid: bool,
    /// Per cell, `stride` values: the `W_q × W_q` block of each point in turn.
    blocks: Vec<f64>,
    /// Offset of each point's block in a cell's values.
    offsets: Vec<usize>,
    stride: usize,
    /// Which kinds are computed (the circulant path needs only those touching ρ).
    kinds: [bool; 2],
}

fn same(key: &[u64], x: &[f64]) -> bool {
    key.len() == x.len() && key.iter().zip(x).all(|(k, v)| *k == v.to_bits())
}

impl PointHessians {
    /// A cache of the points of the kinds `kinds` (cell, node).
    pub(crate) fn new<const D: usize>(ev: &Evaluator<D>, kinds: [bool; 2]) -> Self {
        let mut offsets = Vec::with_capacity(ev.points.len());
        let mut stride = 0;
        for pt in &ev.points {
            offsets.push(stride);
            if kinds[pt.kind as usize] {
                let w = ev.vars[pt.kind as usize].len();
                stride += w * w;
            }
        }
        Self { offsets, stride, kinds, ..Default::default() }
    }

    /// Compute the blocks at $(u, \rho)$ unless they are already those of this state.
    pub(crate) fn ensure<const D: usize, L: Density<D>>(
        &mut self,
        ev: &Evaluator<D>,
        dens: &L,
        u: &[f64],
        rho: &[f64],
    ) {
        if self.valid && same(&self.key_u, u) && same(&self.key_rho, rho) {
            return;
        }
        self.key_u.clear();
        self.key_u.extend(u.iter().map(|v| v.to_bits()));
        self.key_rho.clear();
        self.key_rho.extend(rho.iter().map(|v| v.to_bits()));
        self.blocks.resize(ev.nodes * self.stride, 0.0);
        let (stride, offsets, kinds) = (self.stride, &self.offsets, self.kinds);
        if stride > 0 {
            self.blocks.par_chunks_mut(stride * TASK).enumerate().for_each(|(t, chunk)| {
                for (i, cell) in chunk.chunks_mut(stride).enumerate() {
                    let fields = ev.gather(t * TASK + i, u, rho);
                    for (pt, &off) in ev.points.iter().zip(offsets) {
                        let vars = &ev.vars[pt.kind as usize];
                        if !kinds[pt.kind as usize] || vars.is_empty() {
                            continue;
                        }
                        let p = Evaluator::<D>::point_vars(pt, &fields);
                        let w = vars.len();
                        dispatch_hessian(dens, pt.kind, &p, vars, &mut cell[off..off + w * w]);
                    }
                }
            });
        }
        self.valid = true;
    }

    /// `out = ∂²L/∂(part)∂(u, ρ) · (du, dρ)` at the state of the last [`ensure`](Self::ensure)
    /// (`drho` empty: zero).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn product<const D: usize>(
        &self,
        ev: &Evaluator<D>,
        du: &[f64],
        drho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        let fields = Evaluator::<D>::part_fields(part);
        let touch = [Kind::Cell, Kind::Node].map(|k| self.kinds[k as usize] && ev.touches(k, part));
        ev.assemble(fields.clone(), out, |c, acc| {
            let dirs = ev.gather(c, du, drho);
            let cell = &self.blocks[c * self.stride..(c + 1) * self.stride];
            for (pt, &off) in ev.points.iter().zip(&self.offsets) {
                if !touch[pt.kind as usize] {
                    continue;
                }
                let vars = &ev.vars[pt.kind as usize];
                let w = vars.len();
                let v = Evaluator::<D>::point_vars(pt, &dirs);
                let mut g = [0.0; MAX_P];
                for (a, &ia) in vars.iter().enumerate() {
                    let row = &cell[off + a * w..off + (a + 1) * w];
                    g[ia] = row.iter().zip(vars).map(|(h, &ib)| h * v[ib]).sum();
                }
                ev.add_point(pt, &g, fields.clone(), acc);
            }
        });
    }

    /// The diagonal of $\partial^2 L/\partial u^2$ (`D × nodes`) at the cached state.
    pub(crate) fn velocity_diagonal<const D: usize>(&self, ev: &Evaluator<D>, out: &mut [f64]) {
        ev.assemble(0..D, out, |c, acc: &mut CellAcc| {
            let cell = &self.blocks[c * self.stride..(c + 1) * self.stride];
            for (pt, &off) in ev.points.iter().zip(&self.offsets) {
                if !self.kinds[pt.kind as usize] {
                    continue;
                }
                let vars = &ev.vars[pt.kind as usize];
                let w = vars.len();
                let wv = pt.weight * ev.vol;
                for (a, &ia) in vars.iter().enumerate() {
                    let (f, i) = (ia / (D + 1), ia % (D + 1));
                    if f >= D {
                        continue;
                    }
                    for (b, &ib) in vars.iter().enumerate().filter(|(_, &ib)| ib / (D + 1) == f) {
                        let (h, j) = (cell[off + a * w + b], ib % (D + 1));
                        for (s, acc_s) in acc.iter_mut().enumerate().take(1 << D) {
                            acc_s[f] += wv * pt.interp[i][s] * h * pt.interp[j][s];
                        }
                    }
                }
            }
        });
    }
}

/// The `W × W` Hessian of $\ell$ in the variables `vars` on `Dual<Dual<f64, W>, W>`, into
/// `out` (`vars.len()²` values, row-major); returns the gradient in `grad` if given.
pub(crate) fn hessian_w<const W: usize, const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    vars: &[usize],
    out: &mut [f64],
    grad: Option<&mut [f64]>,
) {
    type In<const W: usize> = Dual<f64, W>;
    let mut x = [Dual::<In<W>, W>::cst(0.0); MAX_P];
    for (xi, &pi) in x.iter_mut().zip(p) {
        *xi = Dual::cst(pi);
    }
    for (slot, &i) in vars.iter().enumerate() {
        let mut eps = [In::<W>::cst(0.0); W];
        eps[slot] = In::<W>::cst(1.0);
        x[i] = Dual::new(In::<W>::var(p[i], slot), eps);
    }
    let l = Evaluator::<D>::call(dens, kind, &x);
    let w = vars.len();
    for a in 0..w {
        for b in 0..w {
            out[a * w + b] = l.eps[a].eps[b];
        }
    }
    if let Some(g) = grad {
        g[..w].copy_from_slice(&l.re.eps[..w]);
    }
}

pub(crate) fn dispatch_hessian<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    vars: &[usize],
    out: &mut [f64],
) {
    by_width!(vars.len(), hessian_w, dens, kind, p, vars, out, None)
}
