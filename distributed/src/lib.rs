//! # vpm-distributed — domain decomposition for vpm
//!
//! The pieces a distributed VPM run is built from, written against one [`Communicator`]
//! trait so that the same code runs on one rank ([`SelfComm`]), on in-process ranks
//! ([`ThreadComm`], which is how `cargo test` checks the decomposition without MPI) and on
//! MPI (`MpiComm`, the `mpi` feature):
//!
//! - [`slab`]: the periodic grid cut into slabs of planes along its slowest (last) axis,
//!   local fields with halos as wide as the stencil, and the two halo exchanges — the sum of
//!   halo contributions onto their owners after a spread, the fill of halos from their
//!   owners before an interpolation; decompositions thinner than the halo are refused with
//!   the largest rank count allowed;
//! - [`spread`]: the B-spline spread $b_k = \sum_\beta c_\beta \psi_k(Q_\beta)$ and
//!   interpolation $\[u\]^P_\beta = \sum_k u_k \psi_k(Q_\beta)$ on a rank's local field;
//! - [`fft`]: the circulant solve $u = H^{-1} b$ ($H = M + \alpha^2 K$) by local real FFTs and a
//!   global transpose, with the serial solver's symbol;
//! - [`migrate`]: particles (input index, $Q$, $P$, $J$, mass) move to the neighbour rank
//!   owning their new position; a particle that crossed more than one slab in a step is a
//!   typed error; [`migrate::gather`] restores the input order;
//! - [`reduce`]: energies, momenta, residual norms and inner products that are bit-identical
//!   on every rank;
//! - [`euler_a`]: the first distributed scheme step on top of these — EPDiff-H¹ with
//!   symplectic Euler A and fixed-point iteration in 1D, 2D and 3D ([`EulerA`]): spread →
//!   halo sum → distributed solve → halo fill → fused gather/update/spread sweep → global
//!   residual (every rank takes the same iteration count) → $Q'$, $J'$ → migration; it agrees
//!   with the serial `vpm::Integrator` to round-off (1e-15) on 1–3 ranks;
//! - [`selftest`]: those checks against the serial passes over any communicator (the MPI
//!   example runs them under `mpirun`).
//!
//! ```
//! use vpm::grid::Grid;
//! use vpm::linalg::fe;
//! use vpm_distributed::{reduce, Communicator, DistributedCirculant, Halo, Slab, ThreadComm};
//!
//! // Three in-process ranks: each owns a slab of the 8 × 7 grid's planes (3, 2, 2 of 7) and
//! // solves (M + 0.01 K) u = b on it; the energy ½ b·u is the same bits on every rank.
//! let grid = Grid::new([8, 7], [1.0, 1.0]).unwrap();
//! let energies = ThreadComm::run(3, |comm| {
//!     let slab = Slab::for_comm(grid.clone(), comm, Halo { lo: 1, hi: 2 }).unwrap();
//!     let mut terms = fe::mass(&grid, 1.0);
//!     terms.extend(fe::stiffness(&grid, 0.01));
//!     let b = vec![1.0; slab.owned_nodes()];
//!     let mut u = vec![0.0; b.len()];
//!     DistributedCirculant::new(slab, terms).unwrap().solve_scalar(comm, &b, &mut u).unwrap();
//!     reduce::grid_energy(comm, &b, &u).unwrap()
//! })
//! .unwrap();
//! // b = 1 is the constant mode: u = b / (h₀ h₁ · 1), energy ½ n_g / (h₀ h₁) = ½ · 56 · 56.
//! assert!((energies[0] - 0.5 * 56.0 * 56.0).abs() < 1e-9);
//! assert!(energies.iter().all(|e| e.to_bits() == energies[0].to_bits()));
//! ```
//!
//! Not here yet: the other schemes (Euler B, Störmer–Verlet, midpoint, compositions) and
//! solvers (Anderson, Newton–GMRES over [`reduce::dots`]), the density models, and the
//! `vpm run` driver on top of these (scenes, outputs and checkpoints per rank, `mpirun`).
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]

pub mod comm;
pub mod euler_a;
pub mod fft;
pub mod migrate;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
mod passes;
pub mod reduce;
pub mod selftest;
pub mod slab;
pub mod spread;
pub mod thread;

pub use comm::{CommError, Communicator, SelfComm};
pub use euler_a::{EulerA, EulerAError, EulerAInfo, EulerAParams};
pub use fft::{DistributedCirculant, SolveError};
pub use migrate::{MigrateError, Particles};
#[cfg(feature = "mpi")]
pub use mpi_comm::MpiComm;
pub use slab::{Halo, Slab, SlabError};
pub use thread::ThreadComm;
