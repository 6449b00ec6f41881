//! Per-particle D×D algebra on flat row-major slices, through nalgebra.
//!
//! Particle matrices live in flat arrays (`a[i*D + j]` = $A_{ij}$); these helpers view one
//! of them as an `nalgebra::SMatrix` and do the few operations the schemes need.

use nalgebra::{SMatrix, SVector};

/// A D×D matrix.
pub type Mat<const D: usize> = SMatrix<f64, D, D>;
/// A D-vector.
pub type Vector<const D: usize> = SVector<f64, D>;

/// Read a row-major D×D matrix.
#[inline(always)]
pub fn mat<const D: usize>(a: &[f64]) -> Mat<D> {
    Mat::<D>::from_row_slice(&a[..D * D])
}

/// Write a matrix row-major.
#[inline(always)]
pub fn store_mat<const D: usize>(m: &Mat<D>, out: &mut [f64]) {
    for i in 0..D {
        for j in 0..D {
            out[i * D + j] = m[(i, j)];
        }
    }
}

/// Read a D-vector.
#[inline(always)]
pub fn vector<const D: usize>(x: &[f64]) -> Vector<D> {
    Vector::<D>::from_column_slice(&x[..D])
}

/// Write a D-vector.
#[inline(always)]
pub fn store_vector<const D: usize>(v: &Vector<D>, out: &mut [f64]) {
    out[..D].copy_from_slice(v.as_slice());
}

/// Row vector times matrix, $(p\,M)_j = \sum_i p_i M_{ij}$.
#[inline(always)]
pub fn row_times<const D: usize>(p: &Vector<D>, m: &Mat<D>) -> Vector<D> {
    m.transpose() * p
}

/// `I + s A`.
#[inline(always)]
pub fn shifted<const D: usize>(a: &Mat<D>, s: f64) -> Mat<D> {
    Mat::<D>::identity() + a * s
}

/// Inverse, or `None` when singular or not finite.
#[inline(always)]
pub fn inverse<const D: usize>(m: &Mat<D>) -> Option<Mat<D>> {
    let inv = m.try_inverse()?;
    inv.iter().all(|x| x.is_finite()).then_some(inv)
}
