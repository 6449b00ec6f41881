//! Reference runs shared by tests and examples (one definition of each paper experiment):
//! 1D peakon runs with peak tracking ([`run_1d`]) and the 2D filament scene ([`filament_2d`]).

mod filament;
mod line;
mod peakon_cases;

use std::fmt;

use vpm::StepError;

use crate::diagnostics::DiagnosticsError;
use crate::init::InitError;
use crate::model::ModelError;

pub use filament::{filament_2d, FilamentReport, FilamentScene};
pub use line::{run_1d, Line1d, Run1dReport};
pub use peakon_cases::{
    fig5_speed, head_on, overtaking_phase_shift, overtaking_reference, sech2_first_peakon_speed,
    single_peakon_speed, HeadOn, OVERTAKE,
};

/// Why a reference run failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum RunError {
    /// The Lagrangian could not be built.
    Model(ModelError),
    /// The initial condition was invalid.
    Init(InitError),
    /// A time step failed (the solver's typed error, with step and time).
    Step(StepError),
    /// A diagnostic failed.
    Diagnostics(DiagnosticsError),
    /// A parameter is invalid.
    BadParameter { reason: String },
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Model(e) => write!(f, "model: {e}"),
            RunError::Init(e) => write!(f, "initial condition: {e}"),
            RunError::Step(e) => write!(f, "time step: {e}"),
            RunError::Diagnostics(e) => write!(f, "diagnostics: {e}"),
            RunError::BadParameter { reason } => write!(f, "{reason}"),
        }
    }
}

impl std::error::Error for RunError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RunError::Model(e) => Some(e),
            RunError::Init(e) => Some(e),
            RunError::Step(e) => Some(e),
            RunError::Diagnostics(e) => Some(e),
            RunError::BadParameter { .. } => None,
        }
    }
}

impl From<ModelError> for RunError {
    fn from(e: ModelError) -> Self {
        RunError::Model(e)
    }
}
impl From<InitError> for RunError {
    fn from(e: InitError) -> Self {
        RunError::Init(e)
    }
}
impl From<StepError> for RunError {
    fn from(e: StepError) -> Self {
        RunError::Step(e)
    }
}
impl From<DiagnosticsError> for RunError {
    fn from(e: DiagnosticsError) -> Self {
        RunError::Diagnostics(e)
    }
}
