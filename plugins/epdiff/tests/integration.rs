//! The integration tests of `epdiff`, one module per file, in one test binary: the
//! framework's generic code is compiled and linked once instead of once per file.
//! One file's tests: `cargo test --release -p epdiff --test integration -- MODULE::`.

mod filament;
mod init;
mod model;
mod nearfield;
mod peakons;
mod stress;
