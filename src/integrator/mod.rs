//! The integrator: a grid Lagrangian, a VPM distribution, a scheme and a solver, stepping a
//! [`ParticleState`].
//!
//! One file per concern: the errors (`error.rs`), the hand-derived stages with the tracer
//! split (`fast.rs`), and the grid fields and energy of a state (`fields.rs`).

mod error;
mod fast;
mod fields;

pub use error::{IntegratorError, StepError};

use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;
use crate::nearfield::{NearField, NearForm};
use crate::predictor::{GuessHistory, Predictor};
use crate::scheme::{ConstraintSample, Scheme};
use crate::solver::{self, FixedPointProblem, SolveError, SolveInfo, SolverParams, SolverWorkspace};
use crate::stage::{GenericBuffers, GenericStage, StageBuffers, StageProblem, TracerSplit};
use crate::state::ParticleState;

/// A successful step.
pub type StepInfo = SolveInfo;

/// What one stage computed, kept when recording is on (see
/// [`crate::action::check_discrete_action`]): the nodes $Q^n, Q^{n+1}$, the multiplier $\Pi$
/// and the grid velocity $u$ of the stage's discrete action term.
#[derive(Clone, Debug)]
pub struct StageRecord<const D: usize> {
    /// The stage's φ map.
    pub sample: ConstraintSample,
    /// Its step $\tau$.
    pub tau: f64,
    /// Positions at the start and the end of the stage.
    pub q0: Vec<f64>,
    pub q1: Vec<f64>,
    /// The multiplier $\Pi$ of the stage (`n_p * D`).
    pub pi: Vec<f64>,
    /// The grid velocity of the stage.
    pub u: GridField<D>,
}

/// Steps particles with `scheme`, solving each implicit stage with `solver`.
///
/// Stages of a Lagrangian without density ([`FluidLagrangian::uses_density`] false), or of a
/// state without positive masses, with the built-in samples run the hand-derived stages of
/// `src/stage/` (`left.rs`, `right.rs`, `midpoint.rs`); every other stage runs the generic
/// discrete-action stage (`generic.rs`), which agrees with them to solver tolerance.
pub struct Integrator<const D: usize, L, X> {
    lagrangian: L,
    distribution: X,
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
    generic: GenericBuffers<D>,
    rho: Vec<f64>,
    /// Positions and momenta of the momentum carriers, for [`Self::grid_state`].
    carriers: (Vec<f64>, Vec<f64>),
    records: Option<Vec<StageRecord<D>>>,
    /// The full-length Π of the last split stage, when recording.
    last_pi: Vec<f64>,
    force_generic: bool,
    /// The exact near field ([`crate::nearfield`]), when the scene asks for it.
    near: Option<NearField<D>>,
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Integrator<D, L, X> {
    /// An integrator; fails if the Lagrangian and distribution use different grids or the
    /// solver parameters are invalid.
    pub fn new(
        lagrangian: L,
        distribution: X,
        scheme: Scheme,
        solver: SolverParams,
    ) -> Result<Self, IntegratorError> {
        if lagrangian.grid() != distribution.grid() {
            return Err(IntegratorError::GridMismatch);
        }
        solver.validate().map_err(IntegratorError::InvalidSolver)?;
        let nodes = lagrangian.grid().nodes();
        Ok(Self {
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
            generic: GenericBuffers::new(nodes),
            rho: Vec::new(),
            carriers: (Vec::new(), Vec::new()),
            records: None,
            last_pi: Vec::new(),
            force_generic: false,
            near: None,
        })
    }

    /// The grid Lagrangian.
    pub fn lagrangian(&self) -> &L {
        &self.lagrangian
    }

    /// The particle–grid distribution.
    pub fn distribution(&self) -> &X {
        &self.distribution
    }

    /// The Lagrangian and the distribution, for code that linearises the stages (the
    /// discrete adjoint, [`crate::adjoint`], the discrete-action check): their passes and
    /// solves need their scratch buffers. Replacing either would leave the integrator's
    /// cached state (the tracer split, the predictor's history) stale.
    pub fn parts_mut(&mut self) -> (&mut L, &mut X) {
        (&mut self.lagrangian, &mut self.distribution)
    }

    /// [`parts_mut`](Self::parts_mut) with the near field.
    pub(crate) fn parts_and_near_mut(&mut self) -> (&mut L, &mut X, Option<&mut NearField<D>>) {
        (&mut self.lagrangian, &mut self.distribution, self.near.as_mut())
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
    /// Replace the solver parameters; invalid ones are refused and the old ones kept.
    pub fn set_solver(&mut self, solver: SolverParams) -> Result<(), IntegratorError> {
        solver.validate().map_err(IntegratorError::InvalidSolver)?;
        self.solver = solver;
        self.history.clear();
        Ok(())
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

    /// Run every stage through the generic discrete-action stage, also where a hand-derived
    /// fast stage exists (for cross-checks of the two).
    pub fn set_force_generic(&mut self, on: bool) {
        self.force_generic = on;
        self.history.clear();
    }

    /// Add the exact near field to every stage (or remove it, with `None`): the particles
    /// then move with $u_{\text{tot}} = [u]^P + \sum_b \delta K(\cdot, Q_b) P_b$ (see
    /// [`crate::nearfield`]). Build it with [`NearField::new`] from this integrator's
    /// Lagrangian ([`parts_mut`](Self::parts_mut)) and distribution's basis. Stages other than
    /// `Left` then run the generic stage, and zero-momentum particles are not split off.
    pub fn set_near_field(&mut self, near: Option<NearField<D>>) {
        self.near = near;
        self.history.clear();
    }

    /// The near field, if one is set.
    pub fn near_field(&self) -> Option<&NearField<D>> {
        self.near.as_ref()
    }

    /// Start (or stop, with `false`) keeping a [`StageRecord`] of every successful stage.
    pub fn record_stages(&mut self, on: bool) {
        self.records = on.then(Vec::new);
    }

    /// The records kept since recording started (emptied by this call).
    pub fn take_stage_records(&mut self) -> Vec<StageRecord<D>> {
        self.records.as_mut().map(std::mem::take).unwrap_or_default()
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
            let st = self.scheme.stages()[i].clone();
            let tau = st.fraction * dt;
            match self.stage(i, &st.sample, tau, state) {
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
        // A state on the uniform time grid from 0 (t = n·Δt exactly, as every run from
        // t = 0 with a fixed Δt is) stays on it: t = (n + 1)·Δt is computed, not summed, so
        // no round-off accumulates over long runs. Any other state sums.
        state.t = if state.t == state.step as f64 * dt { (state.step + 1) as f64 * dt } else { state.t + dt };
        state.step += 1;
        self.history.end_step(state.step, state.t);
        Ok(total)
    }

    /// Stage `index` of the scheme, of size `tau`, in place; on error the state is unchanged.
    fn stage(
        &mut self,
        index: usize,
        sample: &ConstraintSample,
        tau: f64,
        state: &mut ParticleState<D>,
    ) -> Result<SolveInfo, SolveError> {
        let n = state.q.len();
        self.q_next.resize(n, 0.0);
        self.p_next.resize(n, 0.0);
        let density = self.lagrangian.uses_density() && state.has_mass();
        let near_generic = self.near.is_some() && !matches!(sample, ConstraintSample::Left);
        let generic =
            density || self.force_generic || near_generic || matches!(sample, ConstraintSample::Custom(_));
        let info = if generic {
            self.generic_stage(index, sample, tau, state, density)?
        } else {
            self.fast_stage(index, sample, tau, state)?
        };
        let ParticleState { q, p, .. } = state;
        if self.records.is_some() {
            let (pi, u) = match sample {
                _ if generic => (self.ws.gx[n..].to_vec(), self.generic.u.clone()),
                ConstraintSample::Left => (self.p_next.clone(), self.buf.u.clone()),
                // `last_pi` holds the midpoint's Π when its tracers were split off.
                _ if self.last_pi.len() == n => (std::mem::take(&mut self.last_pi), self.buf.u.clone()),
                ConstraintSample::Right => (p.clone(), self.buf.u.clone()),
                _ => (self.ws.gx[n..].to_vec(), self.buf.u.clone()),
            };
            // The near field's grid form leaves (H⁻¹ − C_S)b in the stage's u: the action's
            // grid velocity is the Lagrangian's H⁻¹[Π]^G at Q̄ (C_S is in the near energy).
            let grid_form = self.near.as_ref().is_some_and(|near| near.form() == NearForm::Grid);
            let u = if grid_form { self.lagrangian_velocity_at(sample, q, &pi).unwrap_or(u) } else { u };
            let record =
                StageRecord { sample: sample.clone(), tau, q0: q.clone(), q1: self.q_next.clone(), pi, u };
            if let Some(records) = self.records.as_mut() {
                records.push(record);
            }
        }
        std::mem::swap(q, &mut self.q_next);
        std::mem::swap(p, &mut self.p_next);
        Ok(info)
    }

    /// $H^{-1}[\Pi]^G$ at the stage's $\bar Q = \phi$-sample of $Q^n$ = `q0` and `q_next`
    /// (`None` if the Lagrangian's solve fails).
    fn lagrangian_velocity_at(
        &mut self,
        sample: &ConstraintSample,
        q0: &[f64],
        pi: &[f64],
    ) -> Option<GridField<D>> {
        let phi = sample.phi();
        let mut qbar = vec![0.0; q0.len()];
        for ((a, b), out) in q0.chunks_exact(D).zip(self.q_next.chunks_exact(D)).zip(qbar.chunks_exact_mut(D))
        {
            phi.sample(a, b, out);
        }
        self.distribution.locate(&qbar);
        self.distribution.spread(pi, &mut self.b);
        self.lagrangian.velocity(&self.b, &[], &mut self.u).ok()?;
        Some(self.u.clone())
    }

    /// The generic discrete-action stage into `q_next`, `p_next` (and J in place).
    fn generic_stage(
        &mut self,
        index: usize,
        sample: &ConstraintSample,
        tau: f64,
        state: &mut ParticleState<D>,
        density: bool,
    ) -> Result<SolveInfo, SolveError> {
        let ParticleState { q, p, j, m, .. } = state;
        let m: &[f64] = if density { m.as_deref().unwrap_or(&[]) } else { &[] };
        let mut st = GenericStage {
            lag: &mut self.lagrangian,
            dist: &mut self.distribution,
            phi: sample.phi(),
            q0: q,
            p0: p,
            m,
            tau,
            buf: &mut self.generic,
            near: self.near.as_mut(),
        };
        let mut solver = StageSolver {
            params: &self.solver,
            ws: &mut self.ws,
            history: &mut self.history,
            own: &mut self.own_guess,
        };
        solver.run(&mut st, (index, tau), &mut self.q_next, &mut self.p_next, j.as_deref_mut())
    }
}

/// What every stage solve shares: the solver's parameters and workspace and the
/// predictor's memory.
struct StageSolver<'a> {
    params: &'a SolverParams,
    ws: &'a mut SolverWorkspace,
    history: &'a mut GuessHistory,
    own: &'a mut Vec<f64>,
}

impl StageSolver<'_> {
    /// Prepare `st`, solve it from the predicted guess (stage `index`, of size `tau`) and
    /// finish it into `q`, `p` (and J in place).
    fn run<P: StageProblem>(
        &mut self,
        st: &mut P,
        (index, tau): (usize, f64),
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<SolveInfo, SolveError> {
        self.ws.x.resize(st.dim(), 0.0);
        st.prepare(&mut self.ws.x);
        let info = solve_predicted(st, self.params, self.ws, self.history, self.own, index, tau)?;
        let solver = self.params.kind;
        st.finish(&self.ws.gx, q, p, j).map_err(|error| SolveError::Map { solver, iterations: 0, error })?;
        Ok(info)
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
