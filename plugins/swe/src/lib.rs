//! # swe — shallow water on the vpm framework
//!
//! The rotating-free shallow-water equations with depth $\rho$ as the advected density,
//! discretized by the Variational Particle-Mesh method: particles carry masses $m_\beta$ and
//! momenta $P_\beta$, the periodic grid carries $u$, and the grid Lagrangian is
//! $$L(u, \rho) = \tfrac12 \sum_k \[m\]^G_k |u_k|^2 - \tfrac{g}{2} V \sum_k \rho_k (S\rho)_k,
//! \qquad \rho = \[m\]^G / V,\quad S = (I - \ell^2\Delta_h)^{-1},$$
//! the smoothed potential of the Hamiltonian particle-mesh method (Frank, Gottwald & Reich;
//! [`vpm::linalg::smoothing`]). The inverse Legendre map is $u_k = \[P\]^G_k / \[m\]^G_k$ (every
//! node must carry mass), the force $F_\beta = m_\beta \nabla\[\tfrac12|u|^2 - g S\rho\]^P(Q_\beta)$,
//! and the energy $T + V_{\rm pot}$ with $T = \tfrac12\sum_k \[m\]^G_k |u_k|^2$.
//!
//! - [`model`]: the Lagrangian [`ShallowWater`];
//! - [`init`]: particle lattices with masses from a depth profile;
//! - [`exact`]: Stoker's wet-bed dam break and the linear dispersion relation.
//!
//! ```
//! use vpm::prelude::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let grid = Grid::new([16, 16], [1.0, 1.0])?;
//! let lag = swe::ShallowWater::new(&grid, 1.0, 0.0)?; // g = 1, no smoothing (ℓ = 0)
//! let depth = |x: [f64; 2]| 1.0 + 0.1 * (-((x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2)) / 0.01).exp();
//! let flow = |x: [f64; 2], m: f64| [m * 0.1 * (6.283 * x[1]).sin(), m * 0.05]; // P = m·velocity
//! let mut state = swe::init::lattice_state(&grid, 2, depth, flow)?; // m = ρ(Q)·volume
//! let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
//! let mut integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), SolverParams::default())?;
//! assert!(vpm::check_discrete_action(&mut integ, &state, 1e-3, 3)?.passes(1e-7)); // first test of a model
//! integ.step(&mut state, 1e-3)?;
//! # Ok(())
//! # }
//! ```
#![forbid(unsafe_code)]

pub mod exact;
pub mod init;
pub mod model;
/// The model's registration with the `vpm` program (cargo feature `program`).
#[cfg(feature = "program")]
pub mod program;

pub use model::{ShallowWater, SweError};
