//! 1D peakons: peak tracking on the grid, line fits and phase shifts, and exact references.
//!
//! - [`find_peaks`] finds the local maxima of a grid velocity and refines their position
//!   below the grid spacing ([`Refine`]); [`PeakTrack`] follows one peak through time with
//!   periodic unwrapping;
//! - [`fit_line`] and [`phase_shift`] turn a track into an asymptotic speed and a shift;
//! - [`exact`]: the periodic Green function, the periodic one-peakon speed
//!   $c = (P/2\alpha)\coth(L/2\alpha)$, two-peakon phase shifts, and an N-peakon ODE
//!   integrator (classical RK4 with Richardson-checked tiny steps) as a reference.

pub mod exact;
mod fit;
pub mod results;
mod tracking;

use std::fmt;

pub use exact::{periodic_peakon_speed, two_peakon_phase_shifts, NPeakon};
pub use fit::{fit_line, phase_shift, LineFit, PhaseShift};
pub use results::{
    fast_phase_shift, first_peakon_speed, tallest_peak_track, track_line, unwrap_positions, ShiftOrigin,
};
pub use tracking::{find_peaks, find_peaks_into, Peak, PeakTrack, Refine};

/// Why a peakon measurement failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum PeakonError {
    /// Fewer samples than a fit needs.
    TooFewSamples { needed: usize, got: usize },
    /// Input arrays of different lengths.
    Length { expected: usize, got: usize },
    /// All sample times are equal: the slope is undefined.
    Degenerate,
    /// A parameter is invalid (message names it).
    BadParameter { reason: String },
    /// The ODE integration produced NaN or infinity.
    NonFinite { t: f64 },
}

impl fmt::Display for PeakonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PeakonError::TooFewSamples { needed, got } => {
                write!(f, "need at least {needed} samples, got {got}")
            }
            PeakonError::Length { expected, got } => write!(f, "expected {expected} entries, got {got}"),
            PeakonError::Degenerate => write!(f, "all sample times are equal; cannot fit a line"),
            PeakonError::BadParameter { reason } => write!(f, "{reason}"),
            PeakonError::NonFinite { t } => write!(f, "N-peakon integration became non-finite at t = {t}"),
        }
    }
}

impl std::error::Error for PeakonError {}
