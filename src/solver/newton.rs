//! Matrix-free Newton–Krylov on $F(x) = x - G(x)$ with backtracking line search.

use super::{
    effective_tol, residual, FixedPointProblem, SolveError, SolveInfo, SolverKind, SolverParams,
    SolverWorkspace,
};
use crate::linalg::gmres::{gmres, GmresParams, GmresWorkspace};

/// Newton buffers.
#[derive(Debug, Default)]
pub struct NewtonWorkspace {
    rhs: Vec<f64>,
    step: Vec<f64>,
    trial: Vec<f64>,
    gtrial: Vec<f64>,
    jv: Vec<f64>,
    weights: Vec<f64>,
    gmres: GmresWorkspace,
}

/// Newton from `ws.x`, adding its counts to `info`.
pub(super) fn newton<P: FixedPointProblem>(
    problem: &mut P,
    params: &SolverParams,
    ws: &mut SolverWorkspace,
    info: &mut SolveInfo,
) -> Result<(), SolveError> {
    let solver = SolverKind::Newton;
    let n = problem.dim();
    let nw = &mut ws.newton;
    nw.rhs.resize(n, 0.0);
    nw.step.resize(n, 0.0);
    nw.trial.resize(n, 0.0);
    nw.gtrial.resize(n, 0.0);
    nw.jv.resize(n, 0.0);
    problem.map(&ws.x, &mut ws.gx, false).map_err(|error| SolveError::Map {
        solver,
        iterations: info.iterations,
        error,
    })?;
    info.map_evals += 1;
    let mut r = residual(problem.weights(), &ws.x, &ws.gx);
    info.residual = r;
    if info.map_evals == 1 {
        info.initial_residual = r;
    }
    nw.weights.clear();
    nw.weights.extend_from_slice(problem.weights());
    let weights = &nw.weights;
    for _ in 0..params.max_iter {
        if r <= effective_tol(params.tol, &nw.weights, &ws.gx) {
            return Ok(());
        }
        if !r.is_finite() {
            return Err(SolveError::Diverged { solver, iterations: info.iterations, residual: r });
        }
        info.iterations += 1;
        // (I - G') δ = G(x) - x
        for ((b, g), x) in nw.rhs.iter_mut().zip(&ws.gx).zip(&ws.x) {
            *b = g - x;
        }
        let rtol = (0.1 * r.sqrt()).clamp(1e-10, 1e-2);
        let mut jac_evals = 0;
        let jv = &mut nw.jv;
        let g = gmres(
            |v: &[f64], out: &mut [f64]| {
                problem.map_derivative(v, jv)?;
                jac_evals += 1;
                for ((o, vi), j) in out.iter_mut().zip(v).zip(jv.iter()) {
                    *o = vi - j;
                }
                Ok(())
            },
            &nw.rhs,
            weights,
            &mut nw.step,
            GmresParams { rtol, restart: params.krylov_dim, max_matvecs: params.max_krylov },
            &mut nw.gmres,
        )
        .map_err(|error| SolveError::Map { solver, iterations: info.iterations, error })?;
        info.jacobian_evals += jac_evals;
        // An inexact step is still a descent direction for the line search to test.
        let _ = g.converged;
        // Backtracking: accept the first λ that reduces the residual; the last trial is kept
        // even if none does, so the problem's cache matches the iterate.
        // Armijo backtracking on the weighted 2-norm (for which the Newton direction is a
        // descent direction); convergence is judged on the max-norm residual.
        let merit0 = merit(weights, &ws.x, &ws.gx);
        let mut lambda = 1.0;
        let mut accepted = false;
        let mut last = f64::NAN;
        for _ in 0..10 {
            for ((t, x), d) in nw.trial.iter_mut().zip(&ws.x).zip(&nw.step) {
                *t = x + lambda * d;
            }
            problem.map(&nw.trial, &mut nw.gtrial, false).map_err(|error| SolveError::Map {
                solver,
                iterations: info.iterations,
                error,
            })?;
            info.map_evals += 1;
            last = residual(weights, &nw.trial, &nw.gtrial);
            let merit_trial = merit(weights, &nw.trial, &nw.gtrial);
            if last.is_finite() && merit_trial < (1.0 - 1e-4 * lambda) * merit0 {
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            // No descent: either the iterate is at the round-off floor of the map, or Newton
            // has failed.
            let map_err = |error| SolveError::Map { solver, iterations: info.iterations, error };
            let floor = super::at_round_off_floor(
                problem,
                &ws.x,
                &mut ws.gx,
                weights,
                r,
                params.tol,
                &mut nw.trial,
                &mut nw.gtrial,
            )
            .map_err(map_err)?;
            info.map_evals += 2;
            if floor {
                info.residual = r;
                return Ok(());
            }
            return Err(SolveError::Diverged { solver, iterations: info.iterations, residual: r });
        }
        r = last;
        std::mem::swap(&mut ws.x, &mut nw.trial);
        std::mem::swap(&mut ws.gx, &mut nw.gtrial);
        info.residual = r;
    }
    if r <= effective_tol(params.tol, &nw.weights, &ws.gx) {
        return Ok(());
    }
    Err(SolveError::NotConverged { solver, iterations: info.iterations, residual: r })
}

/// Weighted root-mean-square of `gx - x`.
fn merit(weights: &[f64], x: &[f64], gx: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let s: f64 = x.iter().zip(gx).zip(weights).map(|((a, b), w)| ((b - a) * w).powi(2)).sum();
    (s / n).sqrt()
}
