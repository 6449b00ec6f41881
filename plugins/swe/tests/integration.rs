//! The integration tests of `swe`, one module per file, in one test binary: the
//! framework's generic code is compiled and linked once instead of once per file.
//! One file's tests: `cargo test --release -p swe --test integration -- MODULE::`.

mod action;
mod density;
mod structure;
mod waves;
