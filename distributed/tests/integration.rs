//! The decomposition on 1–4 in-process ranks ([`ThreadComm`](vpm_distributed::ThreadComm))
//! against the serial vpm passes.

mod comm;
mod common;
mod euler_a;
mod halo;
mod migration;
mod reduce;
mod solve;
