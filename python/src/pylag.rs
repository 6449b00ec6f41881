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
//! Grid arrays cross the boundary as NumPy arrays of shape `(*cells, d)`, C order, entry
//! `[i0, (i1,) c]` the component `c` at node `(i0, i1)` (the layout of `final/u.npy`). Each
//! call takes the GIL. The framework's trait methods cannot fail (or fail only with a
//! [`LagrangianError`]), so a Python exception, or an array of the wrong shape, is kept in an
//! [`ErrorSlot`] and the call returns NaN (or `LagrangianError::NonFinite`); the integrator
//! then fails the step and the binding raises the kept exception.

use std::sync::{Arc, Mutex};

use numpy::{AllowTypeChange, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use vpm::{Grid, GridField, GridLagrangian, LagrangianError, QuadraticLagrangian};

/// The first Python exception raised inside a Lagrangian callback during a step.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// Copy a component-major grid field into a `(*cells, d)` C-order array.
pub fn field_to_c_order<const D: usize>(grid: &Grid<D>, f: &[f64]) -> Vec<f64> {
    let n = grid.nodes();
    let mut out = vec![0.0; n * D];
    for k in 0..n {
        let c_flat = grid.c_order_index(k);
        for c in 0..D {
            out[c_flat * D + c] = f[c * n + k];
        }
    }
    out
}

/// The inverse of [`field_to_c_order`].
pub fn c_order_to_field<const D: usize>(grid: &Grid<D>, a: &[f64], f: &mut [f64]) {
    let n = grid.nodes();
    for k in 0..n {
        let c_flat = grid.c_order_index(k);
        for c in 0..D {
            f[c * n + k] = a[c_flat * D + c];
        }
    }
}

/// The shape `(*cells, d)` of a grid array.
pub fn grid_shape<const D: usize>(grid: &Grid<D>) -> Vec<usize> {
    let mut s = grid.cells().to_vec();
    s.push(D);
    s
}

/// A Python object and the grid its arrays live on.
struct Callback<const D: usize> {
    obj: Py<PyAny>,
    grid: Grid<D>,
    slot: ErrorSlot,
}

impl<const D: usize> Callback<D> {
    fn array<'py>(&self, py: Python<'py>, f: &GridField<D>) -> PyResult<Bound<'py, PyAny>> {
        let data = field_to_c_order(&self.grid, f.as_slice());
        Ok(numpy::PyArray1::from_vec(py, data).reshape(grid_shape(&self.grid))?.into_any())
    }

    /// `obj.name(*fields)` as a Python object.
    fn call<'py>(&self, py: Python<'py>, name: &str, args: &[&GridField<D>]) -> PyResult<Bound<'py, PyAny>> {
        let arrays: Vec<Bound<PyAny>> = args.iter().map(|f| self.array(py, f)).collect::<PyResult<_>>()?;
        let args = pyo3::types::PyTuple::new(py, arrays)?;
        self.obj.bind(py).call_method1(name, args)
    }

    /// `out = obj.name(*fields)`, a grid array; on error NaN and the error kept.
    fn call_field(&self, name: &str, args: &[&GridField<D>], out: &mut GridField<D>) -> bool {
        let r = Python::with_gil(|py| -> PyResult<()> {
            let v = self.call(py, name, args)?;
            let arr: PyArrayLikeDyn<f64, AllowTypeChange> = v.extract().map_err(|e| {
                PyValueError::new_err(format!(
                    "{name} must return a float array of shape {:?}: {e}",
                    grid_shape(&self.grid)
                ))
            })?;
            let want = grid_shape(&self.grid);
            if arr.shape() != want.as_slice() {
                return Err(PyValueError::new_err(format!(
                    "{name} returned an array of shape {:?}; expected {:?} (*cells, d)",
                    arr.shape(),
                    want
                )));
            }
            let view = arr.as_array();
            let flat: Vec<f64> = view.iter().copied().collect();
            c_order_to_field(&self.grid, &flat, out.as_mut_slice());
            Ok(())
        });
        self.keep(r)
    }

    /// `obj.name(*fields)` as a float; NaN and the error kept on failure.
    fn call_float(&self, name: &str, args: &[&GridField<D>]) -> f64 {
        let mut x = f64::NAN;
        let r = Python::with_gil(|py| -> PyResult<()> {
            x = self.call(py, name, args)?.extract::<f64>()?;
            Ok(())
        });
        if self.keep(r) {
            x
        } else {
            f64::NAN
        }
    }

    fn keep(&self, r: PyResult<()>) -> bool {
        match r {
            Ok(()) => true,
            Err(e) => {
                if let Ok(mut s) = self.slot.lock() {
                    if s.is_none() {
                        *s = Some(e);
                    }
                }
                false
            }
        }
    }
}

fn fill_nan<const D: usize>(f: &mut GridField<D>) {
    f.as_mut_slice().iter_mut().for_each(|x| *x = f64::NAN);
}

/// A quadratic Lagrangian $\tfrac12 u\cdot Hu$ written in Python (`apply_h`, `solve_h`).
pub struct PyQuadratic<const D: usize>(Callback<D>);

impl<const D: usize> PyQuadratic<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self(Callback { obj, grid, slot })
    }
}

impl<const D: usize> QuadraticLagrangian<D> for PyQuadratic<D> {
    fn grid(&self) -> &Grid<D> {
        &self.0.grid
    }
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>) {
        if !self.0.call_field("apply_h", &[u], out) {
            fill_nan(out);
        }
    }
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        if !self.0.call_field("solve_h", &[b], u) {
            fill_nan(u);
        }
    }
}

/// A general Lagrangian $L(u)$ written in Python (`value`, `momentum`, `velocity`,
/// `velocity_derivative`).
pub struct PyGeneral<const D: usize>(Callback<D>);

impl<const D: usize> PyGeneral<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self(Callback { obj, grid, slot })
    }
}

impl<const D: usize> GridLagrangian<D> for PyGeneral<D> {
    fn grid(&self) -> &Grid<D> {
        &self.0.grid
    }
    fn value(&self, u: &GridField<D>) -> f64 {
        self.0.call_float("value", &[u])
    }
    fn momentum(&self, u: &GridField<D>, b: &mut GridField<D>) {
        if !self.0.call_field("momentum", &[u], b) {
            fill_nan(b);
        }
    }
    fn velocity(&mut self, b: &GridField<D>, u: &mut GridField<D>) -> Result<(), LagrangianError> {
        let guess = u.clone();
        if self.0.call_field("velocity", &[b, &guess], u) {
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
        if self.0.call_field("velocity_derivative", &[u, db], du) {
            Ok(())
        } else {
            Err(LagrangianError::NonFinite)
        }
    }
}
