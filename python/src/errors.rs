//! Rust errors as the Python exceptions of `vpm._errors` (`SceneError`, `StateError`,
//! `RunError`, `SolverError` with its fields, `LagrangianError`).

use pyo3::prelude::*;
use pyo3::types::PyDict;
use vpm::{SolveError, StepError};
use vpm_driver::{CliError, EXIT_INPUT};

use crate::engine::EngineError;

/// An exception of class `name` of `vpm._errors`, built with `msg` and keyword fields.
pub fn raise(py: Python<'_>, name: &str, msg: &str, fields: Option<&Bound<'_, PyDict>>) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let class = py.import("vpm._errors")?.getattr(name)?;
        let value = class.call((msg,), fields)?;
        Ok(PyErr::from_value(value))
    })();
    made.unwrap_or_else(|e| e)
}

/// Invalid input.
pub fn scene(msg: impl AsRef<str>) -> PyErr {
    Python::with_gil(|py| raise(py, "SceneError", msg.as_ref(), None))
}

/// A driver error: exit status 2 is a `SceneError`, 3 a `RunError` (refined to
/// `SolverError` in Python from the message).
pub fn cli(py: Python<'_>, e: CliError) -> PyErr {
    if e.code == EXIT_INPUT {
        raise(py, "SceneError", &e.msg, None)
    } else {
        match py.import("vpm._errors").and_then(|m| m.getattr("_from_run_message")?.call1((e.msg.as_str(),)))
        {
            Ok(v) => PyErr::from_value(v),
            Err(err) => err,
        }
    }
}

fn step_error(py: Python<'_>, e: &StepError) -> PyErr {
    let (solver, iterations, residual) = match &e.source {
        SolveError::NotConverged { solver, iterations, residual }
        | SolveError::Diverged { solver, iterations, residual } => (solver.name(), *iterations, *residual),
        SolveError::Map { solver, iterations, .. } => (solver.name(), *iterations, f64::NAN),
        _ => ("unknown", 0, f64::NAN),
    };
    let d = PyDict::new(py);
    let set = || -> PyResult<()> {
        d.set_item("step", e.step)?;
        d.set_item("t", e.t)?;
        d.set_item("dt", e.dt)?;
        d.set_item("stage", e.stage)?;
        d.set_item("solver", solver)?;
        d.set_item("iterations", iterations)?;
        d.set_item("residual", residual)?;
        Ok(())
    };
    if let Err(err) = set() {
        return err;
    }
    raise(py, "SolverError", &format!("solver failure at {e}"), Some(&d))
}

/// An engine error as a Python exception (a Python Lagrangian's own exception as itself).
pub fn engine(py: Python<'_>, e: EngineError) -> PyErr {
    match e {
        EngineError::Step(s) => step_error(py, &s),
        EngineError::Lagrangian(l) => raise(py, "LagrangianError", &l.to_string(), None),
        EngineError::State(s) => raise(py, "StateError", &s.to_string(), None),
        EngineError::Python(p) => p,
        EngineError::Input(m) => raise(py, "SceneError", &m, None),
    }
}
