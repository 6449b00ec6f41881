//! Lagrangians written in Python, seen by the framework as Rust Lagrangians.
//!
//! - [`PyQuadratic`] implements [`vpm::QuadraticLagrangian`] on an object with
//!   `apply_h(u) -> Hu` and `solve_h(b) -> u`, so it is a [`vpm::GridLagrangian`] and a
//!   [`vpm::FluidLagrangian`] through the framework's blanket impls and gets every scheme and
//!   solver unchanged;
//! - [`PyGeneral`] implements [`vpm::GridLagrangian`] on an object with `value(u)`,
//!   `momentum(u)`, `velocity(b, u_guess)` and `velocity_derivative(u, db)` (a non-quadratic
//!   Lagrangian).
//!
//! Arrays cross the boundary as described in [`crate::callback`]: grid arrays of shape
//! `(*cells, d)`, C order; a Python exception or a wrong-shaped return is kept in the
//! [`crate::callback::ErrorSlot`] and raised after the step.
//!
//! A Lagrangian with an advected density, $L(u, \rho)$, is [`crate::pyfluid::PyFluid`].

use pyo3::prelude::*;
use vpm::{Grid, GridField, GridLagrangian, LagrangianError, QuadraticLagrangian};

use crate::callback::{fill_nan, Arg, Callback, ErrorSlot};

/// A quadratic Lagrangian $\tfrac12 u\cdot Hu$ written in Python (`apply_h`, `solve_h`).
pub struct PyQuadratic<const D: usize>(Callback<D>);

impl<const D: usize> PyQuadratic<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self(Callback::new(obj, grid, slot))
    }
}

impl<const D: usize> QuadraticLagrangian<D> for PyQuadratic<D> {
    fn grid(&self) -> &Grid<D> {
        &self.0.grid
    }
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>) {
        if !self.0.call_field("apply_h", &[Arg::Field(u)], out) {
            fill_nan(out.as_mut_slice());
        }
    }
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        if !self.0.call_field("solve_h", &[Arg::Field(b)], u) {
            fill_nan(u.as_mut_slice());
        }
    }
}

/// A general Lagrangian $L(u)$ written in Python (`value`, `momentum`, `velocity`,
/// `velocity_derivative`).
pub struct PyGeneral<const D: usize>(Callback<D>);

impl<const D: usize> PyGeneral<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self(Callback::new(obj, grid, slot))
    }
}

impl<const D: usize> GridLagrangian<D> for PyGeneral<D> {
    fn grid(&self) -> &Grid<D> {
        &self.0.grid
    }
    fn value(&self, u: &GridField<D>) -> f64 {
        self.0.call_float("value", &[Arg::Field(u)])
    }
    fn momentum(&self, u: &GridField<D>, b: &mut GridField<D>) {
        if !self.0.call_field("momentum", &[Arg::Field(u)], b) {
            fill_nan(b.as_mut_slice());
        }
    }
    fn velocity(&mut self, b: &GridField<D>, u: &mut GridField<D>) -> Result<(), LagrangianError> {
        let guess = u.clone();
        if self.0.call_field("velocity", &[Arg::Field(b), Arg::Field(&guess)], u) {
            Ok(())
        } else {
            Err(LagrangianError::NonFinite)
        }
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        db: &GridField<D>,
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        if self.0.call_field("velocity_derivative", &[Arg::Field(u), Arg::Field(db)], du) {
            Ok(())
        } else {
            Err(LagrangianError::NonFinite)
        }
    }
}
