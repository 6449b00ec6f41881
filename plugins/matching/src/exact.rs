//! Exact shooting ($\sigma = 0$): find $P_0$ with $Q(T; P_0) = Y$ by Gauss–Newton.
//!
//! The residual $r(P_0) = Q(T; P_0) - Y$ is square ($nD$ equations, $nD$ unknowns), so the
//! Gauss–Newton step is the Newton step $J\,\delta = -r$ with
//! $J = \partial Q(T)/\partial P_0$ assembled from the tangent-linear model: one forward
//! sweep carrying the $nD$ directions $(0, e_k)$. The step is solved by dense LU and halved
//! until $\lvert r\rvert_\infty$ decreases. Stops when $\lvert r\rvert_\infty \le$ `tol`.
//! Up to [`ExactParams::matrix_free_above`] unknowns the Jacobian is assembled (one sweep
//! with $nD$ directions, $O((nD)^2)$ memory) and the step solved by dense LU; above it the
//! step is solved by GMRES ([`vpm::linalg::gmres`]) whose products $J v$ are tangent sweeps
//! of one direction each, with forcing $\eta_k = \min(10^{-2}, \lvert r_k\rvert_\infty)$ and a floor
//! of `gmres_rtol` (inexact Newton): $O(nD)$ memory.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use vpm::linalg::gmres::{gmres, GmresParams, GmresWorkspace};
use vpm::{FluidLagrangian, VpmDistribution};

use crate::landmarks::{Landmarks, MatchError};

/// Parameters of exact shooting.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactParams {
    /// Stop when $\max_i \lvert Q(T)_i - Y_i\rvert \le$ `tol` (position units).
    pub tol: f64,
    /// Most Gauss–Newton iterations.
    pub max_iter: usize,
    /// Most step halvings per iteration.
    pub max_halvings: usize,
    /// Above this many unknowns the Gauss–Newton step is solved matrix-free by GMRES.
    pub matrix_free_above: usize,
    /// Smallest GMRES relative residual of a matrix-free step.
    pub gmres_rtol: f64,
    /// Most tangent sweeps per matrix-free step.
    pub max_products: usize,
}

impl Default for ExactParams {
    fn default() -> Self {
        Self {
            tol: 1e-12,
            max_iter: 30,
            max_halvings: 30,
            matrix_free_above: 256,
            gmres_rtol: 1e-12,
            max_products: 400,
        }
    }
}

/// The result of exact shooting.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactInfo {
    /// The initial momenta found.
    pub p0: Vec<f64>,
    /// Gauss–Newton iterations.
    pub iterations: usize,
    /// Tangent sweeps of one direction each (matrix-free steps; 0 for dense ones).
    pub products: usize,
    /// $\lvert r\rvert_\infty$ after each iteration (the first entry: at the start).
    pub residuals: Vec<f64>,
    /// Wall time in seconds.
    pub wall_s: f64,
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Landmarks<D, L, X> {
    /// Solve $Q(T; P_0) = Y$ from the guess `p_init`.
    pub fn shoot_exact(&mut self, p_init: &[f64], params: &ExactParams) -> Result<ExactInfo, MatchError> {
        self.check(p_init)?;
        if !(params.tol.is_finite() && params.tol > 0.0) {
            return Err(MatchError::BadInput { reason: format!("tol = {}: must be > 0", params.tol) });
        }
        let start = Instant::now();
        let m = self.dim();
        let dense = m <= params.matrix_free_above;
        let dirs: Vec<Vec<f64>> = if dense { (0..m).map(|k| unit(m, k)).collect() } else { Vec::new() };
        let mut p = p_init.to_vec();
        let t = self.shooting.tangent(&self.template, &p, self.dt, self.steps, &dirs)?;
        let mut r = residual(&t.q, &self.target);
        let mut jac = t.dz;
        let mut residuals = vec![max_abs(&r)];
        let mut products = 0;
        for it in 0..params.max_iter {
            if residuals[it] <= params.tol {
                let wall_s = start.elapsed().as_secs_f64();
                return Ok(ExactInfo { p0: p, iterations: it, products, residuals, wall_s });
            }
            let delta = if dense {
                // J[i][k] = ∂Q(T)_i / ∂P0_k: column k is the Q part of direction k.
                let j = DMatrix::from_fn(m, m, |i, k| jac[k][i]);
                let rhs = DVector::from_iterator(m, r.iter().map(|v| -v));
                j.lu().solve(&rhs).ok_or(MatchError::Singular { iteration: it })?.as_slice().to_vec()
            } else {
                let rtol = residuals[it].min(1e-2).max(params.gmres_rtol);
                let (d, used) = self.matrix_free_step(&p, &r, rtol, params)?;
                products += used;
                d
            };
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..=params.max_halvings {
                let trial: Vec<f64> = p.iter().zip(&delta).map(|(a, d)| a + step * d).collect();
                if let Ok(t) = self.shooting.tangent(&self.template, &trial, self.dt, self.steps, &dirs) {
                    let rt = residual(&t.q, &self.target);
                    if max_abs(&rt) < residuals[it] {
                        (p, r, jac) = (trial, rt, t.dz);
                        accepted = true;
                        break;
                    }
                }
                step *= 0.5;
            }
            if !accepted {
                return Err(MatchError::NotConverged { iterations: it, residual: residuals[it] });
            }
            residuals.push(max_abs(&r));
        }
        let last = *residuals.last().unwrap_or(&f64::INFINITY);
        if last <= params.tol {
            let wall_s = start.elapsed().as_secs_f64();
            return Ok(ExactInfo { p0: p, iterations: params.max_iter, products, residuals, wall_s });
        }
        Err(MatchError::NotConverged { iterations: params.max_iter, residual: last })
    }

    /// Solve $J\delta = -r$ by GMRES with tangent sweeps as products.
    fn matrix_free_step(
        &mut self,
        p: &[f64],
        r: &[f64],
        rtol: f64,
        params: &ExactParams,
    ) -> Result<(Vec<f64>, usize), MatchError> {
        let m = r.len();
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let mut delta = vec![0.0; m];
        let (template, dt, steps) = (&self.template, self.dt, self.steps);
        let shooting = &mut self.shooting;
        let product = |v: &[f64], out: &mut [f64]| -> Result<(), MatchError> {
            let mut d = vec![0.0; 2 * m];
            d[m..].copy_from_slice(v);
            let t = shooting.tangent(template, p, dt, steps, &[d])?;
            out.copy_from_slice(&t.dz[0][..m]);
            Ok(())
        };
        let gp =
            GmresParams { rtol, restart: params.max_products.min(100), max_matvecs: params.max_products };
        let info = gmres(product, &rhs, &vec![1.0; m], &mut delta, gp, &mut GmresWorkspace::default())?;
        Ok((delta, info.matvecs))
    }
}

fn unit(m: usize, k: usize) -> Vec<f64> {
    let mut d = vec![0.0; 2 * m];
    d[m + k] = 1.0;
    d
}

fn residual(q: &[f64], y: &[f64]) -> Vec<f64> {
    q.iter().zip(y).map(|(a, b)| a - b).collect()
}
