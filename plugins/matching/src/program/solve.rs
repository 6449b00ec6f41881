//! The matching run for one dimension and basis: the scene's integrator as a shooting map
//! ([`vpm::adjoint::Shooting`] over the model's boxed Lagrangian), the problem of
//! `matching.kind` (landmarks; curves and surfaces through their currents) and
//! `matching.sigma`, its solution, and the grid lines carried by the flow of the solution.

use std::path::Path;

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_driver::{CliError, CliResult, Configured, DynLagrangian, ModelFor, Resolved};

use super::inputs::Spec;
use crate::{
    minimize_observed, Currents, Curves, Evaluation, ExactParams, GaussNewtonParams, IterHook, IterRow,
    Landmarks, MatchError, MatchParams, MatchResult, MatchingProblem, Optimizer, Polyline,
};

type Shoot<const D: usize, K> = Shooting<D, DynLagrangian<D>, BSplineDistribution<D, K>>;

/// What a matching run found.
pub struct Outcome {
    /// `lbfgs`, `gauss-newton` or `exact-shooting`.
    pub optimizer: &'static str,
    /// The initial momenta found (n d) and the template shot with them to T.
    pub p0: Vec<f64>,
    pub q: Vec<f64>,
    /// $\nabla_{P_0} J$ at `p0` (empty for exact shooting).
    pub gradient: Vec<f64>,
    /// Grid lines carried by the flow (2D, 3D): (lines, points per line, coordinates).
    pub grid_lines: Option<(usize, usize, Vec<f64>)>,
    /// One row per iteration (L-BFGS; empty for exact shooting).
    pub rows: Vec<IterRow>,
    /// Exact shooting: max |Q(T) − Y| after each Gauss–Newton iteration (the first: at the start).
    pub residuals: Vec<f64>,
    /// Whether `matching.csv` was written while optimising.
    pub csv_written: bool,
    pub reason: String,
    pub iterations: u64,
    pub evaluations: usize,
    pub converged: bool,
    /// $J$, $E$, $D$ and $\lvert\nabla J\rvert_2$ at `p0` (NaN for exact shooting).
    pub objective: f64,
    pub energy: f64,
    pub data: f64,
    pub grad_norm: f64,
    /// $\lvert\nabla J\rvert_2$ at the initial guess (NaN for exact shooting).
    pub grad_norm_initial: f64,
    /// L-BFGS restarts after a failed line search, or rejected Gauss–Newton trial steps.
    pub restarts: usize,
    /// Tangent-linear directions swept (Gauss–Newton).
    pub tangent_directions: usize,
}

/// A matching error as the program's: bad input exits 2, anything else 3.
pub fn match_err(e: MatchError) -> CliError {
    match e {
        MatchError::BadInput { reason } => CliError::input(format!("matching: {reason}")),
        e => CliError::run(format!("matching failed: {e}")),
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The scene's integrator as a shooting map, with `matching.mass_file`'s masses for a model
/// with density (checked to cover the grid: the inverse Legendre map at the template).
pub(crate) fn shooting<const D: usize, K: Basis1d>(
    res: &Resolved,
    grid: &Grid<D>,
    spec: &Spec,
) -> CliResult<Shoot<D, K>>
where
    dyn Configured: ModelFor<D>,
{
    let lag = res.lagrangian(grid)?;
    let scheme = res.scheme()?;
    let integ =
        Integrator::new(lag, BSplineDistribution::<D, K>::new(grid.clone()), scheme, res.solver.clone())
            .map_err(|e| CliError::input(e.to_string()))?;
    let sh = Shooting::new(integ, AdjointParams::default())
        .map_err(|e| CliError::input(format!("matching: {e}")))?;
    if spec.masses.is_empty() {
        return Ok(sh);
    }
    let input = |e: vpm::adjoint::AdjointError| CliError::input(format!("matching.mass_file: {e}"));
    let mut sh = sh.with_masses(spec.masses.clone()).map_err(input)?;
    sh.energy(&spec.template, &vec![0.0; spec.template.len()]).map_err(input)?;
    Ok(sh)
}

/// The outcome of an optimised (or, with `max_iter = 0`, evaluated) objective.
fn from_evaluation(e: Evaluation, p0: Vec<f64>, rows: Vec<IterRow>, reason: String) -> Outcome {
    let grad_norm = norm(&e.gradient);
    Outcome {
        optimizer: "none",
        p0,
        q: e.q_final,
        gradient: e.gradient,
        grid_lines: None,
        rows,
        residuals: Vec::new(),
        csv_written: false,
        reason,
        iterations: 0,
        evaluations: 1,
        converged: false,
        objective: e.objective,
        energy: e.energy,
        data: e.data,
        grad_norm,
        grad_norm_initial: grad_norm,
        restarts: 0,
        tangent_directions: 0,
    }
}

fn from_result(r: MatchResult) -> Outcome {
    let mut o = from_evaluation(r.best, r.p0, r.history, r.reason);
    o.iterations = r.iterations;
    o.evaluations = r.evaluations;
    o.converged = r.converged;
    o.csv_written = true;
    o.optimizer = r.optimizer.name();
    o.grad_norm_initial = r.grad_norm_initial;
    o.restarts = r.restarts;
    o.tangent_directions = r.tangent_directions;
    o
}

/// Where the optimiser's rows go: `matching.csv`, and the hook (progress bar, Ctrl-C).
pub struct Log<'a> {
    pub csv: &'a Path,
    pub hook: Option<IterHook>,
}

/// `max_iter = 0`: J and its gradient at the initial guess, one row.
fn evaluate_only<P: MatchingProblem>(
    problem: &mut P,
    spec: &Spec,
    hook: Option<IterHook>,
) -> CliResult<Outcome> {
    let mut hook = hook;
    let e = problem.evaluate(&spec.p_init).map_err(match_err)?;
    let row = IterRow {
        iteration: 0,
        objective: e.objective,
        energy: e.energy,
        data: e.data,
        grad_norm: norm(&e.gradient),
        wall_s: 0.0,
    };
    if let Some(h) = hook.as_mut() {
        if !h(&row) {
            return Err(match_err(MatchError::Interrupted { iteration: 0 }));
        }
    }
    let mut o = from_evaluation(e, spec.p_init.clone(), vec![row], "max_iter = 0: evaluation only".into());
    o.converged = o.grad_norm <= spec.gtol;
    Ok(o)
}

/// Minimise J by L-BFGS from the spec's initial guess, or evaluate it only (`max_iter = 0`).
fn optimise<P: MatchingProblem + 'static>(problem: P, spec: &Spec, log: Log) -> CliResult<(Outcome, P)> {
    let Log { csv, hook } = log;
    let mut problem = problem;
    if spec.max_iter == 0 {
        return Ok((evaluate_only(&mut problem, spec, hook)?, problem));
    }
    let params = MatchParams {
        max_iter: spec.max_iter,
        gtol: spec.gtol,
        csv: Some(csv.to_path_buf()),
        ..Default::default()
    };
    let (r, problem) = minimize_observed(problem, &spec.p_init, &params, hook).map_err(match_err)?;
    Ok((from_result(r), problem))
}

/// Minimise J of landmarks (σ > 0) by Gauss–Newton, or evaluate it only (`max_iter = 0`).
fn gauss_newton<const D: usize, K: Basis1d>(
    lm: &mut Landmarks<D, DynLagrangian<D>, BSplineDistribution<D, K>>,
    spec: &Spec,
    log: Log,
) -> CliResult<Outcome> {
    if spec.max_iter == 0 {
        return evaluate_only(lm, spec, log.hook);
    }
    let params = GaussNewtonParams {
        max_iter: spec.max_iter,
        gtol: spec.gtol,
        csv: Some(log.csv.to_path_buf()),
        ..Default::default()
    };
    let r = lm.gauss_newton(&spec.p_init, &params, log.hook).map_err(match_err)?;
    Ok(from_result(r))
}

/// Exact shooting (σ = 0) by Gauss–Newton; `max_iter = 0` shoots the initial guess only.
fn exact<const D: usize, K: Basis1d>(
    lm: &mut Landmarks<D, DynLagrangian<D>, BSplineDistribution<D, K>>,
    spec: &Spec,
) -> CliResult<Outcome> {
    let (p0, residuals, iterations) = if spec.max_iter == 0 {
        let q = lm.shoot(&spec.p_init).map_err(match_err)?;
        let r = q.iter().zip(&spec.target).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        (spec.p_init.clone(), vec![r], 0)
    } else {
        let params = ExactParams { tol: spec.gtol, max_iter: spec.max_iter as usize, ..Default::default() };
        let info = lm.shoot_exact(&spec.p_init, &params).map_err(match_err)?;
        (info.p0, info.residuals, info.iterations as u64)
    };
    let q = lm.shoot(&p0).map_err(match_err)?;
    let last = *residuals.last().unwrap_or(&f64::INFINITY);
    let (energy, _) = lm.energy(&p0).map_err(match_err)?;
    Ok(Outcome {
        optimizer: "exact-shooting",
        p0,
        q,
        gradient: Vec::new(),
        grid_lines: None,
        rows: Vec::new(),
        residuals,
        csv_written: false,
        reason: if spec.max_iter == 0 {
            "max_iter = 0: evaluation only".into()
        } else {
            format!("max |Q(T) - Y| = {last:e} <= {:e}", spec.gtol)
        },
        iterations,
        evaluations: 0,
        converged: last <= spec.gtol,
        objective: f64::NAN,
        energy,
        data: f64::NAN,
        grad_norm: f64::NAN,
        grad_norm_initial: f64::NAN,
        restarts: 0,
        tangent_directions: 0,
    })
}

/// The whole matching run for one dimension and basis.
pub fn run_typed<const D: usize, K: Basis1d>(res: &Resolved, spec: &Spec, log: Log) -> CliResult<Outcome>
where
    dyn Configured: ModelFor<D>,
{
    let grid = res.grid::<D>()?;
    res.check_grid::<D, K>(&grid)?;
    let sh = shooting::<D, K>(res, &grid, spec)?;
    let (steps, t_end) = (res.steps as usize, res.t_end());
    let dt = t_end / steps as f64;
    if let Some((template, target)) = &spec.surfaces {
        let metric = (res.lagrangian(&grid)?, BSplineDistribution::<D, K>::new(grid.clone()));
        let sf = Currents::new(sh, metric, template.clone(), target, spec.sigma, t_end, steps)
            .map_err(match_err)?;
        let (mut o, mut sf) = optimise(sf, spec, log)?;
        o.grid_lines = carried_grid(sf.shooting_mut(), spec, &o.p0, (dt, steps), &grid.length())?;
        return Ok(o);
    }
    if spec.curves {
        let lag = res.lagrangian(&grid)?;
        let metric = (lag, BSplineDistribution::<D, K>::new(grid.clone()));
        let template = Polyline { points: spec.template.clone(), closed: spec.closed };
        let target = Polyline { points: spec.target.clone(), closed: spec.closed };
        let cv = Curves::new(sh, metric, template, &target, spec.sigma, t_end, steps).map_err(match_err)?;
        let (mut o, mut cv) = optimise(cv, spec, log)?;
        o.grid_lines = carried_grid(cv.shooting_mut(), spec, &o.p0, (dt, steps), &grid.length())?;
        return Ok(o);
    }
    let target = spec.target.clone();
    let mut lm =
        Landmarks::new(sh, spec.template.clone(), target, spec.sigma, t_end, steps).map_err(match_err)?;
    let mut o = if spec.sigma == 0.0 {
        exact(&mut lm, spec)?
    } else if spec.optimizer == Optimizer::GaussNewton {
        gauss_newton(&mut lm, spec, log)?
    } else {
        let (o, l) = optimise(lm, spec, log)?;
        lm = l;
        o
    };
    o.grid_lines = carried_grid(lm.shooting_mut(), spec, &o.p0, (dt, steps), &grid.length())?;
    Ok(o)
}

/// Grid lines over the shapes' bounding box widened by half its size (inside the domain), as
/// passive tracers (zero momentum) shot with the template and `p0`: in 2D the box's lines
/// x = const and y = const; in 3D the same lines in the plane z = the middle of the shapes'
/// z range (what the shapes figure shows projected onto the x–y plane). None in 1D.
fn carried_grid<const D: usize, K: Basis1d>(
    sh: &mut Shoot<D, K>,
    spec: &Spec,
    p0: &[f64],
    (dt, steps): (f64, usize),
    length: &[f64; D],
) -> CliResult<Option<(usize, usize, Vec<f64>)>> {
    if D < 2 {
        return Ok(None);
    }
    let (lines, per) = (GRID_LINES, GRID_POINTS);
    let range = |a: usize| {
        let vals = spec.template.iter().chain(&spec.target).skip(a).step_by(D);
        vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)))
    };
    let span = |a: usize| {
        let (lo, hi) = range(a);
        let pad = 0.5 * (hi - lo).max(0.05 * length[a]);
        ((lo - pad).max(0.02 * length[a]), (hi + pad).min(0.98 * length[a]))
    };
    let (sx, sy) = (span(0), span(1));
    // The plane of the lines: the middle of the shapes' range on every axis after the second.
    let rest: Vec<f64> = (2..D).map(|a| (range(a).0 + range(a).1) / 2.0).collect();
    let at = |s: (f64, f64), k: usize, n: usize| s.0 + (s.1 - s.0) * k as f64 / (n - 1) as f64;
    let mut q = spec.template.clone();
    // Vertical lines x = const, then horizontal lines y = const.
    for l in 0..lines {
        for k in 0..per {
            q.extend([at(sx, l, lines), at(sy, k, per)]);
            q.extend(&rest);
        }
    }
    for l in 0..lines {
        for k in 0..per {
            q.extend([at(sx, k, per), at(sy, l, lines)]);
            q.extend(&rest);
        }
    }
    let mut p = p0.to_vec();
    p.resize(q.len(), 0.0);
    let err = |e: vpm::adjoint::AdjointError| CliError::run(format!("matching: grid lines: {e}"));
    // The lines' points carry neither momentum nor mass: passive tracers.
    let masses = sh.masses().to_vec();
    if !masses.is_empty() {
        let mut m = masses.clone();
        m.resize(q.len() / D, 0.0);
        sh.set_masses(m).map_err(err)?;
    }
    let shot = sh.shoot(&q, &p, dt, steps);
    if !masses.is_empty() {
        sh.set_masses(masses).map_err(err)?;
    }
    let (qt, _) = shot.map_err(err)?;
    Ok(Some((2 * lines, per, qt[spec.template.len()..].to_vec())))
}

/// Grid lines per axis and points per line of the deformed-grid output.
const GRID_LINES: usize = 15;
const GRID_POINTS: usize = 120;
