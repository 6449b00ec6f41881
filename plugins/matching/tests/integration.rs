//! The integration tests of `vpm-matching`, one module per file, in one test binary: the
//! framework's generic code is compiled and linked once instead of once per file.
//! One file's tests: `cargo test --release -p vpm-matching --test integration -- MODULE::`.

mod curves;
mod gauss_newton;
mod landmarks;
mod surfaces;
