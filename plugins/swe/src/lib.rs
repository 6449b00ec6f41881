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

pub mod exact;
pub mod init;
pub mod model;

pub use model::{ShallowWater, SweError};
