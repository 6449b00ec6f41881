//! The EPDiff-H¹ grid Lagrangian $L(u) = \tfrac12 u \cdot H u$ with
//! $$H = M + \alpha^2 K, \qquad M_{kl} = \int N_k N_l\,dx, \qquad K_{kl} = \int \nabla N_k \cdot \nabla N_l\,dx,$$
//! on P1 hats (1D) or Q1 bilinear elements (2D) of a periodic uniform grid (paper §8). It
//! discretizes $m = (1 - \alpha^2 \Delta) u$ in weak form: $H u = b$ with $b = M m$.
//!
//! Two solvers for the same matrix:
//! - [`h1_lagrangian`]: the FFT path ([`vpm::CirculantLagrangian`]), the default;
//! - [`SparseH1`]: element-by-element assembly into a sparse CSC matrix, factored once by
//!   faer's sparse Cholesky $H = L L^\top$ (the path that carries over to non-uniform grids).

mod exact;
mod potential;
mod sparse;

use std::fmt;

use vpm::linalg::circulant::{CirculantError, SeparableTerm};
use vpm::{CirculantLagrangian, Grid};

pub use exact::H1Kernel1d;
pub use potential::H1Potential;
pub use sparse::SparseH1;

/// Why the H¹ Lagrangian could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// $\alpha$ must be a positive finite number.
    BadAlpha { alpha: f64 },
    /// The grid is too small for the periodic FE stencil (need at least 3 nodes per axis).
    GridTooSmall { axis: usize, cells: usize },
    /// The FFT operator rejected the matrix.
    Circulant(CirculantError),
    /// The sparse matrix could not be assembled or factored.
    Sparse { reason: String },
    /// Gravity $g$ must be a finite number $\ge 0$.
    BadGravity { g: f64 },
    /// The smoothing length $\ell$ must be a finite number $\ge 0$.
    BadSmoothing { ell: f64 },
    /// A period must be a positive finite number.
    BadPeriod { period: f64 },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::BadAlpha { alpha } => {
                write!(f, "alpha = {alpha}: the H1 length scale must be a positive finite number")
            }
            ModelError::GridTooSmall { axis, cells } => {
                write!(f, "axis {axis} has {cells} nodes; the periodic P1/Q1 matrix needs at least 3")
            }
            ModelError::Circulant(e) => write!(f, "FFT Helmholtz operator: {e}"),
            ModelError::Sparse { reason } => write!(f, "sparse Helmholtz matrix: {reason}"),
            ModelError::BadGravity { g } => write!(f, "g = {g}: gravity must be a finite number >= 0"),
            ModelError::BadSmoothing { ell } => {
                write!(f, "smoothing = {ell}: the smoothing length must be a finite number >= 0")
            }
            ModelError::BadPeriod { period } => {
                write!(f, "period = {period}: the domain length must be a positive finite number")
            }
        }
    }
}

impl std::error::Error for ModelError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ModelError::Circulant(e) => Some(e),
            _ => None,
        }
    }
}

impl From<CirculantError> for ModelError {
    fn from(e: CirculantError) -> Self {
        ModelError::Circulant(e)
    }
}

/// Check $\alpha > 0$ finite and at least 3 nodes per axis.
pub(crate) fn validate<const D: usize>(grid: &Grid<D>, alpha: f64) -> Result<(), ModelError> {
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(ModelError::BadAlpha { alpha });
    }
    for (axis, &cells) in grid.cells().iter().enumerate() {
        if cells < 3 {
            return Err(ModelError::GridTooSmall { axis, cells });
        }
    }
    Ok(())
}

/// The separable stencil terms of $H = M + \alpha^2 K$ (P1/Q1).
pub fn h1_terms<const D: usize>(grid: &Grid<D>, alpha: f64) -> Result<Vec<SeparableTerm<D>>, ModelError> {
    validate(grid, alpha)?;
    let mut terms = vpm::linalg::fe::mass(grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(grid, alpha * alpha));
    Ok(terms)
}

/// The H¹ Lagrangian $\tfrac12 u\cdot(M + \alpha^2 K)u$ with the FFT inverse Legendre map.
///
/// ```
/// let grid = vpm::Grid::new([64], [10.0]).unwrap();
/// let lag = epdiff::h1_lagrangian(&grid, 1.0).unwrap();
/// assert!(epdiff::h1_lagrangian(&grid, -1.0).is_err());
/// # let _ = lag;
/// ```
pub fn h1_lagrangian<const D: usize>(
    grid: &Grid<D>,
    alpha: f64,
) -> Result<CirculantLagrangian<D>, ModelError> {
    let terms = h1_terms(grid, alpha)?;
    Ok(CirculantLagrangian::new(grid.clone(), terms)?)
}
