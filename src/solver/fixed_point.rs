//! Fixed-point (Picard) iteration with optional Anderson acceleration.
//!
//! Stops when the weighted residual $r_k = \lVert G(x_k) - x_k \rVert_w$ is at most the
//! tolerance, or (plain Picard) when the contraction bound on the error of the returned
//! $G(x_k)$, $\theta_k/(1-\theta_k)\, r_k$ with the observed rate $\theta_k = r_k/r_{k-1}$, is
//! at most a tenth of it. Plain Picard that stalls, or runs out of iterations, at the measured
//! round-off floor of the map (see [`super::at_round_off_floor`]) succeeds there, as Newton
//! does: a long run at a tolerance the arithmetic cannot always resolve finishes.

use nalgebra::{DMatrix, DVector};

use super::{
    effective_tol, residual, FixedPointProblem, SolveError, SolveInfo, SolverKind, SolverParams,
    SolverWorkspace,
};

/// Anderson history: differences of residuals $f = G(x) - x$ and of outputs $G(x)$.
#[derive(Debug, Default)]
pub struct AndersonWorkspace {
    df: Vec<Vec<f64>>,
    dg: Vec<Vec<f64>>,
    f_prev: Vec<f64>,
    g_prev: Vec<f64>,
    f_cur: Vec<f64>,
}

/// Picard iteration from `ws.x`. With `for_auto` it gives up early when convergence is
/// slow (see [`SolverParams::stall_factor`]). Returns the error together with the counts so
/// far (for `auto`).
pub(super) fn fixed_point<P: FixedPointProblem>(
    problem: &mut P,
    params: &SolverParams,
    ws: &mut SolverWorkspace,
    for_auto: bool,
) -> Result<SolveInfo, (SolveError, SolveInfo)> {
    let solver = if for_auto { SolverKind::Auto } else { SolverKind::FixedPoint };
    let n = problem.dim();
    let depth = params.anderson_depth;
    let mut info = SolveInfo::default();
    let mut chained = false;
    let mut first = f64::NAN;
    let mut prev = f64::INFINITY;
    let mut stalled = 0;
    let aw = &mut ws.anderson;
    if depth > 0 {
        aw.df.clear();
        aw.dg.clear();
        aw.f_prev.resize(n, 0.0);
        aw.g_prev.resize(n, 0.0);
        aw.f_cur.resize(n, 0.0);
    }
    for it in 0..params.max_iter {
        if let Err(error) = problem.map(&ws.x, &mut ws.gx, chained) {
            return Err((SolveError::Map { solver, iterations: it, error }, info));
        }
        info.map_evals += 1;
        info.iterations = it + 1;
        let r = residual(problem.weights(), &ws.x, &ws.gx);
        info.residual = r;
        if info.map_evals == 1 {
            info.initial_residual = r;
        }
        if r.is_nan() {
            return Err((SolveError::Diverged { solver, iterations: it + 1, residual: r }, info));
        }
        let tol = effective_tol(params.tol, problem.weights(), &ws.gx);
        if r <= tol || (depth == 0 && contraction_bound(r, prev) <= CONTRACTION_SAFETY * tol) {
            return Ok(info);
        }
        if it == 0 {
            first = r;
        }
        if r > 1e6 * first.max(params.tol) || !r.is_finite() {
            return Err((SolveError::Diverged { solver, iterations: it + 1, residual: r }, info));
        }
        // Plain fixed point gives up only when the residual stops decreasing; `auto` also
        // switches when it decreases too slowly (by less than `stall_factor` per iteration).
        let threshold = if for_auto { params.stall_factor * prev } else { prev };
        stalled = if r >= threshold { stalled + 1 } else { 0 };
        if stalled >= params.stall_window {
            if !for_auto
                && floor_reached(problem, ws, r, params.tol).map_err(|error| map_error(error, &info))?
            {
                info.map_evals += 2;
                return Ok(info);
            }
            let e = if r > first {
                SolveError::Diverged { solver, iterations: it + 1, residual: r }
            } else {
                SolveError::NotConverged { solver, iterations: it + 1, residual: r }
            };
            return Err((e, info));
        }
        prev = r;
        if depth == 0 {
            std::mem::swap(&mut ws.x, &mut ws.gx);
            chained = true;
        } else {
            anderson_update(aw, depth, &mut ws.x, &ws.gx, it);
            chained = false;
        }
    }
    if !for_auto && depth == 0 && info.iterations > 0 {
        // The last map is in `ws.gx` at the iterate before the swap: undo it and test.
        std::mem::swap(&mut ws.x, &mut ws.gx);
        let r = info.residual;
        if floor_reached(problem, ws, r, params.tol).map_err(|error| map_error(error, &info))? {
            info.map_evals += 2;
            return Ok(info);
        }
    }
    Err((SolveError::NotConverged { solver, iterations: info.iterations, residual: info.residual }, info))
}

/// The round-off floor test at `ws.x` (with `ws.gx` = its map) for plain Picard.
fn floor_reached<P: FixedPointProblem>(
    problem: &mut P,
    ws: &mut SolverWorkspace,
    r: f64,
    tol: f64,
) -> Result<bool, super::MapError> {
    let SolverWorkspace { x, gx, floor: (w, trial, gtrial), .. } = ws;
    w.clear();
    w.extend_from_slice(problem.weights());
    super::at_round_off_floor(problem, x, gx, w, r, tol, trial, gtrial)
}

fn map_error(error: super::MapError, info: &SolveInfo) -> (SolveError, SolveInfo) {
    (SolveError::Map { solver: SolverKind::FixedPoint, iterations: info.iterations, error }, *info)
}

/// Plain Picard stops early on the a-posteriori bound of a contraction: with the observed
/// rate $\theta = r_k / r_{k-1} < 1$ the returned $G(x_k)$ lies within
/// $\theta/(1-\theta)\, r_k$ of the fixed point (Hairer & Wanner, *Solving ODEs II*, IV.8),
/// and the bound must be below this fraction of the tolerance (the rate is estimated).
const CONTRACTION_SAFETY: f64 = 0.1;

/// $\theta/(1-\theta)\, r$ with $\theta = r / r_{\text{prev}}$; infinite unless $r < r_{\text{prev}}$.
fn contraction_bound(r: f64, prev: f64) -> f64 {
    if r < prev && prev.is_finite() {
        let theta = r / prev;
        theta / (1.0 - theta) * r
    } else {
        f64::INFINITY
    }
}

/// One Anderson (type II) step: $x \leftarrow G(x) - \Delta G\,\gamma$ with
/// $\gamma = \arg\min \lVert f - \Delta F \gamma \rVert_2$.
fn anderson_update(aw: &mut AndersonWorkspace, depth: usize, x: &mut [f64], gx: &[f64], it: usize) {
    for ((f, a), b) in aw.f_cur.iter_mut().zip(gx.iter()).zip(x.iter()) {
        *f = a - b;
    }
    if it > 0 {
        let mut df = if aw.df.len() == depth { aw.df.remove(0) } else { vec![0.0; x.len()] };
        let mut dg = if aw.dg.len() == depth { aw.dg.remove(0) } else { vec![0.0; x.len()] };
        for i in 0..x.len() {
            df[i] = aw.f_cur[i] - aw.f_prev[i];
            dg[i] = gx[i] - aw.g_prev[i];
        }
        aw.df.push(df);
        aw.dg.push(dg);
    }
    aw.f_prev.copy_from_slice(&aw.f_cur);
    aw.g_prev.copy_from_slice(gx);
    let m = aw.df.len();
    x.copy_from_slice(gx);
    if m == 0 {
        return;
    }
    // Normal equations (small m): (ΔFᵀΔF + εI) γ = ΔFᵀ f.
    let mut a = DMatrix::<f64>::zeros(m, m);
    let mut rhs = DVector::<f64>::zeros(m);
    for i in 0..m {
        for j in 0..=i {
            let v: f64 = aw.df[i].iter().zip(&aw.df[j]).map(|(p, q)| p * q).sum();
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
        rhs[i] = aw.df[i].iter().zip(&aw.f_cur).map(|(p, q)| p * q).sum();
    }
    let scale = (0..m).map(|i| a[(i, i)]).fold(0.0, f64::max);
    for i in 0..m {
        a[(i, i)] += 1e-12 * scale.max(f64::MIN_POSITIVE);
    }
    if let Some(gamma) = a.cholesky().map(|c| c.solve(&rhs)) {
        for (j, dg) in aw.dg.iter().enumerate() {
            let gj = gamma[j];
            for (xi, d) in x.iter_mut().zip(dg) {
                *xi -= gj * d;
            }
        }
    }
}
