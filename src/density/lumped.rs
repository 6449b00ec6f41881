//! The lumped fast path: a density with only a node part that does not depend on
//! $\nabla u$ (shallow water) has $\partial L/\partial u_k = V\,\partial\ell/\partial u\,(p^+_k)$,
//! so the inverse Legendre map decouples into one $D$-dimensional solve per node,
//! $$V\,\frac{\partial\ell}{\partial u}(u_k, \rho_k, \nabla^+\rho_k) = b_k,$$
//! by Newton with the $D\times D$ Hessian $H_k = V\,\partial^2\ell/\partial u^2$ (one
//! evaluation on [`Hyper<D>`](super::hyper::Hyper) per node and iteration gives both; for $\ell$
//! quadratic in $u$ the first iteration is exact). All nodes take a Newton step together
//! until $\lVert b - \partial L/\partial u\rVert_2 \le$ `tol` $\lVert b\rVert_2$. Its
//! derivative is $\delta u_k = H_k^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)_k$.

use rayon::prelude::*;

use super::eval::{Evaluator, Kind, MAX_P, TASK};
use super::hessian::hessian_w;
use super::legendre::{NewtonKrylovInfo, NewtonKrylovParams};
use super::Density;
use crate::lagrangian::LagrangianError;
use crate::linalg::small::{inverse, mat, store_vector, vector};

/// Whether `ev`'s density is lumped (module docs).
pub(crate) fn is_lumped<const D: usize>(ev: &Evaluator<D>) -> bool {
    let grad_u = |i: &usize| *i < D * (D + 1) && *i % (D + 1) != 0;
    ev.vars[Kind::Cell as usize].is_empty()
        && ev.points.iter().any(|p| p.kind == Kind::Node)
        && !ev.vars[Kind::Node as usize].iter().any(grad_u)
}

/// At node `k`: `V ∂ℓ/∂u` into `grad` and `V ∂²ℓ/∂u²` (row-major) into `hess`.
fn node_derivatives<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    u: &[f64],
    rho: &[f64],
    k: usize,
    grad: &mut [f64; 3],
    hess: &mut [f64; 9],
) {
    let pt = ev.points.iter().find(|p| p.kind == Kind::Node).expect("is_lumped checked the node part");
    let p: [f64; MAX_P] = Evaluator::<D>::point_vars(pt, &ev.gather(k, u, rho));
    let vars: [usize; D] = std::array::from_fn(|f| f * (D + 1));
    let mut h = [0.0; 9];
    let mut g = [0.0; 3];
    match D {
        1 => hessian_w::<1, D, L>(dens, Kind::Node, &p, &vars, &mut h[..D * D], Some(&mut g[..D])),
        2 => hessian_w::<2, D, L>(dens, Kind::Node, &p, &vars, &mut h[..D * D], Some(&mut g[..D])),
        _ => hessian_w::<3, D, L>(dens, Kind::Node, &p, &vars, &mut h[..D * D], Some(&mut g[..D])),
    }
    let wv = pt.weight * ev.vol;
    for (o, x) in grad.iter_mut().zip(&g).take(D) {
        *o = wv * x;
    }
    for (o, x) in hess.iter_mut().zip(&h).take(D * D) {
        *o = wv * x;
    }
}

/// One pass over the nodes: `at(k)` gives $(r_k, H_k)$; `x_k = H_k⁻¹ r_k` into `x`.
/// Returns $\sum_k |r_k|^2$ (summed in node order) and the first node where $H_k$ is
/// singular or not finite, with its first entry.
fn node_pass<const D: usize>(
    n: usize,
    at: impl Fn(usize) -> ([f64; 3], [f64; 9]) + Sync,
    x: &mut [f64],
) -> (f64, Option<(usize, f64)>) {
    let mut bad = vec![None; n.div_ceil(TASK)];
    let mut per_node = vec![[0.0; 4]; n];
    per_node.par_chunks_mut(TASK).zip(bad.par_iter_mut()).enumerate().for_each(|(t, (chunk, bad))| {
        for (i, out) in chunk.iter_mut().enumerate() {
            let k = t * TASK + i;
            let (r, h) = at(k);
            out[3] = r[..D].iter().map(|v| v * v).sum();
            let finite = h[..D * D].iter().all(|v| v.is_finite());
            match inverse(&mat::<D>(&h[..D * D])).filter(|_| finite) {
                Some(inv) => store_vector(&(inv * vector::<D>(&r[..D])), &mut out[..D]),
                None => {
                    bad.get_or_insert((k, h[0]));
                }
            }
        }
    });
    for (k, v) in per_node.iter().enumerate() {
        for f in 0..D {
            x[f * n + k] = v[f];
        }
    }
    (per_node.iter().map(|v| v[3]).sum(), bad.into_iter().flatten().next())
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Solve $\partial L/\partial u\,(u, \rho) = b$ for `u` (holding a guess), node by node.
pub(crate) fn solve<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    rho: &[f64],
    b: &[f64],
    u: &mut [f64],
    params: &NewtonKrylovParams,
) -> Result<NewtonKrylovInfo, LagrangianError> {
    let n = ev.nodes;
    let bnorm = norm(b);
    let mut info = NewtonKrylovInfo::default();
    let mut delta = vec![0.0; b.len()];
    loop {
        let uu: &[f64] = u;
        let (r2, bad) = node_pass::<D>(
            n,
            |k| {
                let (mut g, mut h) = ([0.0; 3], [0.0; 9]);
                node_derivatives(ev, dens, uu, rho, k, &mut g, &mut h);
                (std::array::from_fn(|f| if f < D { b[f * n + k] - g[f] } else { 0.0 }), h)
            },
            &mut delta,
        );
        if !r2.is_finite() {
            let i = delta.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(LagrangianError::NonFiniteAt { node: i % n, value: r2 });
        }
        let rel = if bnorm > 0.0 { r2.sqrt() / bnorm } else { r2.sqrt() };
        info.residuals.push(rel);
        if rel <= params.tol {
            return Ok(info);
        }
        if let Some((node, value)) = bad {
            return Err(LagrangianError::NonFiniteAt { node, value });
        }
        if info.newton >= params.max_newton {
            return Err(LagrangianError::NotConverged { iterations: info.newton, residual: rel });
        }
        u.iter_mut().zip(&delta).for_each(|(ui, di)| *ui += di);
        info.newton += 1;
    }
}

/// `du = H⁻¹ rhs` node by node, $H$ at $(u, \rho)$.
pub(crate) fn derivative<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    u: &[f64],
    rho: &[f64],
    rhs: &[f64],
    du: &mut [f64],
) -> Result<(), LagrangianError> {
    let n = ev.nodes;
    let at = |k| {
        let (mut g, mut h) = ([0.0; 3], [0.0; 9]);
        node_derivatives(ev, dens, u, rho, k, &mut g, &mut h);
        (std::array::from_fn(|f| if f < D { rhs[f * n + k] } else { 0.0 }), h)
    };
    match node_pass::<D>(n, at, du) {
        (_, Some((node, value))) => Err(LagrangianError::NonFiniteAt { node, value }),
        _ => Ok(()),
    }
}
