//! Global reductions that give the same bits on every rank.
//!
//! Each helper first reduces this rank's values locally (a plain left-to-right sum over its
//! particles or owned nodes), then combines the per-rank partials with
//! [`Communicator::all_reduce_sum`] / [`Communicator::all_reduce_max`], which add them in rank
//! order on every rank. So every rank holds identical energies, momenta, residual norms and
//! inner products, and a solver that tests `norm < tol` takes the same decision (the same
//! iteration count) everywhere. The values depend on the rank count only through the order
//! of the additions (round-off), not on timing.
//!
//! [`sum_exact`] goes further: the correctly rounded sum of every rank's values (Shewchuk's
//! exact partials, as Python's `math.fsum`), which is one number whatever the order of the
//! values — the same bits on any rank count, and equal to the serial run's `sum_exact`.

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

/// Add `x` exactly into the non-overlapping partials `p` (increasing magnitude): after the
/// call, `Σ p` equals the old `Σ p + x` exactly (barring overflow).
fn add_exact(p: &mut Vec<f64>, mut x: f64) {
    let mut i = 0;
    for k in 0..p.len() {
        let mut y = p[k];
        if x.abs() < y.abs() {
            std::mem::swap(&mut x, &mut y);
        }
        let hi = x + y;
        let lo = y - (hi - x);
        if lo != 0.0 {
            p[i] = lo;
            i += 1;
        }
        x = hi;
    }
    p.truncate(i);
    p.push(x);
}

/// The partials' sum rounded once to nearest (ties to even), as `math.fsum` does.
fn round_partials(p: &[f64]) -> f64 {
    let Some((&top, rest)) = p.split_last() else { return 0.0 };
    let (mut hi, mut lo) = (top, 0.0);
    let mut n = rest.len();
    while n > 0 {
        let (x, y) = (hi, p[n - 1]);
        n -= 1;
        hi = x + y;
        lo = y - (hi - x);
        if lo != 0.0 {
            break;
        }
    }
    // Half-way case: the rest pushes a tie towards the side of `lo`.
    if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
        let y = lo * 2.0;
        let x = hi + y;
        if y == x - hi {
            hi = x;
        }
    }
    hi
}

/// The correctly rounded $\sum_i x_i$ over every rank's local `x`: the same bits on every
/// rank and on any number of ranks (one rank: the serial value). Non-finite values give the
/// plain sum of the non-finite ones (NaN, or ±∞), the same on every rank.
pub fn sum_exact<C: Communicator + ?Sized>(comm: &C, x: &[f64]) -> Result<f64, CommError> {
    let mut partials = Vec::new();
    let mut special = 0.0;
    let mut any_special = false;
    for &v in x {
        if v.is_finite() {
            add_exact(&mut partials, v);
        } else {
            special += v;
            any_special = true;
        }
    }
    // Ship the partials with the special sum and its flag in front.
    let mut msg = vec![if any_special { 1.0 } else { 0.0 }, special];
    msg.extend_from_slice(&partials);
    let all = comm.all_gather(&msg)?;
    let (mut merged, mut special, mut any_special) = (Vec::new(), 0.0, false);
    for part in &all {
        if let [flag, sp, rest @ ..] = part.as_slice() {
            if *flag != 0.0 {
                special += sp;
                any_special = true;
            }
            for &v in rest {
                add_exact(&mut merged, v);
            }
        }
    }
    if any_special {
        return Ok(special);
    }
    let s = round_partials(&merged);
    // An exact sum past the f64 range overflows the partials: report it as ±∞ (or NaN).
    Ok(if merged.iter().all(|v| v.is_finite()) { s } else { merged.iter().sum() })
}
