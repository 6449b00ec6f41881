//! NumPy arrays in and out: any array-like of numbers is converted to float64 (lists, ints,
//! float32, non-contiguous views: copied in logical order); a wrong shape, or an object that
//! is not numeric, is a `SceneError` naming the argument and the expected shape.

use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors;

/// A new float64 array of `shape` holding `data` (C order).
pub fn to_numpy<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape.to_vec())?.into_any())
}

/// A new int64 array of `shape`.
pub fn to_numpy_i64<'py>(py: Python<'py>, data: Vec<i64>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape.to_vec())?.into_any())
}

/// `obj` as float64 values in C order, with its shape.
pub fn from_any(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    // Complex values would be cast with only a warning (the imaginary part dropped).
    if let Ok(kind) = obj.getattr("dtype").and_then(|d| d.getattr("kind")) {
        if kind.extract::<String>().is_ok_and(|k| k == "c") {
            return Err(errors::scene(format!("{name}: complex values; expected real numbers (float64)")));
        }
    }
    let arr: PyArrayLikeDyn<f64, AllowTypeChange> = obj.extract().map_err(|e| {
        errors::scene(format!("{name}: expected an array of real numbers (converted to float64): {e}"))
    })?;
    let shape = arr.shape().to_vec();
    let data: Vec<f64> = arr.as_array().iter().copied().collect();
    Ok((data, shape))
}

/// A per-particle array of `d` components: shape `(n, d)` (or `(n,)` when `d == 1`).
pub fn particles(obj: &Bound<'_, PyAny>, name: &str, d: usize, n: Option<usize>) -> PyResult<Vec<f64>> {
    let (data, shape) = from_any(obj, name)?;
    let ok_shape = match shape.as_slice() {
        [_, k] => *k == d,
        [_] => d == 1,
        _ => false,
    };
    let rows = shape.first().copied().unwrap_or(0);
    if !ok_shape || n.is_some_and(|n| n != rows) {
        let want = match n {
            Some(n) => format!("({n}, {d})"),
            None => format!("(n, {d})"),
        };
        return Err(errors::scene(format!("{name}: shape {shape:?}; expected {want}")));
    }
    Ok(data)
}

/// An array of exactly `want` shape.
pub fn exact(obj: &Bound<'_, PyAny>, name: &str, want: &[usize]) -> PyResult<Vec<f64>> {
    let (data, shape) = from_any(obj, name)?;
    if shape != want {
        return Err(errors::scene(format!("{name}: shape {shape:?}; expected {want:?}")));
    }
    Ok(data)
}
