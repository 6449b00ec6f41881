//! `vpm.check_discrete_action`: the framework's discrete-action check
//! ([`vpm::check_discrete_action`]) on an integrator's Lagrangian, scheme and solver.
//!
//! Every scheme is a critical point of the discrete action
//! $A_d = \sum_i \tau_i [L(u_i, \rho(\bar Q_i)) + \Pi_i\cdot(\phi_i(Q_i, Q_{i+1}) - \[u_i\]^P(\bar Q_i))]$;
//! the check takes `steps` steps of `dt` from the integrator's state (a copy: the state is
//! not changed, the predictor restarts), then measures by central differences the largest
//! relative directional derivative of $A_d$ in the positions, the multipliers and the grid
//! velocities (0: stationary; ≈ 1e-8 along a trajectory solved to 1e-12; a wrong derivative of
//! $L$ shows as 1e-2…1). It uses only $L$'s `value`, so it tests a Python Lagrangian's
//! derivatives independently of them. The steps release the GIL; an exception raised in a
//! Python Lagrangian comes out as itself.

use pyo3::prelude::*;

use crate::errors;
use crate::integ::{pool_install, Integrator};

/// The measured stationarity of the discrete action.
#[pyclass(module = "vpm._vpm", frozen, name = "ActionCheck")]
pub struct PyActionCheck(vpm::ActionCheck);

#[pymethods]
impl PyActionCheck {
    /// Largest relative derivative over the interior positions Q_i.
    #[getter]
    fn positions(&self) -> f64 {
        self.0.positions
    }
    /// Over the multipliers Π_i.
    #[getter]
    fn multipliers(&self) -> f64 {
        self.0.multipliers
    }
    /// Over the grid velocities u_i.
    #[getter]
    fn velocities(&self) -> f64 {
        self.0.velocities
    }
    /// Stages recorded (interior nodes = stages − 1).
    #[getter]
    fn stages(&self) -> usize {
        self.0.stages
    }
    /// The largest of positions, multipliers and velocities.
    #[getter]
    fn worst(&self) -> f64 {
        self.0.worst()
    }
    /// Whether every relative derivative is at most `tol` (1e-7 is a good default).
    #[pyo3(signature = (tol=1e-7))]
    fn passes(&self, tol: f64) -> bool {
        self.0.passes(tol)
    }
    fn __repr__(&self) -> String {
        format!(
            "ActionCheck(positions={:e}, multipliers={:e}, velocities={:e}, stages={})",
            self.0.positions, self.0.multipliers, self.0.velocities, self.0.stages
        )
    }
}

/// Check that `steps` steps of `dt` from the integrator's state are a critical point of the
/// discrete action; returns an `ActionCheck`.
#[pyfunction]
#[pyo3(signature = (integrator, dt, steps=3))]
pub fn check_discrete_action(
    py: Python<'_>,
    integrator: PyRef<'_, Integrator>,
    dt: f64,
    steps: usize,
) -> PyResult<PyActionCheck> {
    if steps == 0 {
        return Err(errors::scene("steps = 0: the check needs at least one step"));
    }
    let mut g = integrator.lock()?;
    let eng: &mut dyn crate::engine::Engine = &mut **g;
    let r = py.allow_threads(|| pool_install(|| eng.check_action(dt, steps)));
    r.map(PyActionCheck).map_err(|e| errors::engine(py, e))
}
