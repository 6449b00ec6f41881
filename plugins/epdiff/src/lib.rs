//! # epdiff — EPDiff-H¹ on the vpm framework
//!
//! The Euler–Poincaré equation on the diffeomorphisms with the H¹ metric,
//! $$\partial_t m + u\cdot\nabla m + (\nabla u)^\top m + m\,(\nabla\cdot u) = 0, \qquad m = (1 - \alpha^2\Delta)u,$$
//! discretized by the Variational Particle-Mesh method of Cotter & Holm: particles carry
//! momenta $P_\beta$, the periodic grid carries $u$ with $H u = \sum_\beta P_\beta\psi(Q_\beta)$.
//!
//! - [`model`]: the grid Lagrangian $H = M + \alpha^2 K$ (P1/Q1), FFT and sparse-Cholesky paths,
//!   and [`H1Potential`], EPDiff-H¹ with the potential energy of an advected density;
//! - [`init`]: particle lattices and momenta from momentum/velocity profiles or peakons;
//! - [`diagnostics`]: energy, momenta, $P\cdot J$, Kelvin circulation, the discrete
//!   Euler–Poincaré covector;
//! - [`peakons`]: 1D peak tracking, line fits, phase shifts, exact periodic peakon
//!   references and an N-peakon ODE integrator.
#![forbid(unsafe_code)]

pub mod model;
pub mod peakons;
/// The model's registration with the `vpm` program (cargo feature `program`).
#[cfg(feature = "program")]
pub mod program;
/// The quartic density model's registration with the `vpm` program (feature `program`).
#[cfg(feature = "program")]
pub mod quartic_program;
pub mod scenes;

/// Energy, momenta, P·J, circulation (moved to the framework; kept here for existing paths).
pub use vpm::diagnostics;
/// Particle lattices and momenta (moved to the framework; kept here for existing paths).
pub use vpm::init;

pub use model::{h1_lagrangian, H1Kernel1d, H1Potential, ModelError, SparseH1};
