//! The quadratic fast path: the circulant $H = \partial^2 L/\partial u^2$ of a density
//! quadratic in $u$ with constant coefficients, read off one Hessian–vector product.
//!
//! With constant coefficients $H$ commutes with translations, so its column at node 0,
//! $H e_{0}$, is its stencil. A stencil entry at offset $o$ is kept as the separable term
//! $c_o \bigotimes_a s_{|o_a|}$ ($s_0 = [1]$, $s_r$ = weight 1 at distance $r$), which needs
//! the entries at $(\pm o_0, \pm o_1, \dots)$ equal; the components must decouple and share
//! the stencil. Then [`verify`] checks $\partial L/\partial u\,(u, \rho) = Hu$ at a
//! pseudo-random $(u, \rho)$: a density that is not quadratic, or whose coefficients depend
//! on $\rho$ or $x$, fails it.

use std::collections::BTreeMap;

use super::eval::{pseudo_random, Evaluator, Part};
use super::hessian::PointHessians;
use super::Density;
use crate::grid::{Grid, GridField};
use crate::linalg::circulant::{CirculantError, CirculantOperator, SeparableTerm};

/// Why the density has no circulant Hessian (the message says where).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum NotCirculant {
    /// The stencil or the check failed; `defect` relative.
    Defect { what: &'static str, defect: f64 },
    /// The stencil is not positive definite (or too wide).
    Operator(CirculantError),
}

/// The column $H e_{c,0}$ at $u = 0$ and density `rho`.
fn column<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    n: usize,
    rho: &[f64],
    comp: usize,
) -> Vec<f64> {
    let u = vec![0.0; D * n];
    let mut du = vec![0.0; D * n];
    du[comp * n] = 1.0;
    let mut out = vec![0.0; D * n];
    let mut hess = PointHessians::new(ev, [true, true]);
    if hess.ensure(ev, dens, &u, rho).is_err() {
        return vec![f64::NAN; D * n];
    }
    hess.product(ev, &du, &[], Part::Velocity, &mut out);
    out
}

/// Signed offset of node `k` from node 0 (wrapped to `-n/2 < o ≤ n/2`).
fn offset<const D: usize>(grid: &Grid<D>, k: usize) -> [i64; D] {
    let idx = grid.unflat(k);
    let cells = grid.cells();
    std::array::from_fn(|a| {
        let (i, n) = (idx[a] as i64, cells[a] as i64);
        if 2 * i > n {
            i - n
        } else {
            i
        }
    })
}

/// The separable terms of $H$, or why there are none.
pub(crate) fn detect<const D: usize, L: Density<D>>(
    grid: &Grid<D>,
    ev: &Evaluator<D>,
    dens: &L,
) -> Result<CirculantOperator<D>, NotCirculant> {
    let n = grid.nodes();
    let rho: Vec<f64> = if dens.uses_density() { vec![1.0; n] } else { Vec::new() };
    let col0 = column(ev, dens, n, &rho, 0);
    let scale = col0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(NotCirculant::Defect { what: "H has a zero or non-finite column", defect: 1.0 });
    }
    let tol = 1e-13 * scale;
    let mut groups: BTreeMap<Vec<i64>, f64> = BTreeMap::new();
    for c in 0..D {
        let col = if c == 0 { col0.clone() } else { column(ev, dens, n, &rho, c) };
        for (k, &v) in col.iter().enumerate() {
            let (comp, node) = (k / n, k % n);
            let expect = if comp == c { col0[node] } else { 0.0 };
            if (v - expect).abs() > tol {
                return Err(NotCirculant::Defect {
                    what: "velocity components couple or differ",
                    defect: (v - expect).abs() / scale,
                });
            }
        }
    }
    for (k, &v) in col0[..n].iter().enumerate() {
        if v.abs() <= tol {
            continue;
        }
        let key: Vec<i64> = offset(grid, k).iter().map(|o| o.abs()).collect();
        match groups.get(&key) {
            Some(&w) if (w - v).abs() > tol => {
                return Err(NotCirculant::Defect {
                    what: "stencil not symmetric per axis",
                    defect: (w - v).abs() / scale,
                });
            }
            _ => {
                groups.insert(key, v);
            }
        }
    }
    let terms = groups
        .into_iter()
        .map(|(key, coef)| SeparableTerm {
            coef,
            stencils: std::array::from_fn(|a| {
                let r = key[a] as usize;
                let mut s = vec![0.0; r + 1];
                s[r] = 1.0;
                s
            }),
        })
        .collect();
    CirculantOperator::new(grid.clone(), terms).map_err(NotCirculant::Operator)
}

/// Relative defect of $\partial L/\partial u = Hu$ at a pseudo-random $(u, \rho)$.
pub(crate) fn verify<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    op: &CirculantOperator<D>,
    n: usize,
) -> f64 {
    let u = GridField::<D>::from_vec(n, pseudo_random(D * n, 7));
    let rho: Vec<f64> =
        if dens.uses_density() { pseudo_random(n, 11).iter().map(|r| 1.0 + r).collect() } else { Vec::new() };
    let mut grad = vec![0.0; D * n];
    ev.gradient(dens, u.as_slice(), &rho, Part::Velocity, &mut grad);
    let mut hu = GridField::<D>::zeros(n);
    op.apply(&u, &mut hu);
    let scale = hu.max_abs().max(f64::MIN_POSITIVE);
    grad.iter().zip(hu.as_slice()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}
