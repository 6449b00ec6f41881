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

/// $x = p\,(I + s A)^{-1}$ for a row vector `p` and a row-major `A` (the Euler-A update of
/// one particle), written into `out`; false when $I + sA$ is singular or the result is not
/// finite. Closed form in 1D and 2D (the hot path of every fixed-point sweep), nalgebra above.
#[inline(always)]
pub fn row_solve_shifted<const D: usize>(p: &[f64], a: &[f64], s: f64, out: &mut [f64]) -> bool {
    if D == 1 {
        out[0] = p[0] / (1.0 + s * a[0]);
        return out[0].is_finite();
    }
    if D == 2 {
        let (m00, m01, m10, m11) = (1.0 + s * a[0], s * a[1], s * a[2], 1.0 + s * a[3]);
        let det = m00 * m11 - m01 * m10;
        // x M = p  ⇔  x = p M⁻¹ with M⁻¹ = [[m11, −m01], [−m10, m00]] / det.
        out[0] = (p[0] * m11 - p[1] * m10) / det;
        out[1] = (p[1] * m00 - p[0] * m01) / det;
        return det != 0.0 && out[0].is_finite() && out[1].is_finite();
    }
    match inverse(&shifted(&mat::<D>(a), s)) {
        Some(inv) => {
            store_vector(&row_times(&vector::<D>(p), &inv), out);
            true
        }
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<const D: usize>() {
        let a: Vec<f64> = (0..D * D).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
        let p: Vec<f64> = (0..D).map(|i| 1.0 - 0.7 * i as f64).collect();
        let s = 0.2;
        let mut out = [0.0; 3];
        assert!(row_solve_shifted::<D>(&p, &a, s, &mut out[..D]));
        let inv = inverse(&shifted(&mat::<D>(&a), s)).unwrap();
        let expect = row_times(&vector::<D>(&p), &inv);
        for j in 0..D {
            assert!(
                (out[j] - expect[j]).abs() < 1e-14 * (1.0 + expect[j].abs()),
                "D = {D}: {out:?} vs {expect}"
            );
        }
        // I + sA singular: A = -I/s.
        let mut sing = vec![0.0; D * D];
        for i in 0..D {
            sing[i * D + i] = -1.0 / s;
        }
        assert!(!row_solve_shifted::<D>(&p, &sing, s, &mut out[..D]), "D = {D}: singular not detected");
    }

    #[test]
    fn closed_form_row_solve_matches_nalgebra() {
        check::<1>();
        check::<2>();
        check::<3>();
    }
}
