//! Calling a Python object's methods from inside a step: the arrays that cross the boundary
//! and the slot that keeps the first error.
//!
//! Grid vector fields cross as NumPy arrays of shape `(*cells, d)`, C order, entry
//! `[i0, (i1, (i2,)) c]` the component `c` at node `(i0, i1, i2)` (the layout of
//! `final/u.npy`);
//! densities (one value per node) as arrays of shape `(*cells,)`, C order (the layout of
//! `final/rho.npy`); an empty density slice (the framework's "the density does not change")
//! crosses as `None`. Returned arrays are converted to float64 and must have exactly the
//! expected shape. Each call takes the GIL.
//!
//! The framework's trait methods cannot fail (or fail only with a
//! [`vpm::LagrangianError`]), so a Python exception, or a return value of the wrong shape or
//! type, is kept in an [`ErrorSlot`] and the call reports failure (the caller returns NaN or
//! `LagrangianError::NonFinite`); the integrator then fails the step and the binding raises
//! the kept exception.

use std::sync::{Arc, Mutex};

use numpy::{AllowTypeChange, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use vpm::{Grid, GridField};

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

/// Copy a density (one value per node, the grid's flat order) into a `(*cells,)` C-order
/// array.
pub fn density_to_c_order<const D: usize>(grid: &Grid<D>, rho: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; rho.len()];
    for (k, r) in rho.iter().enumerate() {
        out[grid.c_order_index(k)] = *r;
    }
    out
}

/// The inverse of [`density_to_c_order`].
pub fn c_order_to_density<const D: usize>(grid: &Grid<D>, a: &[f64], rho: &mut [f64]) {
    for (k, r) in rho.iter_mut().enumerate() {
        *r = a[grid.c_order_index(k)];
    }
}

/// The shape `(*cells, d)` of a grid array.
pub fn grid_shape<const D: usize>(grid: &Grid<D>) -> Vec<usize> {
    let mut s = grid.cells().to_vec();
    s.push(D);
    s
}

/// One argument of a callback.
pub enum Arg<'a, const D: usize> {
    /// A grid vector field, passed as `(*cells, d)`.
    Field(&'a GridField<D>),
    /// A density, passed as `(*cells,)`; an empty slice is passed as `None`.
    Density(&'a [f64]),
}

/// A Python object and the grid its arrays live on.
pub struct Callback<const D: usize> {
    pub obj: Py<PyAny>,
    pub grid: Grid<D>,
    pub slot: ErrorSlot,
}

impl<const D: usize> Callback<D> {
    pub fn new(obj: Py<PyAny>, grid: Grid<D>, slot: ErrorSlot) -> Self {
        Self { obj, grid, slot }
    }

    fn arg<'py>(&self, py: Python<'py>, a: &Arg<'_, D>) -> PyResult<Bound<'py, PyAny>> {
        match a {
            Arg::Field(f) => {
                let data = field_to_c_order(&self.grid, f.as_slice());
                Ok(numpy::PyArray1::from_vec(py, data).reshape(grid_shape(&self.grid))?.into_any())
            }
            Arg::Density([]) => Ok(py.None().into_bound(py)),
            Arg::Density(r) => {
                let data = density_to_c_order(&self.grid, r);
                Ok(numpy::PyArray1::from_vec(py, data).reshape(self.grid.cells().to_vec())?.into_any())
            }
        }
    }

    /// `obj.name(*args)` as a Python object.
    fn call<'py>(&self, py: Python<'py>, name: &str, args: &[Arg<'_, D>]) -> PyResult<Bound<'py, PyAny>> {
        let arrays: Vec<Bound<PyAny>> = args.iter().map(|a| self.arg(py, a)).collect::<PyResult<_>>()?;
        let args = PyTuple::new(py, arrays)?;
        self.obj.bind(py).call_method1(name, args)
    }

    /// `obj.name(*args)` as float64 values in C order, checked to have shape `want`
    /// (`what` names the layout in the message).
    fn call_array(
        &self,
        py: Python<'_>,
        name: &str,
        args: &[Arg<'_, D>],
        want: &[usize],
        what: &str,
    ) -> PyResult<Vec<f64>> {
        let v = self.call(py, name, args)?;
        let arr: PyArrayLikeDyn<f64, AllowTypeChange> = v.extract().map_err(|e| {
            PyValueError::new_err(format!("{name} must return a float array of shape {want:?} {what}: {e}"))
        })?;
        if arr.shape() != want {
            return Err(PyValueError::new_err(format!(
                "{name} returned an array of shape {:?}; expected {want:?} {what}",
                arr.shape()
            )));
        }
        Ok(arr.as_array().iter().copied().collect())
    }

    /// `out = obj.name(*args)`, a grid array `(*cells, d)`; false (the error kept) on failure.
    pub fn call_field(&self, name: &str, args: &[Arg<'_, D>], out: &mut GridField<D>) -> bool {
        let r = Python::with_gil(|py| -> PyResult<()> {
            let flat = self.call_array(py, name, args, &grid_shape(&self.grid), "(*cells, d)")?;
            c_order_to_field(&self.grid, &flat, out.as_mut_slice());
            Ok(())
        });
        self.keep(r)
    }

    /// `out = obj.name(*args)`, a density `(*cells,)`; false (the error kept) on failure.
    pub fn call_density(&self, name: &str, args: &[Arg<'_, D>], out: &mut [f64]) -> bool {
        let r = Python::with_gil(|py| -> PyResult<()> {
            let flat = self.call_array(py, name, args, &self.grid.cells(), "(*cells,)")?;
            c_order_to_density(&self.grid, &flat, out);
            Ok(())
        });
        self.keep(r)
    }

    /// `obj.name(*args)` as a float; NaN (the error kept) on failure.
    pub fn call_float(&self, name: &str, args: &[Arg<'_, D>]) -> f64 {
        let mut x = f64::NAN;
        let r = Python::with_gil(|py| -> PyResult<()> {
            x = self
                .call(py, name, args)?
                .extract::<f64>()
                .map_err(|e| PyValueError::new_err(format!("{name} must return a float: {e}")))?;
            Ok(())
        });
        if self.keep(r) {
            x
        } else {
            f64::NAN
        }
    }

    /// Keep the first error; true when `r` is `Ok`.
    pub fn keep(&self, r: PyResult<()>) -> bool {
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

/// Every entry NaN (the value a failed callback leaves).
pub fn fill_nan(x: &mut [f64]) {
    x.iter_mut().for_each(|v| *v = f64::NAN);
}
