//! The integration tests of `vpm`, one module per file, in one test binary: the
//! framework's generic code is compiled and linked once instead of once per file.
//! One file's tests: `cargo test --release -p vpm --test integration -- MODULE::`.

mod common;

mod adjoint;
mod adjoint_density;
mod convergence;
mod density;
mod density_action;
mod density_errors;
mod density_quartic;
mod generic_stage;
mod operators;
mod predictor;
mod solvers;
mod structure;
mod three_d;
mod tracers;
mod user_lagrangian;
