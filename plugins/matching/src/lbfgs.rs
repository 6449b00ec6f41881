//! Inexact landmark matching with argmin's L-BFGS and More–Thuente line search.
//!
//! argmin asks for the cost and the gradient separately; both come from one forward and one
//! reverse sweep ([`MatchingProblem::evaluate`]), cached by parameter vector. The observer writes
//! one row at the initial guess (iteration 0) and one after each iteration k: iteration, objective, energy, data term, gradient norm
//! ($\lvert\nabla J\rvert_2$, the quantity L-BFGS stops on) and wall time, and hands each row
//! to the caller's [`IterHook`] (a progress bar, a Ctrl-C check), which may stop the run.
//!
//! The unknowns are scaled, $P_0 = c\,x$ with $c = \kappa^{-1/2}$ and $\kappa$ the curvature
//! estimate [`MatchingProblem::curvature`] along the first gradient, so that the first step
//! is of the right length. When the line search fails before convergence the run is
//! restarted from its last iterate with the memory cleared (steepest descent first), at
//! most [`MatchParams::max_restarts`] times (see [`minimize_observed`]).

use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Instant;

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{CostFunction, Error, Executor, Gradient, IterState, State, TerminationReason, KV};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use vpm::{FluidLagrangian, VpmDistribution};

use crate::history::{norm, CsvLog, IterHook, IterRow, MatchResult, Optimizer};
use crate::landmarks::{Evaluation, Landmarks, MatchError};

/// A matching objective $J(P_0)$ for [`minimize`].
pub trait MatchingProblem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Whether `p0` is a valid argument.
    fn check(&self, p0: &[f64]) -> Result<(), MatchError>;
    /// $J(P_0)$, its parts and gradient.
    fn evaluate(&mut self, p0: &[f64]) -> Result<Evaluation, MatchError>;
    /// An estimate of $d\cdot\nabla^2 J\, d$ at `p0` for a unit vector `d` (for scaling the
    /// unknowns; a value that is not positive turns the scaling off).
    fn curvature(&mut self, p0: &[f64], d: &[f64]) -> Result<f64, MatchError>;
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> MatchingProblem for Landmarks<D, L, X> {
    fn dim(&self) -> usize {
        Landmarks::dim(self)
    }
    fn check(&self, p0: &[f64]) -> Result<(), MatchError> {
        Landmarks::check(self, p0)
    }
    fn evaluate(&mut self, p0: &[f64]) -> Result<Evaluation, MatchError> {
        Landmarks::evaluate(self, p0)
    }
    fn curvature(&mut self, _p0: &[f64], d: &[f64]) -> Result<f64, MatchError> {
        let (_, kd) = self.energy(d)?;
        let t = self.dt * self.steps as f64;
        let dkd: f64 = d.iter().zip(&kd).map(|(a, b)| a * b).sum();
        let kd2: f64 = kd.iter().map(|v| v * v).sum();
        Ok(dkd + t * t * kd2 / (self.sigma * self.sigma))
    }
}

/// Parameters of [`minimize`] (L-BFGS).
#[derive(Clone, Debug, PartialEq)]
pub struct MatchParams {
    /// Most L-BFGS iterations, all restarts together.
    pub max_iter: u64,
    /// Stop when $\lvert\nabla J\rvert_2 <$ `gtol`.
    pub gtol: f64,
    /// L-BFGS memory.
    pub memory: usize,
    /// Most restarts from steepest descent (memory cleared) after the line search fails.
    pub max_restarts: usize,
    /// Where to write the per-iteration CSV (none: rows are only returned).
    pub csv: Option<PathBuf>,
}

impl Default for MatchParams {
    fn default() -> Self {
        Self { max_iter: 200, gtol: 1e-6, memory: 7, max_restarts: 10, csv: None }
    }
}

struct Shared<P> {
    problem: P,
    cache: Vec<(Vec<f64>, Evaluation)>,
    evaluations: usize,
    error: Option<MatchError>,
    history: Vec<IterRow>,
    /// The last logged iterate $x$ (the hook saw it), kept for an interrupted run's result.
    last: Option<Vec<f64>>,
    /// $c$ in $P_0 = c\,x$.
    scale: f64,
    /// Iterations of the runs before the current one (restarts number on from them).
    offset: u64,
    csv: Option<CsvLog>,
    hook: Option<IterHook>,
    start: Instant,
}

impl<P: MatchingProblem> Shared<P> {
    /// The evaluation at $P_0 = c\,x$.
    fn eval_x(&mut self, x: &[f64]) -> Result<Evaluation, Error> {
        let p: Vec<f64> = x.iter().map(|v| self.scale * v).collect();
        self.eval(&p)
    }

    fn eval(&mut self, p: &[f64]) -> Result<Evaluation, Error> {
        if let Some((_, e)) = self.cache.iter().rev().find(|(x, _)| x.as_slice() == p) {
            return Ok(e.clone());
        }
        match self.problem.evaluate(p) {
            Ok(e) => {
                self.evaluations += 1;
                if self.cache.len() >= 16 {
                    self.cache.remove(0);
                }
                self.cache.push((p.to_vec(), e.clone()));
                Ok(e)
            }
            Err(e) => {
                let msg = e.to_string();
                self.error = Some(e);
                Err(Error::msg(msg))
            }
        }
    }
}

struct Problem<P>(Rc<RefCell<Shared<P>>>);

impl<P: MatchingProblem> CostFunction for Problem<P> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        Ok(self.0.borrow_mut().eval_x(p)?.objective)
    }
}

impl<P: MatchingProblem> Gradient for Problem<P> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Self::Param) -> Result<Vec<f64>, Error> {
        let mut sh = self.0.borrow_mut();
        let c = sh.scale;
        Ok(sh.eval_x(p)?.gradient.iter().map(|g| c * g).collect())
    }
}

type St = IterState<Vec<f64>, Vec<f64>, (), (), (), f64>;

struct Observer<P>(Rc<RefCell<Shared<P>>>);

impl<P: MatchingProblem> Observer<P> {
    /// The row of iteration `iteration` at the scaled parameters `x`.
    fn log(&mut self, iteration: u64, x: &[f64]) -> Result<(), Error> {
        let mut sh = self.0.borrow_mut();
        let e = sh.eval_x(x)?;
        let row = IterRow::of(iteration, &e, sh.start.elapsed().as_secs_f64());
        if let Some(w) = sh.csv.as_mut() {
            if let Err(err) = w.write(&row) {
                let msg = err.to_string();
                sh.error = Some(err);
                return Err(Error::msg(msg));
            }
        }
        let go_on = match sh.hook.as_mut() {
            Some(h) => h(&row),
            None => true,
        };
        sh.history.push(row);
        sh.last = Some(x.to_vec());
        if !go_on {
            sh.error = Some(MatchError::Interrupted { iteration });
            return Err(Error::msg("interrupted"));
        }
        Ok(())
    }
}

impl<P: MatchingProblem> Observe<St> for Observer<P> {
    /// Row 0: the initial guess (a restart's initial guess is the last row already logged).
    fn observe_init(&mut self, _name: &str, state: &St, _kv: &KV) -> Result<(), Error> {
        if self.0.borrow().offset > 0 || !self.0.borrow().history.is_empty() {
            return Ok(());
        }
        match state.get_param() {
            Some(p) => self.log(0, p),
            None => Ok(()),
        }
    }

    /// Row k: after iteration k (counted over all restarts).
    fn observe_iter(&mut self, state: &St, _kv: &KV) -> Result<(), Error> {
        // A failed line search hands back a state without parameters: nothing to log.
        let Some(p) = state.get_param() else { return Ok(()) };
        let k = self.0.borrow().offset + state.get_iter() + 1;
        self.log(k, p)
    }
}

/// Landmark matching by L-BFGS: [`minimize`] for [`Landmarks`] (σ > 0); see also
/// [`Landmarks::gauss_newton`], the default for landmarks in `vpm match`.
pub fn match_landmarks<const D: usize, L, X>(
    landmarks: Landmarks<D, L, X>,
    p_init: &[f64],
    params: &MatchParams,
) -> Result<(MatchResult, Landmarks<D, L, X>), MatchError>
where
    L: FluidLagrangian<D> + 'static,
    X: VpmDistribution<D> + 'static,
{
    if landmarks.sigma == 0.0 {
        return Err(MatchError::BadInput { reason: "sigma = 0: use Landmarks::shoot_exact".into() });
    }
    minimize(landmarks, p_init, params)
}

/// Minimise $J(P_0)$ from `p_init` by L-BFGS (see the module docs); returns the problem too.
pub fn minimize<P: MatchingProblem + 'static>(
    problem: P,
    p_init: &[f64],
    params: &MatchParams,
) -> Result<(MatchResult, P), MatchError> {
    minimize_observed(problem, p_init, params, None)
}

/// How one L-BFGS run (between restarts) ended.
enum RunEnd {
    /// Its last iterate $x$ (if any) and argmin's termination reason.
    Stopped(Option<Vec<f64>>, TerminationReason),
    /// The hook stopped it after `iteration`, at $x$.
    Interrupted(Vec<f64>, u64),
}

/// One L-BFGS run from `x0` (scaled) for at most `max_iters` iterations.
fn run_once<P: MatchingProblem + 'static>(
    shared: &Rc<RefCell<Shared<P>>>,
    x0: Vec<f64>,
    params: &MatchParams,
    max_iters: u64,
) -> Result<RunEnd, MatchError> {
    let opt = |e: Error| MatchError::Optimizer { reason: e.to_string() };
    let scale = shared.borrow().scale;
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), params.memory)
        .with_tolerance_grad(scale * params.gtol)
        .and_then(|s| s.with_tolerance_cost(0.0))
        .map_err(opt)?;
    let run = Executor::new(Problem(shared.clone()), solver)
        .configure(|s| s.param(x0).max_iters(max_iters))
        .add_observer(Observer(shared.clone()), ObserverMode::Always)
        .run();
    match run {
        // The last iterate (the one argmin's gradient test saw; L-BFGS with a Wolfe line
        // search decreases J, so it is also the best up to round-off).
        Ok(r) => {
            let reason = r
                .state
                .get_termination_reason()
                .cloned()
                .unwrap_or(TerminationReason::SolverExit("none".into()));
            Ok(RunEnd::Stopped(r.state.get_param().or(r.state.get_best_param()).cloned(), reason))
        }
        Err(e) => {
            let mut sh = shared.borrow_mut();
            match (sh.error.take(), sh.last.take()) {
                (Some(MatchError::Interrupted { iteration }), Some(x)) => {
                    Ok(RunEnd::Interrupted(x, iteration))
                }
                (stored, _) => Err(stored.unwrap_or_else(|| opt(e))),
            }
        }
    }
}

/// [`minimize`], with `hook` called on every logged row.
///
/// A run that stops neither converged nor at `max_iter` (in practice: the More–Thuente line
/// search fails, "Search direction must be a descent direction", when the curvature pairs in
/// memory no longer describe an ill-conditioned $J$) is restarted from its last iterate with
/// the memory cleared, so that its first step is steepest descent, and the unknowns scaled
/// anew from the curvature along the gradient there, at most
/// `params.max_restarts` times; the iteration count and the rows go on across restarts.
pub fn minimize_observed<P: MatchingProblem + 'static>(
    problem: P,
    p_init: &[f64],
    params: &MatchParams,
    hook: Option<IterHook>,
) -> Result<(MatchResult, P), MatchError> {
    problem.check(p_init)?;
    if !(params.gtol.is_finite() && params.gtol > 0.0) || params.memory == 0 {
        return Err(MatchError::BadInput { reason: "gtol must be > 0 and memory >= 1".into() });
    }
    let csv = params.csv.as_deref().map(CsvLog::create).transpose()?;
    let start = Instant::now();
    let mut problem = problem;
    let scale = initial_scale(&mut problem, p_init)?;
    let shared = Rc::new(RefCell::new(Shared {
        problem,
        cache: Vec::new(),
        evaluations: 0,
        error: None,
        history: Vec::new(),
        last: None,
        scale,
        offset: 0,
        csv,
        hook,
        start,
    }));
    let opt = |e: Error| MatchError::Optimizer { reason: e.to_string() };
    let x0: Vec<f64> = p_init.iter().map(|v| v / scale).collect();
    let (x, reason, interrupted, restarts) = with_restarts(&shared, x0, params)?;
    let scale = shared.borrow().scale;
    let p0: Vec<f64> = x.iter().map(|v| scale * v).collect();
    let best = shared.borrow_mut().eval(&p0).map_err(opt)?;
    let converged = norm(&best.gradient) <= params.gtol;
    let sh = Rc::try_unwrap(shared)
        .map_err(|_| MatchError::Optimizer { reason: "problem still shared after the run".into() })?
        .into_inner();
    let result = MatchResult {
        optimizer: Optimizer::Lbfgs,
        p0,
        best,
        iterations: sh.history.last().map_or(0, |r| r.iteration),
        evaluations: sh.evaluations,
        converged,
        reason,
        grad_norm_initial: sh.history.first().map_or(f64::NAN, |r| r.grad_norm),
        restarts,
        tangent_directions: 0,
        wall_s: start.elapsed().as_secs_f64(),
        history: sh.history,
        interrupted,
    };
    Ok((result, sh.problem))
}

/// L-BFGS runs from `x` (scaled), restarted as [`minimize_observed`] says: the last iterate,
/// the reason, whether the hook stopped it, and the restarts.
fn with_restarts<P: MatchingProblem + 'static>(
    shared: &Rc<RefCell<Shared<P>>>,
    x: Vec<f64>,
    params: &MatchParams,
) -> Result<(Vec<f64>, String, bool, usize), MatchError> {
    let opt = |e: Error| MatchError::Optimizer { reason: e.to_string() };
    let mut x = x;
    let mut restarts = 0;
    let (reason, interrupted) = loop {
        let done = shared.borrow().history.last().map_or(0, |r| r.iteration);
        shared.borrow_mut().offset = done;
        match run_once(shared, x.clone(), params, params.max_iter.saturating_sub(done))? {
            RunEnd::Interrupted(xi, it) => {
                x = xi;
                break (format!("interrupted by the caller after iteration {it}"), true);
            }
            RunEnd::Stopped(xe, why) => {
                if let Some(xe) = xe {
                    x = xe;
                }
                let now = shared.borrow().history.last().map_or(0, |r| r.iteration);
                let g = shared.borrow_mut().eval_x(&x).map_err(opt)?.gradient;
                let settled =
                    matches!(why, TerminationReason::MaxItersReached | TerminationReason::SolverConverged);
                let text = why.text().to_string();
                if settled
                    || norm(&g) <= params.gtol
                    || now >= params.max_iter
                    || restarts == params.max_restarts
                {
                    let after =
                        if restarts > 0 { format!(" (after {restarts} restarts)") } else { String::new() };
                    break (format!("{text}{after}"), false);
                }
                restarts += 1;
                // The scale anew from the curvature along the current gradient.
                let mut sh = shared.borrow_mut();
                let p: Vec<f64> = x.iter().map(|v| sh.scale * v).collect();
                sh.scale = initial_scale(&mut sh.problem, &p)?;
                x = p.iter().map(|v| v / sh.scale).collect();
            }
        }
    };
    Ok((x, reason, interrupted, restarts))
}

/// $c = \kappa^{-1/2}$ (see the module docs); 1 where the estimate is not positive.
fn initial_scale<P: MatchingProblem>(problem: &mut P, p_init: &[f64]) -> Result<f64, MatchError> {
    let g = problem.evaluate(p_init)?.gradient;
    let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return Ok(1.0);
    }
    let d: Vec<f64> = g.iter().map(|v| v / norm).collect();
    let kappa = problem.curvature(p_init, &d)?;
    Ok(if kappa.is_finite() && kappa > 0.0 { 1.0 / kappa.sqrt() } else { 1.0 })
}
