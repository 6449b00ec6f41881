//! Exact shooting ($\sigma = 0$): find $P_0$ with $Q(T; P_0) = Y$ by Gauss–Newton.
//!
//! The residual $r(P_0) = Q(T; P_0) - Y$ is square ($nD$ equations, $nD$ unknowns), so the
//! Gauss–Newton step is the Newton step $J\,\delta = -r$ with
//! $J = \partial Q(T)/\partial P_0$ assembled from the tangent-linear model: one forward
//! sweep carrying the $nD$ directions $(0, e_k)$. The step is solved by dense LU and halved
//! until $\lvert r\rvert_\infty$ decreases. Stops when $\lvert r\rvert_\infty \le$ `tol`.
//! The dense Jacobian costs $O((nD)^2)$ memory: this is for landmark sets up to a few
//! hundred points.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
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
}

impl Default for ExactParams {
    fn default() -> Self {
        Self { tol: 1e-12, max_iter: 30, max_halvings: 30 }
    }
}

/// The result of exact shooting.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactInfo {
    /// The initial momenta found.
    pub p0: Vec<f64>,
    /// Gauss–Newton iterations.
    pub iterations: usize,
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
        let mut p = p_init.to_vec();
        let residual = |q: &[f64], y: &[f64]| -> Vec<f64> { q.iter().zip(y).map(|(a, b)| a - b).collect() };
        let dirs: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut d = vec![0.0; 2 * m];
                d[m + k] = 1.0;
                d
            })
            .collect();
        let t = self.shooting.tangent(&self.template, &p, self.dt, self.steps, &dirs)?;
        let mut r = residual(&t.q, &self.target);
        let mut jac = t.dz;
        let mut residuals = vec![max_abs(&r)];
        for it in 0..params.max_iter {
            if residuals[it] <= params.tol {
                return Ok(ExactInfo {
                    p0: p,
                    iterations: it,
                    residuals,
                    wall_s: start.elapsed().as_secs_f64(),
                });
            }
            // J[i][k] = ∂Q(T)_i / ∂P0_k: column k is the Q part of direction k.
            let j = DMatrix::from_fn(m, m, |i, k| jac[k][i]);
            let rhs = DVector::from_iterator(m, r.iter().map(|v| -v));
            let delta = j.lu().solve(&rhs).ok_or(MatchError::Singular { iteration: it })?;
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..=params.max_halvings {
                let trial: Vec<f64> = p.iter().zip(delta.iter()).map(|(a, d)| a + step * d).collect();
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
            return Ok(ExactInfo {
                p0: p,
                iterations: params.max_iter,
                residuals,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        Err(MatchError::NotConverged { iterations: params.max_iter, residual: last })
    }
}
