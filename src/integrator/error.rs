//! The integrator's errors: a failed step ([`StepError`]: where, when and why) and a refused
//! construction ([`IntegratorError`]).

use std::fmt;

use crate::solver::{SolveError, SolverParamError};

/// A failed time step: where and why. The state is left as it was before the step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    /// Index of the step that failed (the state's step count before it).
    pub step: u64,
    /// Time at the start of the failed step.
    pub t: f64,
    /// Step size.
    pub dt: f64,
    /// Stage of the scheme that failed.
    pub stage: usize,
    /// The solver's error.
    pub source: SolveError,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Shortest round-trip form, in exponent notation when tiny or huge (never 100 digits).
        let num = |x: f64| {
            if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
                format!("{x}")
            } else {
                format!("{x:e}")
            }
        };
        write!(
            f,
            "step {} (t = {}, dt = {}) stage {}: {}",
            self.step,
            num(self.t),
            num(self.dt),
            self.stage,
            self.source
        )
    }
}

impl std::error::Error for StepError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// Why an integrator could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum IntegratorError {
    /// The Lagrangian and the distribution live on different grids.
    GridMismatch,
    /// The solver parameters are invalid (the message names the field).
    InvalidSolver(SolverParamError),
}

impl fmt::Display for IntegratorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegratorError::GridMismatch => {
                write!(f, "the Lagrangian and the distribution use different grids")
            }
            IntegratorError::InvalidSolver(e) => write!(f, "solver parameters: {e}"),
        }
    }
}

impl std::error::Error for IntegratorError {}
