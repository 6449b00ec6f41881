//! The lumped fast path: a density with only a node part that does not depend on
//! $\nabla u$ (shallow water) has $\partial L/\partial u_k = V\,\partial\ell/\partial u\,(p^+_k)$,
//! so the inverse Legendre map decouples into one $D$-dimensional solve per node,
//! $$V\,\frac{\partial\ell}{\partial u}(u_k, \rho_k, \nabla^+\rho_k) = b_k,$$
//! by Newton with the $D\times D$ Hessian $H_k = V\,\partial^2\ell/\partial u^2$ (one
//! evaluation on [`Hyper<D>`](super::hyper::Hyper) per node and iteration gives both; for $\ell$
//! quadratic in $u$ the first iteration is exact). All nodes take a Newton step together
//! until $\lVert b - \partial L/\partial u\rVert_2 \le$ `tol` $\lVert b\rVert_2$. Its
//! derivative is $\delta u_k = H_k^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)_k$. A pointwise
//! density ([`super::pointwise`]) takes $\partial\ell/\partial u$ and $H_k$ from its
//! [`NodeCache`], which the solve leaves at the solution for the derivatives that follow.
//! Not converging in `max_newton` iterations, or iterates that leave the density's domain
//! after a finite guess (non-finite values: e.g. $b_k$ outside the range of
//! $\partial L/\partial u$), is [`LagrangianError::NotConvergedAt`], at the node of the
//! largest residual $|b_k - \partial L/\partial u_k|$, with that residual; a non-finite
//! value at the guess is [`LagrangianError::NonFiniteAt`] with the node and the density's
//! value there.

use rayon::prelude::*;

use super::eval::{Evaluator, Kind, MAX_P, TASK};
use super::hessian::hessian_w;
use super::legendre::{NewtonKrylovInfo, NewtonKrylovParams};
use super::pointwise::NodeCache;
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
    };
    let wv = pt.weight * ev.vol;
    for (o, x) in grad.iter_mut().zip(&g).take(D) {
        *o = wv * x;
    }
    for (o, x) in hess.iter_mut().zip(&h).take(D * D) {
        *o = wv * x;
    }
}

/// One pass over the nodes: `at(k)` gives $(r_k, H_k)$; `x_k = H_k⁻¹ r_k` into `x`.
/// Returns $\sum_k |r_k|^2$ (summed in node order), the node of the largest $|r_k|$ with
/// that value, and the first node where $H_k$ is not finite (with that entry) or singular
/// (with 0).
fn node_pass<const D: usize>(
    n: usize,
    at: impl Fn(usize) -> ([f64; 3], [f64; 9]) + Sync,
    x: &mut [f64],
) -> (f64, (usize, f64), Option<(usize, f64)>) {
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
                // A non-finite entry, or 0 for a singular H_k.
                None => {
                    bad.get_or_insert((
                        k,
                        h[..D * D].iter().copied().find(|v| !v.is_finite()).unwrap_or(0.0),
                    ));
                }
            }
        }
    });
    for (k, v) in per_node.iter().enumerate() {
        for f in 0..D {
            x[f * n + k] = v[f];
        }
    }
    let worst = (0..n).max_by(|&i, &j| per_node[i][3].total_cmp(&per_node[j][3])).unwrap_or(0);
    let r2 = per_node.iter().map(|v| v[3]).sum();
    (r2, (worst, per_node[worst][3].sqrt()), bad.into_iter().flatten().next())
}

fn residual_norm(r: &[f64; 3]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The residual $b_k - V\partial\ell/\partial u$ and $H_k$ at node `k`: from the held
/// [`NodeCache`] when there is one, else by one evaluation.
fn residual_at<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    cache: Option<&NodeCache>,
    (u, rho, b): (&[f64], &[f64], &[f64]),
    k: usize,
) -> ([f64; 3], [f64; 9]) {
    let n = ev.nodes;
    let (g, h) = match cache {
        Some(c) => {
            let (g, h, _) = c.velocity_block::<D>(k);
            (g, h)
        }
        None => {
            let (mut g, mut h) = ([0.0; 3], [0.0; 9]);
            node_derivatives(ev, dens, u, rho, k, &mut g, &mut h);
            (g, h)
        }
    };
    (std::array::from_fn(|f| if f < D { b[f * n + k] - g[f] } else { 0.0 }), h)
}

/// Solve $\partial L/\partial u\,(u, \rho) = b$ for `u` (holding a guess), node by node;
/// a pointwise density's `cache` is left at the solution.
pub(crate) fn solve<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    mut cache: Option<&mut NodeCache>,
    rho: &[f64],
    b: &[f64],
    u: &mut [f64],
    params: &NewtonKrylovParams,
) -> Result<NewtonKrylovInfo, LagrangianError> {
    let n = ev.nodes;
    let bnorm = norm(b);
    let mut info = NewtonKrylovInfo::default();
    let mut delta = vec![0.0; b.len()];
    // The last finite residual and its largest node: where a diverging iteration is reported.
    let mut last = (f64::NAN, (0, f64::NAN));
    loop {
        let uu: &[f64] = u;
        let evaluated = match cache.as_deref_mut() {
            Some(c) => c.ensure(ev, dens, uu, rho),
            None => Ok(()),
        };
        let held = cache.as_deref();
        let (r2, worst, bad) = match evaluated {
            Ok(()) => node_pass::<D>(n, |k| residual_at(ev, dens, held, (uu, rho, b), k), &mut delta),
            Err((node, value)) => (f64::NAN, (node, value), None),
        };
        if !r2.is_finite() {
            let (node, value) = match evaluated {
                Err(at) => at,
                Ok(()) => {
                    let i = delta.iter().position(|v| !v.is_finite()).unwrap_or(0);
                    (i % n, node_value(ev, dens, uu, rho, i % n))
                }
            };
            return Err(match info.newton {
                0 => LagrangianError::NonFiniteAt { node, value },
                // The guess was finite: the Newton iterates left the density's domain.
                iterations => {
                    let (residual, (node, value)) = last;
                    LagrangianError::NotConvergedAt { iterations, residual, node, value }
                }
            });
        }
        let rel = if bnorm > 0.0 { r2.sqrt() / bnorm } else { r2.sqrt() };
        info.residuals.push(rel);
        if rel <= params.tol {
            return Ok(info);
        }
        match bad {
            Some((node, value)) if !value.is_finite() && info.newton == 0 => {
                return Err(LagrangianError::NonFiniteAt { node, value })
            }
            // Singular H_k, or iterates that left the density's domain: no Newton step.
            Some((node, _)) => {
                let value = residual_norm(&residual_at(ev, dens, held, (uu, rho, b), node).0);
                let (iterations, residual) = (info.newton, rel);
                return Err(LagrangianError::NotConvergedAt { iterations, residual, node, value });
            }
            None => {}
        }
        if info.newton >= params.max_newton {
            let (node, value) = worst;
            return Err(LagrangianError::NotConvergedAt {
                iterations: info.newton,
                residual: rel,
                node,
                value,
            });
        }
        last = (rel, worst);
        u.iter_mut().zip(&delta).for_each(|(ui, di)| *ui += di);
        info.newton += 1;
    }
}

/// $\ell_{\rm node}$ at node `k` (for an error message).
fn node_value<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    u: &[f64],
    rho: &[f64],
    k: usize,
) -> f64 {
    let pt = ev.points.iter().find(|p| p.kind == Kind::Node).expect("is_lumped checked the node part");
    Evaluator::<D>::call(dens, Kind::Node, &Evaluator::<D>::point_vars(pt, &ev.gather(k, u, rho)))
}

/// `du = H⁻¹ (rhs − ∂²L/∂u∂ρ dρ)` node by node, $H$ at $(u, \rho)$: from the held
/// `cache` of a pointwise density (with its $\partial^2_{u\rho}$ term), else by evaluation
/// (`rhs` then already holds that term).
pub(crate) fn derivative<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    cache: Option<&NodeCache>,
    (u, rho, drho): (&[f64], &[f64], &[f64]),
    rhs: &[f64],
    du: &mut [f64],
) -> Result<(), LagrangianError> {
    let n = ev.nodes;
    let at = |k| match cache {
        Some(c) => {
            let (_, h, hur) = c.velocity_block::<D>(k);
            let dr = drho.get(k).copied().unwrap_or(0.0);
            (std::array::from_fn(|f| if f < D { rhs[f * n + k] - hur[f] * dr } else { 0.0 }), h)
        }
        None => {
            let (mut g, mut h) = ([0.0; 3], [0.0; 9]);
            node_derivatives(ev, dens, u, rho, k, &mut g, &mut h);
            (std::array::from_fn(|f| if f < D { rhs[f * n + k] } else { 0.0 }), h)
        }
    };
    match node_pass::<D>(n, at, du) {
        (_, _, Some((node, value))) => Err(LagrangianError::NonFiniteAt { node, value }),
        _ => Ok(()),
    }
}
