//! Global reductions that give the same bits on every rank.
//!
//! Each helper first reduces this rank's values locally (a plain left-to-right sum over its
//! particles or owned nodes), then combines the per-rank partials with
//! [`Communicator::all_reduce_sum`] / [`Communicator::all_reduce_max`], which add them in rank
//! order on every rank. So every rank holds identical energies, momenta, residual norms and
//! inner products, and a solver that tests `norm < tol` takes the same decision (the same
//! iteration count) everywhere. The values depend on the rank count only through the order
//! of the additions (round-off), not on timing.

use crate::comm::{CommError, Communicator};

/// $\sum$ over ranks of one value per rank.
pub fn sum<C: Communicator + ?Sized>(comm: &C, x: f64) -> Result<f64, CommError> {
    let mut v = [x];
    comm.all_reduce_sum(&mut v)?;
    Ok(v[0])
}

/// Several sums at once (e.g. the `D` components of the total momentum $\sum_\beta P_\beta$).
pub fn sums<C: Communicator + ?Sized, const N: usize>(
    comm: &C,
    mut x: [f64; N],
) -> Result<[f64; N], CommError> {
    comm.all_reduce_sum(&mut x)?;
    Ok(x)
}

/// $\sum_i x_i$ over every rank's local `x`.
pub fn sum_all<C: Communicator + ?Sized>(comm: &C, x: &[f64]) -> Result<f64, CommError> {
    sum(comm, x.iter().sum())
}

/// The total of interleaved `N`-vectors (`x[i N + c]`): e.g. $\sum_\beta P_\beta$ over
/// particles stored `P[β D + a]`.
pub fn vector_sum<C: Communicator + ?Sized, const N: usize>(
    comm: &C,
    x: &[f64],
) -> Result<[f64; N], CommError> {
    let mut s = [0.0; N];
    for v in x.chunks_exact(N) {
        for c in 0..N {
            s[c] += v[c];
        }
    }
    sums(comm, s)
}

/// $\max$ over ranks of one value per rank (NaN if any rank has NaN).
pub fn max<C: Communicator + ?Sized>(comm: &C, x: f64) -> Result<f64, CommError> {
    let mut v = [x];
    comm.all_reduce_max(&mut v)?;
    Ok(v[0])
}

/// $\max_i |x_i|$ over every rank's local `x` (NaN if any entry is NaN).
pub fn max_abs<C: Communicator + ?Sized>(comm: &C, x: &[f64]) -> Result<f64, CommError> {
    let local =
        x.iter().fold(0.0f64, |m, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v.abs()) });
    max(comm, local)
}

/// The global inner product $a \cdot b$ of distributed vectors (GMRES, Anderson).
pub fn dot<C: Communicator + ?Sized>(comm: &C, a: &[f64], b: &[f64]) -> Result<f64, CommError> {
    if a.len() != b.len() {
        return Err(CommError::BadLength { what: "dot", expected: a.len(), got: b.len() });
    }
    sum(comm, a.iter().zip(b).map(|(x, y)| x * y).sum())
}

/// Several inner products in one reduction: `pairs[i] = (a_i, b_i)` (GMRES'
/// Gram–Schmidt against all basis vectors at once).
pub fn dots<C: Communicator + ?Sized>(comm: &C, pairs: &[(&[f64], &[f64])]) -> Result<Vec<f64>, CommError> {
    let mut v = Vec::with_capacity(pairs.len());
    for (a, b) in pairs {
        if a.len() != b.len() {
            return Err(CommError::BadLength { what: "dots", expected: a.len(), got: b.len() });
        }
        v.push(a.iter().zip(*b).map(|(x, y)| x * y).sum());
    }
    comm.all_reduce_sum(&mut v)?;
    Ok(v)
}

/// The global Euclidean norm $\|x\|_2$ (residual norms).
pub fn norm2<C: Communicator + ?Sized>(comm: &C, x: &[f64]) -> Result<f64, CommError> {
    dot(comm, x, x).map(f64::sqrt)
}

/// The grid energy $\tfrac12 \sum_k b_k \cdot u_k$ over the owned nodes of every rank
/// ($\tfrac12 b^\top H^{-1} b$ with $u = H^{-1} b$, eq 11).
pub fn grid_energy<C: Communicator + ?Sized>(comm: &C, b: &[f64], u: &[f64]) -> Result<f64, CommError> {
    dot(comm, b, u).map(|d| 0.5 * d)
}
