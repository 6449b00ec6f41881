//! What every optimiser of this crate logs and returns: one [`IterRow`] per iteration (row 0
//! at the initial guess), the CSV of those rows, the caller's [`IterHook`], and the common
//! [`MatchResult`] with the optimiser that produced it.

use std::io::Write;
use std::path::Path;

use crate::landmarks::{Evaluation, MatchError};

/// Which optimiser produced a [`MatchResult`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Optimizer {
    /// argmin's L-BFGS with the More–Thuente line search, restarted on line-search failure.
    Lbfgs,
    /// Levenberg–Marquardt on the Gauss–Newton model (landmarks, σ > 0).
    GaussNewton,
}

impl Optimizer {
    /// The name `matching.optimizer` and `run.json` use.
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Lbfgs => "lbfgs",
            Optimizer::GaussNewton => "gauss-newton",
        }
    }
}

/// Called with each row as it is logged (row 0 included); `false` stops the optimiser with
/// [`MatchError::Interrupted`].
pub type IterHook = Box<dyn FnMut(&IterRow) -> bool + Send>;

/// One iteration as the optimiser logged it.
#[derive(Clone, Debug, PartialEq)]
pub struct IterRow {
    pub iteration: u64,
    pub objective: f64,
    pub energy: f64,
    pub data: f64,
    pub grad_norm: f64,
    pub wall_s: f64,
}

/// The CSV header of [`IterRow`]s.
pub(crate) const CSV_HEADER: &str = "iteration,objective,energy,data,grad_norm,wall_s\n";

impl IterRow {
    /// The row of `e` at `iteration`.
    pub(crate) fn of(iteration: u64, e: &Evaluation, wall_s: f64) -> Self {
        IterRow {
            iteration,
            objective: e.objective,
            energy: e.energy,
            data: e.data,
            grad_norm: norm(&e.gradient),
            wall_s,
        }
    }

    /// The row as one CSV line.
    pub(crate) fn csv_line(&self) -> String {
        format!(
            "{},{:e},{:e},{:e},{:e},{:.6}\n",
            self.iteration, self.objective, self.energy, self.data, self.grad_norm, self.wall_s
        )
    }
}

/// The per-iteration CSV, flushed after every row.
pub(crate) struct CsvLog(std::io::BufWriter<std::fs::File>);

impl CsvLog {
    /// Create the file and write its header.
    pub(crate) fn create(path: &Path) -> Result<Self, MatchError> {
        let f = std::fs::File::create(path)
            .map_err(|e| MatchError::Io { reason: format!("{}: {e}", path.display()) })?;
        let mut w = std::io::BufWriter::new(f);
        w.write_all(CSV_HEADER.as_bytes()).map_err(|e| MatchError::Io { reason: e.to_string() })?;
        Ok(CsvLog(w))
    }

    pub(crate) fn write(&mut self, row: &IterRow) -> Result<(), MatchError> {
        let w = &mut self.0;
        w.write_all(row.csv_line().as_bytes())
            .and_then(|_| w.flush())
            .map_err(|e| MatchError::Io { reason: e.to_string() })
    }
}

/// The result of an optimiser ([`crate::minimize`], [`crate::Landmarks::gauss_newton`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MatchResult {
    /// The optimiser that ran.
    pub optimizer: Optimizer,
    /// The initial momenta of the last iterate.
    pub p0: Vec<f64>,
    /// Their evaluation ($J$, $E$, $D$, gradient, $Q(T)$).
    pub best: Evaluation,
    /// Iterations (accepted steps).
    pub iterations: u64,
    /// Objective-and-gradient evaluations (forward plus reverse sweeps).
    pub evaluations: usize,
    /// Why the optimiser stopped.
    pub reason: String,
    /// Whether $\lvert\nabla_{P_0} J\rvert_2 \le$ `gtol` at [`Self::p0`] (only the gradient
    /// counts: no cost-change test).
    pub converged: bool,
    /// $\lvert\nabla J\rvert_2$ at the initial guess (the relative gradient is
    /// `grad_norm / grad_norm_initial`).
    pub grad_norm_initial: f64,
    /// L-BFGS: restarts from steepest descent after a failed line search; Gauss–Newton:
    /// rejected trial steps.
    pub restarts: usize,
    /// Tangent-linear directions swept (Gauss–Newton: Jacobian columns and Hessian products;
    /// 0 for L-BFGS).
    pub tangent_directions: usize,
    /// Wall time in seconds.
    pub wall_s: f64,
    /// One row per iteration, after the row of the initial guess (iteration 0).
    pub history: Vec<IterRow>,
    /// The iteration hook asked to stop: [`Self::p0`] is the last iterate it saw, not a
    /// minimiser (`converged` says whether it happens to pass the gradient test).
    pub interrupted: bool,
}

impl MatchResult {
    /// $\lvert\nabla J\rvert_2$ at [`Self::p0`].
    pub fn grad_norm(&self) -> f64 {
        norm(&self.best.gradient)
    }
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
