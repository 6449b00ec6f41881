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
//!   interpolation $[u]^P_\beta = \sum_k u_k \psi_k(Q_\beta)$ on a rank's local field;
//! - [`fft`]: the circulant solve $u = H^{-1} b$ ($H = M + \alpha^2 K$) by local real FFTs and a
//!   global transpose, with the serial solver's symbol;
//! - [`migrate`]: particles (input index, $Q$, $P$, $J$, mass) move to the neighbour rank
//!   owning their new position; a particle that crossed more than one slab in a step is a
//!   typed error; [`migrate::gather`] restores the input order;
//! - [`reduce`]: energies, momenta, residual norms and inner products that are bit-identical
//!   on every rank;
//! - [`selftest`]: those checks against the serial passes over any communicator (the MPI
//!   example runs them under `mpirun`).
//!
//! Not here yet: the `vpm run` driver on top of these (the schemes' stages, the solvers'
//! inner products, outputs and checkpoints per rank).
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]

pub mod comm;
pub mod fft;
pub mod migrate;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod reduce;
pub mod selftest;
pub mod slab;
pub mod spread;
pub mod thread;

pub use comm::{CommError, Communicator, SelfComm};
pub use fft::{DistributedCirculant, SolveError};
pub use migrate::{MigrateError, Particles};
#[cfg(feature = "mpi")]
pub use mpi_comm::MpiComm;
pub use slab::{Halo, Slab, SlabError};
pub use thread::ThreadComm;
