//! The integrator: a grid Lagrangian, a VPM distribution, a scheme and a solver, stepping a
//! [`ParticleState`].

use std::fmt;

use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::GridLagrangian;
use crate::predictor::{GuessHistory, Predictor};
use crate::scheme::{ConstraintSample, Scheme};
use crate::solver::{
    self, FixedPointProblem, MapError, SolveError, SolveInfo, SolverParams, SolverWorkspace,
};
use crate::stage::{original_indices, LeftStage, MidpointStage, RightStage, StageBuffers, TracerSplit};
use crate::state::ParticleState;

/// A failed time step: where and why. The state is left as it was before the step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    /// Index of the step that failed (the state's step count before it).
    pub step: u64,
    /// Time at the start of the failed step.
    pub t: f64,
    /// Step size.
    pub dt: f64,
    /// Stage of the scheme that failed.
    pub stage: usize,
    /// The solver's error.
    pub source: SolveError,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "step {} (t = {}, dt = {}) stage {}: {}",
            self.step, self.t, self.dt, self.stage, self.source
        )
    }
}

impl std::error::Error for StepError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// A successful step.
pub type StepInfo = SolveInfo;

/// Steps particles with `scheme`, solving each implicit stage with `solver`.
pub struct Integrator<const D: usize, L, X> {
    /// The grid Lagrangian.
    pub lagrangian: L,
    /// The particle–grid distribution.
    pub distribution: X,
    scheme: Scheme,
    solver: SolverParams,
    buf: StageBuffers<D>,
    ws: SolverWorkspace,
    backup: ParticleState<D>,
    b: GridField<D>,
    u: GridField<D>,
    q_next: Vec<f64>,
    p_next: Vec<f64>,
    tracers: TracerSplit<D>,
    history: GuessHistory,
    own_guess: Vec<f64>,
}

impl<const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>> Integrator<D, L, X> {
    /// An integrator. Panics if the Lagrangian and distribution use different grids or the
    /// solver parameters are invalid.
    pub fn new(lagrangian: L, distribution: X, scheme: Scheme, solver: SolverParams) -> Self {
        assert_eq!(lagrangian.grid(), distribution.grid(), "Lagrangian and distribution grids differ");
        if let Err(e) = solver.validate() {
            panic!("{e}");
        }
        let nodes = lagrangian.grid().nodes();
        Self {
            lagrangian,
            distribution,
            scheme,
            solver,
            buf: StageBuffers::new(nodes),
            ws: SolverWorkspace::default(),
            backup: ParticleState::new(Vec::new(), Vec::new()),
            b: GridField::zeros(nodes),
            u: GridField::zeros(nodes),
            q_next: Vec::new(),
            p_next: Vec::new(),
            tracers: TracerSplit::default(),
            history: GuessHistory::default(),
            own_guess: Vec::new(),
        }
    }

    /// The scheme.
    pub fn scheme(&self) -> &Scheme {
        &self.scheme
    }
    /// Replace the scheme (one word: `Scheme::by_name("stormer-verlet")`).
    pub fn set_scheme(&mut self, scheme: Scheme) {
        self.scheme = scheme;
        self.history.clear();
    }
    /// The solver parameters.
    pub fn solver(&self) -> &SolverParams {
        &self.solver
    }
    /// Replace the solver parameters. Panics if invalid.
    pub fn set_solver(&mut self, solver: SolverParams) {
        if let Err(e) = solver.validate() {
            panic!("{e}");
        }
        self.solver = solver;
        self.history.clear();
    }

    /// What the predictor ([`SolverParams::predictor`]) remembers of the last steps. A
    /// checkpoint that stores it (and restores it with
    /// [`set_guess_history`](Self::set_guess_history)) resumes bit for bit.
    pub fn guess_history(&self) -> &GuessHistory {
        &self.history
    }
    /// Restore the predictor's memory, e.g. from a checkpoint. It is used only if the next
    /// state continues it (same step count and time).
    pub fn set_guess_history(&mut self, history: GuessHistory) {
        self.history = history;
    }

    /// Advance `state` by `dt`. On error the state is unchanged.
    pub fn step(&mut self, state: &mut ParticleState<D>, dt: f64) -> Result<StepInfo, StepError> {
        let multi = self.scheme.stages().len() > 1;
        if multi {
            self.backup.clone_from(state);
        }
        let mut total = SolveInfo::default();
        self.history.begin_step(state.step, state.t, self.scheme.stages().len());
        for i in 0..self.scheme.stages().len() {
            let st = self.scheme.stages()[i];
            let tau = st.fraction * dt;
            match self.stage(i, st.sample, tau, state) {
                Ok(info) => total.absorb(&info),
                Err(source) => {
                    let err = StepError {
                        step: if multi { self.backup.step } else { state.step },
                        t: if multi { self.backup.t } else { state.t },
                        dt,
                        stage: i,
                        source,
                    };
                    if multi {
                        std::mem::swap(state, &mut self.backup);
                    }
                    self.history.clear();
                    return Err(err);
                }
            }
        }
        state.t += dt;
        state.step += 1;
        self.history.end_step(state.step, state.t);
        Ok(total)
    }

    /// Stage `index` of the scheme, of size `tau`, in place; on error the state is unchanged.
    fn stage(
        &mut self,
        index: usize,
        sample: ConstraintSample,
        tau: f64,
        state: &mut ParticleState<D>,
    ) -> Result<SolveInfo, SolveError> {
        let ParticleState { q, p, j, .. } = state;
        let n = q.len();
        self.q_next.resize(n, 0.0);
        self.p_next.resize(n, 0.0);
        let kind = self.solver.kind;
        let map_err = |error: MapError| SolveError::Map { solver: kind, iterations: 0, error };
        let lag = &mut self.lagrangian;
        let dist = &mut self.distribution;
        let buf = &mut self.buf;
        let ws = &mut self.ws;
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        let params = &self.solver;
        let (history, own) = (&mut self.history, &mut self.own_guess);
        let info = match sample {
            // Zero-momentum particles are passive tracers: solve for the others only.
            ConstraintSample::Left if self.tracers.select(p) => {
                let tr = &mut self.tracers;
                tr.compact(q, p, j.as_deref());
                ws.x.resize(tr.q.len(), 0.0);
                let tracked = j.is_some();
                let TracerSplit { active, q: qa, p: pa, q_next: qa_next, p_next: pa_next, j: ja, .. } =
                    &mut *tr;
                let mut st = LeftStage { lag, dist, q0: qa, p0: pa, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)
                    .map_err(|e| original_indices(active, e))?;
                st.finish(&ws.gx, qa_next, pa_next, tracked.then_some(ja.as_mut_slice()));
                tr.expand(qn, pn, j.as_deref_mut());
                tr.advect(dist, &buf.u, tau, q, p, qn, pn, j.as_deref_mut());
                info
            }
            ConstraintSample::Left => {
                ws.x.resize(n, 0.0);
                let mut st = LeftStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut());
                info
            }
            ConstraintSample::Right => {
                ws.x.resize(n, 0.0);
                let mut st = RightStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut()).map_err(map_err)?;
                info
            }
            ConstraintSample::Midpoint => {
                ws.x.resize(2 * n, 0.0);
                let mut st = MidpointStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut()).map_err(map_err)?;
                info
            }
        };
        std::mem::swap(q, qn);
        std::mem::swap(p, pn);
        Ok(info)
    }

    /// Grid momentum $b = \[P\]^G$ and velocity $u$ of a state (into internal buffers).
    pub fn grid_fields(
        &mut self,
        state: &ParticleState<D>,
    ) -> Result<(&GridField<D>, &GridField<D>), crate::lagrangian::LagrangianError> {
        self.distribution.locate(&state.q);
        self.distribution.spread(&state.p, &mut self.b);
        self.lagrangian.velocity(&self.b, &mut self.u)?;
        Ok((&self.b, &self.u))
    }

    /// The Hamiltonian $H(Q, P) = \langle b, u \rangle - L(u)$ (eq 11).
    pub fn energy(&mut self, state: &ParticleState<D>) -> Result<f64, crate::lagrangian::LagrangianError> {
        self.grid_fields(state)?;
        Ok(self.lagrangian.energy(&self.b, &self.u))
    }
}

/// Solve one stage from the guess in `ws.x` (the stage's own) moved by the predictor; a
/// solve that fails from a predicted guess is retried from the stage's own guess. Records
/// the correction for the next steps.
fn solve_predicted<P: FixedPointProblem>(
    problem: &mut P,
    params: &SolverParams,
    ws: &mut SolverWorkspace,
    history: &mut GuessHistory,
    own: &mut Vec<f64>,
    stage: usize,
    tau: f64,
) -> Result<SolveInfo, SolveError> {
    if params.predictor != Predictor::None {
        // Kept for the recorded correction and for a retry.
        own.clear();
        own.extend_from_slice(&ws.x);
    }
    let predicted = history.predict(params.predictor, stage, tau, &mut ws.x);
    let info = match solver::solve(problem, params, ws) {
        Ok(info) => info,
        Err(first) if predicted => {
            ws.x.copy_from_slice(own);
            let mut info = solver::solve(problem, params, ws)?;
            info.iterations += first.iterations();
            info
        }
        Err(e) => return Err(e),
    };
    history.record(params.predictor, stage, tau, own, &ws.gx);
    Ok(info)
}
