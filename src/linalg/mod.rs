//! Linear algebra the schemes need: circulant FFT solves, finite-element stencils, GMRES and
//! small per-particle matrices.

pub mod circulant;
pub mod fe;
mod fft3d;
pub mod gmres;
pub mod small;
pub mod smoothing;
pub mod symbol;
