//! A Lagrangian with an advected density written in Python, seen by the framework as a
//! [`vpm::FluidLagrangian`].
//!
//! [`PyFluid`] wraps an object that defines $L(u, \rho)$ of the grid velocity $u$ and the
//! grid density $\rho_k = \[m\]^G_k / V$ of the particles' masses ($V$ the cell volume). The
//! framework's generic discrete-action stage uses the inverse Legendre map
//! $\partial L/\partial u\,(u, \rho) = \[P\]^G$, $\dot Q = \[u\]^P$, and the force
//! $F_\beta = m_\beta \sum_k (\partial L/\partial\rho_k / V)\,\nabla\psi_k(Q_\beta)$ in
//! $\dot P_\beta = F_\beta - P_\beta A_\beta$. The callbacks, with `u`, `b`, `du`, `db`,
//! `u_guess` of shape `(*cells, d)` and `rho`, `drho` of shape `(*cells,)` (C order, as
//! [`crate::callback`] describes):
//!
//! | method | returns |
//! |---|---|
//! | `value(u, rho)` | $L(u, \rho)$, a float |
//! | `momentum(u, rho)` | $b = \partial L/\partial u$, `(*cells, d)` |
//! | `velocity(b, rho, u_guess)` | $u$ solving $\partial L/\partial u\,(u, \rho) = b$, `(*cells, d)` |
//! | `velocity_derivative(u, rho, db, drho)` | $\delta u = (\partial^2_{uu}L)^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)$, `(*cells, d)` |
//! | `density_derivative(u, rho)` | $\partial L/\partial\rho_k$, `(*cells,)` |
//! | `density_derivative_derivative(u, rho, du, drho)` | $\partial^2_{\rho u}L\,\delta u + \partial^2_{\rho\rho}L\,\delta\rho$, `(*cells,)` |
//!
//! `drho` is `None` when the density does not change (read it as zero). `value` is used by
//! the energy and by `vpm.check_discrete_action`, not by the steps. The Hamiltonian is
//! $\langle b, u\rangle - L(u, \rho)$. Particles must carry masses (the integrator's `m`);
//! without them the first call fails with a `vpm.StateError`. An exception in a callback,
//! or a return of the wrong shape (a `ValueError` naming the method and the expected shape),
//! is kept and raised after the step, which leaves the state as it was.

use pyo3::prelude::*;
use vpm::{FluidLagrangian, Grid, GridField, LagrangianError};

use crate::callback::{fill_nan, Arg, Callback, ErrorSlot};

/// The methods a Python object needs to be a [`PyFluid`] (`density_derivative` marks it).
pub const METHODS: [&str; 6] = [
    "value",
    "momentum",
    "velocity",
    "velocity_derivative",
    "density_derivative",
    "density_derivative_derivative",
];

/// $L(u, \rho)$ written in Python (see the module docs for the callbacks).
pub struct PyFluid<const D: usize>(Callback<D>);

impl<const D: usize> PyFluid<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self(Callback::new(obj, grid, slot))
    }

    /// Whether `rho` holds one value per node; otherwise (particles without masses) a
    /// `vpm.StateError` is kept.
    fn has_density(&self, rho: &[f64]) -> bool {
        if rho.len() == self.0.grid.nodes() {
            return true;
        }
        let msg = "m: this Lagrangian uses an advected density (it has density_derivative); \
                   the particles need masses";
        self.0.keep(Err(Python::with_gil(|py| crate::errors::raise(py, "StateError", msg, None))))
    }

    /// `out = obj.name(*args)` (a grid array) when `rho` is a density; NaN otherwise.
    fn field(&self, name: &str, rho: &[f64], args: &[Arg<'_, D>], out: &mut GridField<D>) -> bool {
        let ok = self.has_density(rho) && self.0.call_field(name, args, out);
        if !ok {
            fill_nan(out.as_mut_slice());
        }
        ok
    }

    /// `out = obj.name(*args)` (a density) when `rho` is a density; NaN otherwise.
    fn density(&self, name: &str, rho: &[f64], args: &[Arg<'_, D>], out: &mut [f64]) {
        if !(self.has_density(rho) && self.0.call_density(name, args, out)) {
            fill_nan(out);
        }
    }
}

fn solved(ok: bool) -> Result<(), LagrangianError> {
    if ok {
        Ok(())
    } else {
        Err(LagrangianError::NonFinite)
    }
}

impl<const D: usize> FluidLagrangian<D> for PyFluid<D> {
    fn grid(&self) -> &Grid<D> {
        &self.0.grid
    }
    fn uses_density(&self) -> bool {
        true
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        if !self.has_density(rho) {
            return f64::NAN;
        }
        self.0.call_float("value", &[Arg::Field(u), Arg::Density(rho)])
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        self.field("momentum", rho, &[Arg::Field(u), Arg::Density(rho)], b);
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        let guess = u.clone();
        let args = [Arg::Field(b), Arg::Density(rho), Arg::Field(&guess)];
        solved(self.field("velocity", rho, &args, u))
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        let args = [Arg::Field(u), Arg::Density(rho), Arg::Field(db), Arg::Density(drho)];
        solved(self.field("velocity_derivative", rho, &args, du))
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        self.density("density_derivative", rho, &[Arg::Field(u), Arg::Density(rho)], out);
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        let args = [Arg::Field(u), Arg::Density(rho), Arg::Field(du), Arg::Density(drho)];
        self.density("density_derivative_derivative", rho, &args, out);
    }
}
