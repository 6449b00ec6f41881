//! `vpm._vpm`: the native module of the `vpm` Python package (PyO3 + numpy).
//!
//! - [`Grid`]: the periodic grid (cells, lengths; node coordinates as an array);
//! - [`Model`]: a model of the `vpm` program by its scene name (`epdiff-h1`,
//!   `epdiff-h1-potential`, `shallow-water`) with its `[model]` keys, validated by the
//!   plugin's own `configure` (the same typed errors as a scene);
//! - [`integ::Integrator`]: a scheme and a solver stepping NumPy particles with a model or a
//!   Lagrangian written in Python ([`pylag`]: L(u); [`pyfluid`]: L(u, ρ) with an advected
//!   density; both through [`callback`]);
//! - `action::check_discrete_action`: the framework's discrete-action check on an integrator;
//! - `scene::run_scene_into`: a scene run by the driver's own code path (`vpm run`);
//! - `scene::match_scene_into`: a scene's `[matching]` run as `vpm match` runs it;
//! - `names()`: the scene names of models, bases, schemes, solvers and predictors.
//!
//! Errors are the classes of `vpm/_errors.py` ([`errors`]).
#![allow(rustdoc::private_intra_doc_links)]
#![deny(unsafe_code)]

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use vpm_driver::Configured;

mod action;
mod arrays;
mod callback;
mod engine;
mod errors;
mod integ;
mod pyfluid;
mod pylag;
mod scene;

/// The models and commands of the Python package: the `vpm` program's own
/// ([`vpm_registry::PROGRAM`], the composition root).
pub use vpm_registry::PROGRAM;

/// A periodic uniform grid: `cells[a]` nodes on axis `a` of a box of side `length[a]`; node
/// `k` at `k * length / cells` (1D, 2D or 3D).
#[pyclass(module = "vpm._vpm", frozen)]
#[derive(Clone)]
pub struct Grid {
    pub cells: Vec<usize>,
    pub length: Vec<f64>,
}

#[pymethods]
impl Grid {
    #[new]
    #[pyo3(signature = (cells, length=None))]
    fn new(cells: Vec<usize>, length: Option<Vec<f64>>) -> PyResult<Self> {
        let length = length.unwrap_or_else(|| vec![1.0; cells.len()]);
        if !vpm_driver::dispatch::DIMENSIONS.contains(&cells.len()) {
            return Err(errors::scene(format!(
                "cells = {cells:?}: one entry per axis; the dimension must be {}",
                vpm_driver::dispatch::dimensions_in_words()
            )));
        }
        if length.len() != cells.len() {
            return Err(errors::scene(format!(
                "length = {length:?}: one entry per axis of cells = {cells:?}"
            )));
        }
        if let Some(c) = cells.iter().find(|&&c| c == 0) {
            return Err(errors::scene(format!("cells = {cells:?}: {c} nodes; need at least 1 per axis")));
        }
        if let Some(l) = length.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(errors::scene(format!("length = {length:?}: {l} is not a positive finite number")));
        }
        Ok(Self { cells, length })
    }
    /// Nodes per axis.
    #[getter]
    fn cells(&self) -> Vec<usize> {
        self.cells.clone()
    }
    /// Box side lengths.
    #[getter]
    fn length(&self) -> Vec<f64> {
        self.length.clone()
    }
    /// Dimension (1, 2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.cells.len()
    }
    /// Node spacing per axis.
    #[getter]
    fn spacing(&self) -> Vec<f64> {
        self.cells.iter().zip(&self.length).map(|(&n, &l)| l / n as f64).collect()
    }
    /// Node coordinates, shape `(*cells, d)`: entry `[i0, .., i_{d-1}, a]` is `i_a * spacing[a]`.
    fn coordinates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n: usize = self.cells.iter().product();
        let d = self.cells.len();
        let h = self.spacing();
        let mut out = vec![0.0; n * d];
        for flat in 0..n {
            let mut rest = flat;
            for a in (0..d).rev() {
                let i = rest % self.cells[a];
                rest /= self.cells[a];
                out[flat * d + a] = i as f64 * h[a];
            }
        }
        let mut shape = self.cells.clone();
        shape.push(d);
        arrays::to_numpy(py, out, &shape)
    }
    fn __repr__(&self) -> String {
        format!("Grid(cells={:?}, length={:?})", self.cells, self.length)
    }
}

/// A model of the `vpm` program by its scene name, with its `[model]` keys.
#[pyclass(module = "vpm._vpm", frozen)]
pub struct Model {
    pub name: &'static str,
    pub configured: Arc<dyn Configured>,
}

impl Model {
    /// The model `name` with its keys validated by the plugin.
    pub fn build(py: Python<'_>, name: &str, keys: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let model = PROGRAM.model(name).map_err(|e| errors::cli(py, e))?;
        let table = match keys {
            Some(k) => scene::dict_to_table(k, "model")?,
            None => toml::Table::new(),
        };
        let configured = model.configure(&table).map_err(|e| errors::cli(py, e))?;
        Ok(Self { name: model.name(), configured: Arc::from(configured) })
    }
}

#[pymethods]
impl Model {
    #[new]
    #[pyo3(signature = (name, **keys))]
    fn new(py: Python<'_>, name: &str, keys: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::build(py, name, keys)
    }
    /// The scene name, e.g. `"epdiff-h1"`.
    #[getter]
    fn name(&self) -> &'static str {
        self.name
    }
    /// The resolved keys (defaults filled).
    #[getter]
    fn keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        scene::table_to_py(py, &self.configured.table())
    }
    /// Whether particles must carry masses (an advected density).
    #[getter]
    fn needs_mass(&self) -> bool {
        self.configured.needs_mass()
    }
    fn __repr__(&self) -> String {
        let keys: Vec<String> = self.configured.table().iter().map(|(k, v)| format!("{k}={v}")).collect();
        format!("Model({:?}{}{})", self.name, if keys.is_empty() { "" } else { ", " }, keys.join(", "))
    }
}

/// The scene names of `models`, `bases`, `schemes`, `solvers` and `predictors`.
#[pyfunction]
fn names<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("models", PROGRAM.model_names().collect::<Vec<_>>())?;
    d.set_item("bases", vpm::BasisKind::ALL.iter().map(|b| b.name()).collect::<Vec<_>>())?;
    d.set_item("schemes", vpm::Scheme::NAMES.to_vec())?;
    d.set_item("solvers", vpm::SolverKind::ALL.iter().map(|s| s.name()).collect::<Vec<_>>())?;
    d.set_item("predictors", ["none", "linear", "quadratic"].to_vec())?;
    Ok(d)
}

#[pymodule]
fn _vpm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Grid>()?;
    m.add_class::<Model>()?;
    m.add_class::<integ::Integrator>()?;
    m.add_class::<action::PyActionCheck>()?;
    m.add_function(wrap_pyfunction!(action::check_discrete_action, m)?)?;
    m.add_function(wrap_pyfunction!(names, m)?)?;
    m.add_function(wrap_pyfunction!(scene::run_scene_into, m)?)?;
    m.add_function(wrap_pyfunction!(scene::match_scene_into, m)?)?;
    Ok(())
}
