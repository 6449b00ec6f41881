//! Second derivatives: the element Hessians of a [`Density`], computed once per state and
//! reused by every Hessian–vector product at that state.
//!
//! At each quadrature point $q$ of each cell the Hessian $\nabla^2\ell(p_q)$ over the point
//! variables the part uses (`eval`) is one evaluation of $\ell$ on
//! [`Hyper<W>`](super::hyper::Hyper) numbers seeded along those $W$ variables. With
//! $W^q$ the map from the cell's corner values to the point variables, the cell's
//! element matrix is
//! $$E_c = \sum_q w_q V\,(W^q)^{\mathsf T}\,\nabla^2\ell(p_q)\,W^q \qquad ((D+1)2^D \text{ square}),$$
//! and $\partial^2 L\cdot(\delta u, \delta\rho)$ is the assembly of $E_c$ times the cell's
//! corner values of $(\delta u, \delta\rho)$: a gather, a small matrix–vector product and
//! a scatter per cell, with no evaluation of $\ell$. [`PointHessians`] keeps the $E_c$
//! with the state $(u, \rho)$ they belong to (compared bit for bit): the Newton solves of
//! the stage and of the inverse Legendre map ask many products per state. The diagonal
//! of $\partial^2L/\partial u^2$ (the Jacobi preconditioner) is assembled from their
//! diagonals.

use rayon::prelude::*;

use super::dual::Real;
use super::eval::{by_width, CellAcc, Evaluator, Kind, Part, MAX_P, TASK};
use super::hyper::Hyper;
use super::pointwise::NodeCache;
use super::Density;

/// The element Hessians at one state $(u, \rho)$.
#[derive(Clone, Debug, Default)]
pub(crate) struct PointHessians {
    key_u: Vec<u64>,
    key_rho: Vec<u64>,
    valid: bool,
    /// Per cell, its `m × m` element matrix, `m = (D+1) 2^D`, row `f 2^D + s`.
    blocks: Vec<f64>,
    m: usize,
    /// Which kinds are assembled into `blocks` (the circulant path needs only those
    /// touching ρ; a pointwise node part is held by `node` instead).
    kinds: [bool; 2],
    /// The pointwise node part (`pointwise`), when it is asked for.
    node: Option<NodeCache>,
}

pub(crate) fn same(key: &[u64], x: &[f64]) -> bool {
    key.len() == x.len() && key.iter().zip(x).all(|(k, v)| *k == v.to_bits())
}

impl PointHessians {
    /// A cache of the points of the kinds `kinds` (cell, node).
    pub(crate) fn new<const D: usize>(ev: &Evaluator<D>, mut kinds: [bool; 2]) -> Self {
        for kind in [Kind::Cell, Kind::Node] {
            let present = ev.points.iter().any(|p| p.kind == kind) && !ev.vars[kind as usize].is_empty();
            kinds[kind as usize] &= present;
        }
        let node = if kinds[Kind::Node as usize] { NodeCache::new(ev) } else { None };
        if node.is_some() {
            kinds[Kind::Node as usize] = false;
        }
        Self { m: (D + 1) << D, kinds, node, ..Default::default() }
    }

    /// The pointwise node part, if it is held here.
    pub(crate) fn node_cache(&mut self) -> Option<&mut NodeCache> {
        self.node.as_mut()
    }

    /// Whether any cell element matrices are assembled.
    fn blocks_used(&self) -> bool {
        self.kinds.iter().any(|&k| k)
    }

    /// Compute the element matrices at $(u, \rho)$ unless they are already those of this
    /// state: $E_c = \sum_q w_q V\, (W^q)^{\mathsf T} \nabla^2\ell(p_q)\, W^q$.
    pub(crate) fn ensure<const D: usize, L: Density<D>>(
        &mut self,
        ev: &Evaluator<D>,
        dens: &L,
        u: &[f64],
        rho: &[f64],
    ) -> Result<(), (usize, f64)> {
        if let Some(node) = self.node.as_mut() {
            node.ensure(ev, dens, u, rho)?;
        }
        if !self.blocks_used() || (self.valid && same(&self.key_u, u) && same(&self.key_rho, rho)) {
            return Ok(());
        }
        self.key_u.clear();
        self.key_u.extend(u.iter().map(|v| v.to_bits()));
        self.key_rho.clear();
        self.key_rho.extend(rho.iter().map(|v| v.to_bits()));
        let (m, kinds) = (self.m, self.kinds);
        self.blocks.resize(ev.nodes * m * m, 0.0);
        let nc = 1usize << D;
        self.blocks.par_chunks_mut(m * m * TASK).enumerate().for_each(|(t, chunk)| {
            let mut h = [0.0; MAX_P * MAX_P];
            for (i, e) in chunk.chunks_mut(m * m).enumerate() {
                e.iter_mut().for_each(|x| *x = 0.0);
                let fields = ev.gather(t * TASK + i, u, rho);
                for pt in &ev.points {
                    let vars = &ev.vars[pt.kind as usize];
                    if !kinds[pt.kind as usize] || vars.is_empty() {
                        continue;
                    }
                    let p = Evaluator::<D>::point_vars(pt, &fields);
                    let w = vars.len();
                    dispatch_hessian(dens, pt.kind, &p, vars, &mut h[..w * w]);
                    let wv = pt.weight * ev.vol;
                    for (a, &ia) in vars.iter().enumerate() {
                        let (fa, ja) = (ia / (D + 1), ia % (D + 1));
                        for (b, &ib) in vars.iter().enumerate() {
                            let hab = wv * h[a * w + b];
                            if hab == 0.0 {
                                continue;
                            }
                            let (fb, jb) = (ib / (D + 1), ib % (D + 1));
                            for s in 0..nc {
                                let ca = hab * pt.interp[ja][s];
                                let row =
                                    &mut e[(fa * nc + s) * m + fb * nc..(fa * nc + s) * m + fb * nc + nc];
                                for (x, w2) in row.iter_mut().zip(&pt.interp[jb]) {
                                    *x += ca * w2;
                                }
                            }
                        }
                    }
                }
            }
        });
        self.valid = true;
        Ok(())
    }

    /// `out = ∂²L/∂(part)∂(u, ρ) · (du, dρ)` at the state of the last [`ensure`](Self::ensure)
    /// (`drho` empty: zero).
    pub(crate) fn product<const D: usize>(
        &self,
        ev: &Evaluator<D>,
        du: &[f64],
        drho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        let fields = Evaluator::<D>::part_fields(part);
        let (m, nc) = (self.m, 1usize << D);
        // Directions in ρ only enter through the ρ columns.
        let cols = if drho.is_empty() { 0..D * nc } else { 0..m };
        if self.blocks_used() {
            ev.assemble(fields.clone(), out, |c, acc| {
                let dirs = ev.gather(c, du, drho);
                let e = &self.blocks[c * m * m..(c + 1) * m * m];
                for f in fields.clone() {
                    for (s, a) in acc.iter_mut().enumerate().take(nc) {
                        let row = &e[(f * nc + s) * m..(f * nc + s + 1) * m];
                        a[f] = cols.clone().map(|r| row[r] * dirs[r / nc][r % nc]).sum();
                    }
                }
            });
        } else {
            out.iter_mut().for_each(|x| *x = 0.0);
        }
        if let Some(node) = &self.node {
            node.add_product::<D>(du, drho, part, out);
        }
    }

    /// The diagonal of $\partial^2 L/\partial u^2$ (`D × nodes`) at the cached state.
    pub(crate) fn velocity_diagonal<const D: usize>(&self, ev: &Evaluator<D>, out: &mut [f64]) {
        let (m, nc) = (self.m, 1usize << D);
        if self.blocks_used() {
            ev.assemble(0..D, out, |c, acc: &mut CellAcc| {
                let e = &self.blocks[c * m * m..(c + 1) * m * m];
                for f in 0..D {
                    for (s, a) in acc.iter_mut().enumerate().take(nc) {
                        let r = f * nc + s;
                        a[f] = e[r * m + r];
                    }
                }
            });
        } else {
            out.iter_mut().for_each(|x| *x = 0.0);
        }
        if let Some(node) = &self.node {
            node.add_velocity_diagonal::<D>(out);
        }
    }
}

/// The `W × W` Hessian of $\ell$ in the variables `vars` on [`Hyper<W>`] (`W ≥ vars.len()`),
/// into `out` (`vars.len()²` values, row-major); the gradient into `grad` if given; returns
/// the value of $\ell$.
pub(crate) fn hessian_w<const W: usize, const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    vars: &[usize],
    out: &mut [f64],
    grad: Option<&mut [f64]>,
) -> f64 {
    let mut x = [Hyper::<W>::cst(0.0); MAX_P];
    for (xi, &pi) in x.iter_mut().zip(p) {
        *xi = Hyper::cst(pi);
    }
    for (slot, &i) in vars.iter().enumerate() {
        x[i] = Hyper::var(p[i], slot);
    }
    let l = Evaluator::<D>::call(dens, kind, &x);
    let w = vars.len();
    let h = l.hessian();
    for a in 0..w {
        out[a * w..(a + 1) * w].copy_from_slice(&h[a][..w]);
    }
    if let Some(g) = grad {
        g[..w].copy_from_slice(&l.gradient()[..w]);
    }
    l.re()
}

/// The Hessian into `out` and the gradient into `grad` (`vars.len()` values); the value.
pub(crate) fn dispatch_hessian_gradient<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    vars: &[usize],
    out: &mut [f64],
    grad: &mut [f64],
) -> f64 {
    by_width!(vars.len(), hessian_w, dens, kind, p, vars, out, Some(grad))
}

pub(crate) fn dispatch_hessian<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    vars: &[usize],
    out: &mut [f64],
) {
    by_width!(vars.len(), hessian_w, dens, kind, p, vars, out, None);
}
