//! `vpm.Integrator`: a Lagrangian (a model, or a Python object), a B-spline basis, a scheme
//! and a solver stepping particles given as NumPy arrays.
//!
//! A Python object is told apart by its methods: `density_derivative` makes it a Lagrangian
//! with an advected density ([`crate::pyfluid`], particles need masses), `apply_h` and
//! `solve_h` a quadratic one, `value`, `momentum`, `velocity`, `velocity_derivative` a
//! general `L(u)` ([`crate::pylag`]).
//!
//! State arrays: `q`, `p` shape `(n, d)`, `j` `(n, d, d)` (when tracked), `m` `(n,)` (with
//! masses); grid arrays `u`, `b` `(*cells, d)`, `rho` `(*cells,)`; all float64, copies.
//! `step` and every step of `run` release the GIL; `run` checks for signals (Ctrl-C) after
//! every step and stops there with the state at the last finished step.

use std::sync::{Arc, Mutex, MutexGuard};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use vpm::{Predictor, Scheme, SolveInfo, SolverKind, SolverParams};

use crate::arrays::{self, to_numpy};
use crate::engine::{self, Engine, LagSource, Particles, Spec};
use crate::{errors, pyfluid, Grid, Model};

/// Steps a particle state with a scheme and a solver.
#[pyclass(module = "vpm._vpm", subclass)]
pub struct Integrator {
    inner: Mutex<Box<dyn Engine>>,
    grid: Grid,
    basis: String,
}

/// The rayon pool the steps run in (as in the `vpm` program: all cores, or
/// `RAYON_NUM_THREADS`).
pub fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| match vpm_driver::limits::build_pool() {
        Ok(p) => Some(p),
        Err(e) => {
            // A bad RAYON_NUM_THREADS: one thread per core instead (rayon's own default
            // would read the same variable).
            eprintln!("vpm: {e}; using one thread per core");
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let stack = vpm_driver::limits::pool_stack();
            rayon::ThreadPoolBuilder::new().num_threads(cores).stack_size(stack).build().ok()
        }
    })
    .as_ref()
}

pub fn pool_install<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    match pool() {
        Some(p) => p.install(f),
        None => f(),
    }
}

fn lag_source(py: Python<'_>, lagrangian: &Bound<'_, PyAny>) -> PyResult<LagSource> {
    if let Ok(m) = lagrangian.downcast::<Model>() {
        return Ok(LagSource::Model(m.get().configured.clone()));
    }
    if let Ok(name) = lagrangian.downcast::<PyString>() {
        let m = Model::build(py, &name.to_cow()?, None)?;
        return Ok(LagSource::Model(m.configured));
    }
    let has = |n: &str| lagrangian.hasattr(n).unwrap_or(false);
    if has("density_derivative") {
        let missing: Vec<&str> = pyfluid::METHODS.iter().copied().filter(|n| !has(n)).collect();
        if !missing.is_empty() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "lagrangian: an object with density_derivative is a Lagrangian L(u, rho) with an \
                 advected density and needs {}; missing: {}",
                pyfluid::METHODS.join(", "),
                missing.join(", ")
            )));
        }
        return Ok(LagSource::Fluid(lagrangian.clone().unbind()));
    }
    if has("apply_h") && has("solve_h") {
        return Ok(LagSource::Quadratic(lagrangian.clone().unbind()));
    }
    if ["value", "momentum", "velocity", "velocity_derivative"].iter().all(|n| has(n)) {
        return Ok(LagSource::General(lagrangian.clone().unbind()));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(
        "lagrangian: expected a vpm.Model, a model name, an object with apply_h(u) and solve_h(b) \
         (quadratic), one with value(u), momentum(u), velocity(b, u_guess), velocity_derivative(u, db), \
         or one with value(u, rho), momentum(u, rho), velocity(b, rho, u_guess), \
         velocity_derivative(u, rho, db, drho), density_derivative(u, rho), \
         density_derivative_derivative(u, rho, du, drho) (an advected density)",
    ))
}

/// Solver parameters from scene names, validated.
pub fn solver_params(
    kind: &str,
    tol: f64,
    max_iter: usize,
    anderson_depth: usize,
    predictor: &str,
) -> PyResult<SolverParams> {
    let kind = SolverKind::from_name(kind).ok_or_else(|| {
        errors::scene(format!("solver = {kind:?}: unknown; allowed: fixed-point, newton, auto"))
    })?;
    let predictor = Predictor::from_name(predictor).ok_or_else(|| {
        errors::scene(format!("predictor = {predictor:?}: unknown; allowed: none, linear, quadratic"))
    })?;
    let p = SolverParams { kind, tol, max_iter, anderson_depth, predictor, ..SolverParams::default() };
    p.validate().map_err(|e| errors::scene(e.to_string()))?;
    Ok(p)
}

fn info_dict<'py>(py: Python<'py>, i: &SolveInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("iterations", i.iterations)?;
    d.set_item("residual", i.residual)?;
    d.set_item("map_evals", i.map_evals)?;
    Ok(d)
}

impl Integrator {
    pub fn lock(&self) -> PyResult<MutexGuard<'_, Box<dyn Engine>>> {
        self.inner.try_lock().map_err(|_| {
            pyo3::exceptions::PyRuntimeError::new_err(
                "the integrator is busy (called from inside its own step, e.g. from a Lagrangian callback)",
            )
        })
    }

    fn shape_nd(&self, n: usize) -> Vec<usize> {
        vec![n, self.grid.dim()]
    }

    /// One step with the GIL released.
    pub fn step_once(&self, py: Python<'_>, dt: f64) -> PyResult<SolveInfo> {
        let mut g = self.lock()?;
        let eng: &mut dyn Engine = &mut **g;
        py.allow_threads(|| pool_install(|| eng.step(dt))).map_err(|e| errors::engine(py, e))
    }

    fn grid_shape(&self) -> Vec<usize> {
        let mut s = self.grid.cells.clone();
        s.push(self.grid.dim());
        s
    }
}

#[pymethods]
impl Integrator {
    #[new]
    #[pyo3(signature = (grid, lagrangian, q, p, *, m=None, track_j=false, basis="bspline3",
        scheme="symplectic-euler-a", solver="fixed-point", tol=1e-12, max_iter=100,
        anderson_depth=0, predictor="quadratic"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        grid: &Grid,
        lagrangian: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        p: &Bound<'_, PyAny>,
        m: Option<&Bound<'_, PyAny>>,
        track_j: bool,
        basis: &str,
        scheme: &str,
        solver: &str,
        tol: f64,
        max_iter: usize,
        anderson_depth: usize,
        predictor: &str,
    ) -> PyResult<Self> {
        let d = grid.dim();
        let q = arrays::particles(q, "q", d, None)?;
        let n = q.len() / d;
        let p = arrays::particles(p, "p", d, Some(n))?;
        let m = m.map(|m| arrays::exact(m, "m", &[n])).transpose()?;
        let kind = vpm::BasisKind::from_name(basis).ok_or_else(|| {
            errors::scene(format!(
                "basis = {basis:?}: unknown; allowed: bspline1, bspline2, bspline3, bspline4"
            ))
        })?;
        let scheme = Scheme::by_name(scheme).map_err(|e| errors::scene(format!("scheme: {e}")))?;
        let solver = solver_params(solver, tol, max_iter, anderson_depth, predictor)?;
        let lag = lag_source(py, lagrangian)?;
        let needs_mass = match &lag {
            LagSource::Model(cfg) => cfg.needs_mass(),
            LagSource::Fluid(_) => true,
            _ => false,
        };
        if needs_mass && m.is_none() {
            return Err(errors::scene("m: this Lagrangian needs particle masses (an advected density)"));
        }
        let spec = Spec {
            cells: grid.cells.clone(),
            length: grid.length.clone(),
            degree: kind.degree(),
            scheme,
            solver,
        };
        let parts = Particles { q, p, m, track_j };
        let slot = Arc::new(Mutex::new(None));
        let eng = engine::build(spec, lag, parts, slot).map_err(|e| errors::engine(py, e))?;
        Ok(Self { inner: Mutex::new(eng), grid: grid.clone(), basis: basis.to_string() })
    }

    /// The grid.
    #[getter]
    fn grid(&self) -> Grid {
        self.grid.clone()
    }
    /// Dimension d.
    #[getter]
    fn dim(&self) -> usize {
        self.grid.dim()
    }
    /// The basis name.
    #[getter]
    fn basis(&self) -> String {
        self.basis.clone()
    }
    fn __len__(&self) -> PyResult<usize> {
        Ok(self.lock()?.len())
    }

    /// Positions, shape (n, d), kept in the box [0, L) after every step.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.lock()?;
        to_numpy(py, g.state().q.to_vec(), &self.shape_nd(g.len()))
    }
    #[setter]
    fn set_q(&self, py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut g = self.lock()?;
        let q = arrays::particles(v, "q", self.grid.dim(), Some(g.len()))?;
        g.set_qp(Some(q), None).map_err(|e| errors::engine(py, e))
    }
    /// Momenta P (momentum × volume), shape (n, d).
    #[getter]
    fn p<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.lock()?;
        to_numpy(py, g.state().p.to_vec(), &self.shape_nd(g.len()))
    }
    #[setter]
    fn set_p(&self, py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut g = self.lock()?;
        let p = arrays::particles(v, "p", self.grid.dim(), Some(g.len()))?;
        g.set_qp(None, Some(p)).map_err(|e| errors::engine(py, e))
    }
    /// Deformation gradients J, shape (n, d, d), or None when not tracked.
    #[getter]
    fn j<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let g = self.lock()?;
        let d = self.grid.dim();
        g.state().j.map(|j| to_numpy(py, j.to_vec(), &[g.len(), d, d])).transpose()
    }
    /// Set J (shape (n, d, d)); None stops tracking it.
    #[setter]
    fn set_j(&self, py: Python<'_>, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let mut g = self.lock()?;
        let d = self.grid.dim();
        let j = v.map(|v| arrays::exact(v, "j", &[g.len(), d, d])).transpose()?;
        g.set_j(j).map_err(|e| errors::engine(py, e))
    }
    /// Masses, shape (n,), or None.
    #[getter]
    fn m<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let g = self.lock()?;
        g.state().m.map(|m| to_numpy(py, m.to_vec(), &[g.len()])).transpose()
    }
    #[setter]
    fn set_m(&self, py: Python<'_>, v: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let mut g = self.lock()?;
        let m = v.map(|v| arrays::exact(v, "m", &[g.len()])).transpose()?;
        g.set_m(m).map_err(|e| errors::engine(py, e))
    }
    /// Periodic image counts, int64 (n, d): q + images·L is the continuous position.
    #[getter]
    fn images<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.lock()?;
        let n = g.len();
        let im = g.state().images.map(|i| i.to_vec()).unwrap_or_else(|| vec![0; n * self.grid.dim()]);
        arrays::to_numpy_i64(py, im, &self.shape_nd(n))
    }
    /// Time.
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.lock()?.state().t)
    }
    #[setter]
    fn set_t(&self, t: f64) -> PyResult<()> {
        let mut g = self.lock()?;
        let s = g.state().step;
        g.set_time(t, s);
        Ok(())
    }
    /// Steps taken.
    #[getter]
    fn step_count(&self) -> PyResult<u64> {
        Ok(self.lock()?.state().step)
    }

    /// Grid velocity u = H⁻¹[P]^G of the current state, shape (*cells, d).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.lock()?;
        let (_, u) = g.grid_fields().map_err(|e| errors::engine(py, e))?;
        to_numpy(py, g.to_c_order(&u), &self.grid_shape())
    }
    /// Grid momentum b = [P]^G, shape (*cells, d).
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut g = self.lock()?;
        let (b, _) = g.grid_fields().map_err(|e| errors::engine(py, e))?;
        to_numpy(py, g.to_c_order(&b), &self.grid_shape())
    }
    /// Grid density ρ = [m]^G / V, shape (*cells,), or None without masses or density.
    #[getter]
    fn rho<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let mut g = self.lock()?;
        let rho = g.grid_density();
        if rho.is_empty() {
            return Ok(None);
        }
        // ρ is one value per node in the flat order (i0 fastest): C order is its transpose.
        to_numpy(py, g.density_to_c_order(&rho), &self.grid.cells).map(Some)
    }
    /// The Hamiltonian ⟨b, u⟩ − L(u, ρ).
    fn energy(&self, py: Python<'_>) -> PyResult<f64> {
        self.lock()?.energy().map_err(|e| errors::engine(py, e))
    }
    /// Total momentum Σ P, shape (d,).
    fn momentum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.lock()?;
        let d = self.grid.dim();
        let mut s = vec![0.0; d];
        for pb in g.state().p.chunks_exact(d) {
            s.iter_mut().zip(pb).for_each(|(a, b)| *a += b);
        }
        to_numpy(py, s, &[d])
    }
    /// P·J per particle, shape (n, d), or None without J.
    fn pj<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let g = self.lock()?;
        let d = self.grid.dim();
        let st = g.state();
        let Some(j) = st.j else { return Ok(None) };
        let n = g.len();
        let mut out = vec![0.0; n * d];
        for b in 0..n {
            for jj in 0..d {
                out[b * d + jj] = (0..d).map(|i| st.p[b * d + i] * j[b * d * d + i * d + jj]).sum();
            }
        }
        to_numpy(py, out, &[n, d]).map(Some)
    }

    /// The scheme's name; set it by name (e.g. "stormer-verlet").
    #[getter]
    fn scheme(&self) -> PyResult<String> {
        Ok(self.lock()?.scheme().name().to_string())
    }
    #[setter]
    fn set_scheme(&self, name: &str) -> PyResult<()> {
        let s = Scheme::by_name(name).map_err(|e| errors::scene(format!("scheme: {e}")))?;
        self.lock()?.set_scheme(s);
        Ok(())
    }
    /// Solver settings: kind, tol, max_iter, anderson_depth, predictor.
    #[getter]
    fn solver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = self.lock()?;
        let s = g.solver();
        let d = PyDict::new(py);
        d.set_item("kind", s.kind.name())?;
        d.set_item("tol", s.tol)?;
        d.set_item("max_iter", s.max_iter)?;
        d.set_item("anderson_depth", s.anderson_depth)?;
        d.set_item("predictor", s.predictor.name())?;
        Ok(d)
    }
    /// Replace solver settings (unnamed ones are kept).
    #[pyo3(signature = (kind=None, tol=None, max_iter=None, anderson_depth=None, predictor=None))]
    fn set_solver(
        &self,
        py: Python<'_>,
        kind: Option<&str>,
        tol: Option<f64>,
        max_iter: Option<usize>,
        anderson_depth: Option<usize>,
        predictor: Option<&str>,
    ) -> PyResult<()> {
        let mut g = self.lock()?;
        let s = g.solver().clone();
        let p = solver_params(
            kind.unwrap_or(s.kind.name()),
            tol.unwrap_or(s.tol),
            max_iter.unwrap_or(s.max_iter),
            anderson_depth.unwrap_or(s.anderson_depth),
            predictor.unwrap_or(s.predictor.name()),
        )?;
        g.set_solver(p).map_err(|e| errors::engine(py, e))
    }

    /// Advance by one step of size dt (GIL released); returns {iterations, residual,
    /// map_evals}. On failure the state is left as before the step.
    fn step<'py>(&self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let info = self.step_once(py, dt)?;
        info_dict(py, &info)
    }

    fn __repr__(&self) -> PyResult<String> {
        let g = self.lock()?;
        Ok(format!(
            "Integrator(n={}, grid={}, basis={:?}, scheme={:?}, t={})",
            g.len(),
            self.grid.__repr__(),
            self.basis,
            g.scheme().name(),
            g.state().t
        ))
    }
}
