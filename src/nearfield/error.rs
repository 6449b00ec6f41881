//! Why a near field could not be set up.

use std::fmt;

use crate::lagrangian::LagrangianError;
use crate::linalg::symbol::SymbolError;

/// Why a correction could not be set up.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum NearFieldError {
    /// The radii are not finite, or not $0 \le r_1 < r_c$.
    InvalidParams { cutoff: f64, switch_from: f64 },
    /// The cutoff reaches half the domain along `axis` (the minimum image would be ambiguous).
    CutoffTooLarge { axis: usize, cutoff: f64, half_length: f64 },
    /// The Lagrangian uses a density: its velocity is not $H^{-1}b$ with a fixed $H$.
    UsesDensity,
    /// $H^{-1}$ is not circulant (two solves at different nodes disagree by this much,
    /// relative).
    NotTranslationInvariant { deviation: f64 },
    /// The inverse Legendre solve for the lattice Green's function failed.
    Lagrangian(LagrangianError),
    /// [`NearForm::Grid`] needs what is missing here.
    GridFormUnsupported { reason: &'static str },
    /// The grid form's total kernel is not positive: its smallest over its largest symbol on
    /// the lattice of one particle per cell (`GridPart::lattice_symbol_ratio`).
    Indefinite { ratio: f64 },
    /// The grid form's circulant could not be built.
    Symbol(SymbolError),
}

impl fmt::Display for NearFieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NearFieldError::InvalidParams { cutoff, switch_from } => write!(
                f,
                "near-field cutoff {cutoff} and switch radius {switch_from} (in cells) must be \
                 finite with 0 <= switch < cutoff"
            ),
            NearFieldError::CutoffTooLarge { axis, cutoff, half_length } => write!(
                f,
                "near-field cutoff {cutoff} reaches half the domain ({half_length}) along axis {axis}"
            ),
            NearFieldError::UsesDensity => {
                write!(f, "the near-field correction needs a Lagrangian without density (u = H⁻¹ b)")
            }
            NearFieldError::NotTranslationInvariant { deviation } => write!(
                f,
                "the near-field correction needs a circulant H (its inverse differs between \
                 nodes by {deviation:e} relative)"
            ),
            NearFieldError::Lagrangian(e) => write!(f, "lattice Green's function: {e}"),
            NearFieldError::GridFormUnsupported { reason } => {
                write!(f, "the grid form of the near field needs {reason}")
            }
            NearFieldError::Indefinite { ratio } => write!(
                f,
                "the grid form's total kernel is not positive at this resolution and these radii \
                 (smallest/largest symbol {ratio:.2e} on a lattice of one particle per cell): \
                 refine the grid, widen the switch, or use the pair form"
            ),
            NearFieldError::Symbol(e) => write!(f, "the grid form's circulant: {e}"),
        }
    }
}

impl std::error::Error for NearFieldError {}
