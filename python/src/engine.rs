//! The integrator behind `vpm.Integrator`, with its dimension and basis chosen at run time.
//!
//! [`Core`] owns a [`vpm::Integrator`] over a boxed Lagrangian (a model of the `vpm` program
//! built by its plugin, or a Python Lagrangian of [`crate::pylag`]) and a
//! [`BSplineDistribution`], and the [`ParticleState`] it steps (and checks:
//! [`Engine::check_action`]); [`Engine`] is its object-safe
//! face with flat arrays; [`build`] picks `D` and the B-spline degree through the driver's one dispatch
//! ([`vpm_driver::dispatch`]). After
//! every step positions are wrapped into the box, as the driver does.

use std::sync::Arc;

use pyo3::prelude::*;
use vpm::prelude::*;
use vpm::{ActionCheck, GuessHistory, LagrangianError, SolveInfo, StateError, StepError};
use vpm_driver::{dispatch, Configured, DynLagrangian, Generic, ModelFor};

use crate::callback::ErrorSlot;
use crate::pyfluid::PyFluid;
use crate::pylag::{PyGeneral, PyQuadratic};

/// Where the Lagrangian comes from.
pub enum LagSource {
    /// A configured model of the `vpm` program (`epdiff-h1`, ...).
    Model(Arc<dyn Configured>),
    /// A Python object with `apply_h` and `solve_h`.
    Quadratic(Py<PyAny>),
    /// A Python object with `value`, `momentum`, `velocity`, `velocity_derivative`.
    General(Py<PyAny>),
    /// A Python object with the methods of [`crate::pyfluid::METHODS`] (an advected density).
    Fluid(Py<PyAny>),
}

/// Why a step or an evaluation failed.
pub enum EngineError {
    Step(StepError),
    Lagrangian(LagrangianError),
    State(StateError),
    Python(PyErr),
    Input(String),
}

/// Everything fixed when an integrator is built.
pub struct Spec {
    pub cells: Vec<usize>,
    pub length: Vec<f64>,
    pub degree: usize,
    pub scheme: Scheme,
    pub solver: SolverParams,
}

/// The initial particles.
pub struct Particles {
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    pub m: Option<Vec<f64>>,
    pub track_j: bool,
}

/// An integrator and its state, dimension-erased. Arrays are flat, `n * d` (or `n * d * d`
/// for J, `n` for m); grid fields component-major (`c * nodes + k`).
pub trait Engine: Send {
    fn dim(&self) -> usize;
    fn len(&self) -> usize;
    fn step(&mut self, dt: f64) -> Result<SolveInfo, EngineError>;
    /// [`vpm::check_discrete_action`] over `steps` steps of `dt` from the state (which is
    /// not changed; the predictor restarts).
    fn check_action(&mut self, dt: f64, steps: usize) -> Result<ActionCheck, EngineError>;
    fn state(&self) -> StateRef<'_>;
    /// Replace positions and momenta (same particle count); the predictor restarts.
    fn set_qp(&mut self, q: Option<Vec<f64>>, p: Option<Vec<f64>>) -> Result<(), EngineError>;
    fn set_j(&mut self, j: Option<Vec<f64>>) -> Result<(), EngineError>;
    fn set_m(&mut self, m: Option<Vec<f64>>) -> Result<(), EngineError>;
    fn set_time(&mut self, t: f64, step: u64);
    /// Grid momentum b and velocity u of the state (component-major).
    fn grid_fields(&mut self) -> Result<(Vec<f64>, Vec<f64>), EngineError>;
    fn grid_density(&mut self) -> Vec<f64>;
    fn energy(&mut self) -> Result<f64, EngineError>;
    fn scheme(&self) -> &Scheme;
    fn set_scheme(&mut self, s: Scheme);
    fn solver(&self) -> &SolverParams;
    fn set_solver(&mut self, s: SolverParams) -> Result<(), EngineError>;
    /// Same layout as the grid's C-order `(*cells, d)` arrays.
    fn to_c_order(&self, f: &[f64]) -> Vec<f64>;
    /// A density (one value per node) in the grid's C-order `(*cells,)` layout.
    fn density_to_c_order(&self, rho: &[f64]) -> Vec<f64>;
}

/// A borrowed view of the state.
pub struct StateRef<'a> {
    pub q: &'a [f64],
    pub p: &'a [f64],
    pub j: Option<&'a [f64]>,
    pub m: Option<&'a [f64]>,
    pub images: Option<&'a [i64]>,
    pub t: f64,
    pub step: u64,
}

struct Core<const D: usize, K: Basis1d> {
    integ: Integrator<D, DynLagrangian<D>, BSplineDistribution<D, K>>,
    state: ParticleState<D>,
    grid: Grid<D>,
    slot: ErrorSlot,
}

impl<const D: usize, K: Basis1d + 'static> Core<D, K>
where
    dyn Configured: ModelFor<D>,
{
    fn boxed(
        spec: Spec,
        lag: LagSource,
        parts: Particles,
        slot: ErrorSlot,
    ) -> Result<Box<dyn Engine>, EngineError> {
        let input = EngineError::Input;
        let cells: [usize; D] = std::array::from_fn(|a| spec.cells[a]);
        let length: [f64; D] = std::array::from_fn(|a| spec.length[a]);
        let grid = Grid::new(cells, length).map_err(|e| input(format!("grid: {e}")))?;
        BSplineDistribution::<D, K>::check_grid(&grid).map_err(|e| input(format!("grid: {e}")))?;
        let lag: DynLagrangian<D> = match lag {
            LagSource::Model(m) => ModelFor::<D>::lagrangian(m.as_ref(), &grid).map_err(|e| input(e.msg))?,
            LagSource::Quadratic(o) => Box::new(PyQuadratic::new(o, grid.clone(), slot.clone())),
            LagSource::General(o) => Box::new(PyGeneral::new(o, grid.clone(), slot.clone())),
            LagSource::Fluid(o) => Box::new(PyFluid::new(o, grid.clone(), slot.clone())),
        };
        let dist =
            BSplineDistribution::<D, K>::try_new(grid.clone()).map_err(|e| input(format!("grid: {e}")))?;
        let integ = Integrator::new(lag, dist, spec.scheme, spec.solver).map_err(|e| input(e.to_string()))?;
        let mut state = ParticleState::<D>::try_new(parts.q, parts.p).map_err(EngineError::State)?;
        if let Some(m) = parts.m {
            state = state.with_masses(m).map_err(EngineError::State)?;
        }
        if parts.track_j {
            state = state.with_deformation();
        }
        state.wrap(length).map_err(EngineError::State)?;
        Ok(Box::new(Self { integ, state, grid, slot }))
    }

    fn python_error(&self) -> Option<EngineError> {
        self.slot.lock().ok().and_then(|mut s| s.take()).map(EngineError::Python)
    }

    fn lag_err(&self, e: LagrangianError) -> EngineError {
        self.python_error().unwrap_or(EngineError::Lagrangian(e))
    }
}

impl<const D: usize, K: Basis1d + 'static> Engine for Core<D, K>
where
    dyn Configured: ModelFor<D>,
{
    fn dim(&self) -> usize {
        D
    }
    fn len(&self) -> usize {
        self.state.len()
    }
    fn step(&mut self, dt: f64) -> Result<SolveInfo, EngineError> {
        check_dt(dt)?;
        let r = self.integ.step(&mut self.state, dt);
        if let Some(e) = self.python_error() {
            return Err(e);
        }
        let info = r.map_err(EngineError::Step)?;
        self.state.wrap(self.grid.length()).map_err(EngineError::State)?;
        Ok(info)
    }
    fn check_action(&mut self, dt: f64, steps: usize) -> Result<ActionCheck, EngineError> {
        check_dt(dt)?;
        let r = vpm::check_discrete_action(&mut self.integ, &self.state, dt, steps);
        if let Some(e) = self.python_error() {
            return Err(e);
        }
        r.map_err(EngineError::Step)
    }
    fn state(&self) -> StateRef<'_> {
        let s = &self.state;
        StateRef { q: s.q(), p: s.p(), j: s.j(), m: s.m(), images: s.images(), t: s.t(), step: s.step() }
    }
    fn set_qp(&mut self, q: Option<Vec<f64>>, p: Option<Vec<f64>>) -> Result<(), EngineError> {
        let mut next = self.state.clone();
        let n = next.q().len();
        for (what, v) in [("positions", &q), ("momenta", &p)] {
            if let Some(v) = v.as_ref().filter(|v| v.len() != n) {
                return Err(EngineError::Input(format!(
                    "{} {what} given where the particles need {n}",
                    v.len()
                )));
            }
        }
        if let Some(q) = q {
            next.q_mut().copy_from_slice(&q);
            next = next.with_images(vec![0; n]).map_err(EngineError::State)?;
        }
        if let Some(p) = p {
            next.p_mut().copy_from_slice(&p);
        }
        next.wrap(self.grid.length()).map_err(EngineError::State)?;
        self.state = next;
        self.integ.set_guess_history(GuessHistory::default());
        Ok(())
    }
    fn set_j(&mut self, j: Option<Vec<f64>>) -> Result<(), EngineError> {
        let mut s = self.state.clone().without_deformation();
        if let Some(j) = j {
            s = s.with_deformation_values(j).map_err(EngineError::State)?;
        }
        self.state = s;
        self.integ.set_guess_history(GuessHistory::default());
        Ok(())
    }
    fn set_m(&mut self, m: Option<Vec<f64>>) -> Result<(), EngineError> {
        let mut s = self.state.clone().without_masses();
        if let Some(m) = m {
            s = s.with_masses(m).map_err(EngineError::State)?;
        }
        self.state = s;
        self.integ.set_guess_history(GuessHistory::default());
        Ok(())
    }
    fn set_time(&mut self, t: f64, step: u64) {
        self.state.set_clock(t, step);
        self.integ.set_guess_history(GuessHistory::default());
    }
    fn grid_fields(&mut self) -> Result<(Vec<f64>, Vec<f64>), EngineError> {
        match self.integ.grid_fields(&self.state) {
            Ok((b, u)) => {
                let out = (b.as_slice().to_vec(), u.as_slice().to_vec());
                match self.python_error() {
                    Some(e) => Err(e),
                    None => Ok(out),
                }
            }
            Err(e) => Err(self.lag_err(e)),
        }
    }
    fn grid_density(&mut self) -> Vec<f64> {
        self.integ.grid_density(&self.state).to_vec()
    }
    fn energy(&mut self) -> Result<f64, EngineError> {
        let r = self.integ.energy(&self.state);
        if let Some(e) = self.python_error() {
            return Err(e);
        }
        r.map_err(EngineError::Lagrangian)
    }
    fn scheme(&self) -> &Scheme {
        self.integ.scheme()
    }
    fn set_scheme(&mut self, s: Scheme) {
        self.integ.set_scheme(s);
    }
    fn solver(&self) -> &SolverParams {
        self.integ.solver()
    }
    fn set_solver(&mut self, s: SolverParams) -> Result<(), EngineError> {
        self.integ.set_solver(s).map_err(|e| EngineError::Input(e.to_string()))
    }
    fn to_c_order(&self, f: &[f64]) -> Vec<f64> {
        crate::callback::field_to_c_order(&self.grid, f)
    }
    fn density_to_c_order(&self, rho: &[f64]) -> Vec<f64> {
        crate::callback::density_to_c_order(&self.grid, rho)
    }
}

fn check_dt(dt: f64) -> Result<(), EngineError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(EngineError::Input(format!("dt = {dt}: must be a positive finite number")))
    }
}

/// Build an engine for `spec.cells.len()` dimensions and B-spline degree `spec.degree`.
pub fn build(
    spec: Spec,
    lag: LagSource,
    parts: Particles,
    slot: ErrorSlot,
) -> Result<Box<dyn Engine>, EngineError> {
    struct Build(Spec, LagSource, Particles, ErrorSlot);
    impl Generic for Build {
        type Output = Result<Box<dyn Engine>, EngineError>;
        fn call<const D: usize, K: Basis1d>(self) -> Self::Output
        where
            dyn Configured: ModelFor<D>,
        {
            Core::<D, K>::boxed(self.0, self.1, self.2, self.3)
        }
    }
    let (dim, degree) = (spec.cells.len(), spec.degree);
    dispatch(dim, degree, Build(spec, lag, parts, slot)).map_err(|e| EngineError::Input(e.to_string()))?
}
