//! Passive tracers: particles with zero momentum, moved by the grid velocity but never solved
//! for.
//!
//! Every scheme updates a particle's momentum by a linear map of its own momentum,
//! $P'_\beta = P_\beta M_\beta$, so $P_\beta = 0$ stays exactly zero, and such a particle
//! adds nothing to the grid momentum $b = [P]^G$. It is a passive tracer of $u$. The Euler-A
//! stage therefore solves for the *active* particles only and afterwards moves the tracers by
//! the same explicit formulas with the converged velocity,
//! $Q'_\beta = Q_\beta + \tau [u]^P_\beta(Q)$, $J'_\beta = (I + \tau A_\beta) J_\beta$.
//! The `Right` and `Midpoint` stages solve for the active particles the same way and then
//! move each tracer by its own small fixed point at the converged $u$ (which tracers do not
//! change): $Q'_\beta = Q_\beta + \tau [u]^P(\bar Q_\beta)$ with $\bar Q = (1-\theta)Q + \theta Q'$
//! ($\theta = 1$, ½), $J' = (I - \theta\tau A)^{-1}(I + (1-\theta)\tau A) J$ at $\bar Q$.
//! The active particles' trajectory is therefore bit for bit the same whatever tracers are
//! added (their chunking and summation order depend on the active set alone), and the cost
//! of the implicit iterations scales with the active particles (the Fig 8 top hat: 1/8).

use rayon::prelude::*;

use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::linalg::small::{mat, store_mat, Mat};
use crate::solver::{MapError, SolveError};

/// Tracers moved per interpolation pass of an explicit (Euler-A) tracer update.
const TRACER_CHUNK: usize = 1 << 18;
/// Particles per parallel task of the tracer copies.
const PAR: usize = 4096;

/// The split of a state into active and passive particles, with compact copies of the active
/// ones. Buffers are kept between steps (no allocation once sized).
#[derive(Debug, Default)]
pub(crate) struct TracerSplit<const D: usize> {
    /// Indices of the active particles, in order (`u32`: 4 bytes per particle, not 8; a
    /// state of more than `u32::MAX` particles is not split).
    pub active: Vec<u32>,
    passive: Vec<u32>,
    /// Compact active positions, momenta and (when tracked) deformation gradients.
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    pub j: Vec<f64>,
    pub q_next: Vec<f64>,
    pub p_next: Vec<f64>,
    /// Tracer positions, velocities and velocity gradients.
    tq: Vec<f64>,
    tv: Vec<f64>,
    ta: Vec<f64>,
    /// Tracer end positions and sample points of the implicit updates.
    tx: Vec<f64>,
    tbar: Vec<f64>,
}

impl<const D: usize> TracerSplit<D> {
    /// Classify the particles by momentum; true when the split pays, i.e. some particles
    /// are passive and some are active (with none active there is nothing to solve for).
    /// When it does, the tracers' momenta (zeros, bit for bit: a tracer's $P' = P$) are
    /// already copied into `p_next`, in the same pass that checks them.
    pub fn select(&mut self, p: &[f64], p_next: &mut [f64]) -> bool {
        // Momenta that are zero stay zero and non-zero ones stay non-zero, so the split of
        // the last step almost always holds: check it in parallel instead of rebuilding it.
        let n = p.len() / D;
        if self.active.len() + self.passive.len() == n
            && self.active_hold(p)
            && copy_rows_while_zero::<D>(&self.passive, p, p_next)
        {
            return !self.active.is_empty() && !self.passive.is_empty();
        }
        self.active.clear();
        self.passive.clear();
        if u32::try_from(n).is_err() {
            // Indices would not fit: solve for every particle (the same trajectory, slower).
            return false;
        }
        for (beta, pb) in (0u32..).zip(p.chunks_exact(D)) {
            if pb.iter().all(|&x| x == 0.0) {
                self.passive.push(beta);
            } else {
                self.active.push(beta);
            }
        }
        let pays = !self.active.is_empty() && !self.passive.is_empty();
        if pays {
            copy_rows_while_zero::<D>(&self.passive, p, p_next);
        }
        pays
    }

    /// Whether every active particle of the current split still carries momentum.
    fn active_hold(&self, p: &[f64]) -> bool {
        self.active.par_iter().with_min_len(4096).all(|&b| {
            let b = b as usize;
            p[b * D..b * D + D].iter().any(|&x| x != 0.0)
        })
    }

    /// Copy the active particles into the compact buffers.
    pub fn compact(&mut self, q: &[f64], p: &[f64], j: Option<&[f64]>) {
        let n = self.active.len();
        self.q.clear();
        self.p.clear();
        for beta in self.active.iter().map(|&b| b as usize) {
            self.q.extend_from_slice(&q[beta * D..beta * D + D]);
            self.p.extend_from_slice(&p[beta * D..beta * D + D]);
        }
        self.j.clear();
        if let Some(j) = j {
            let dd = D * D;
            for beta in self.active.iter().map(|&b| b as usize) {
                self.j.extend_from_slice(&j[beta * dd..beta * dd + dd]);
            }
        }
        self.q_next.resize(n * D, 0.0);
        self.p_next.resize(n * D, 0.0);
    }

    /// Write the solved active particles back into the full arrays `q_next`, `p_next`, `j`.
    pub fn expand(&self, q_next: &mut [f64], p_next: &mut [f64], j: Option<&mut [f64]>) {
        for (i, beta) in self.active.iter().map(|&b| b as usize).enumerate() {
            q_next[beta * D..beta * D + D].copy_from_slice(&self.q_next[i * D..i * D + D]);
            p_next[beta * D..beta * D + D].copy_from_slice(&self.p_next[i * D..i * D + D]);
        }
        if let Some(j) = j {
            let dd = D * D;
            for (i, beta) in self.active.iter().map(|&b| b as usize).enumerate() {
                j[beta * dd..beta * dd + dd].copy_from_slice(&self.j[i * dd..i * dd + dd]);
            }
        }
    }

    /// Move the tracers with the grid velocity `u`: $Q' = Q + \tau [u]^P(Q)$,
    /// $J' = (I + \tau A) J$ ($P' = P$ was written by [`select`](Self::select)).
    #[allow(clippy::too_many_arguments)]
    pub fn advect<X: VpmDistribution<D>>(
        &mut self,
        dist: &mut X,
        u: &GridField<D>,
        tau: f64,
        q: &[f64],
        q_next: &mut [f64],
        j: Option<&mut [f64]>,
    ) {
        let Some(j) = j else {
            // One pass over the tracers' positions.
            dist.advect_points(u, tau, &self.passive, q, q_next);
            return;
        };
        let dd = D * D;
        // In chunks, so that the tracer buffers stay bounded (a million tracers would
        // otherwise hold 32 bytes each here).
        for chunk in self.passive.chunks(TRACER_CHUNK) {
            let m = chunk.len();
            self.tq.resize(m * D, 0.0);
            self.tq.par_chunks_mut(D * PAR).zip(chunk.par_chunks(PAR)).for_each(|(tq, idx)| {
                for (t, beta) in tq.chunks_exact_mut(D).zip(idx.iter().map(|&b| b as usize)) {
                    t.copy_from_slice(&q[beta * D..beta * D + D]);
                }
            });
            self.tv.resize(m * D, 0.0);
            self.ta.resize(m * dd, 0.0);
            dist.interpolate(u, &self.tq, &mut self.tv, Some(&mut self.ta));
            for (i, beta) in chunk.iter().map(|&b| b as usize).enumerate() {
                let step = Mat::<D>::identity() + mat::<D>(&self.ta[i * dd..]) * tau;
                let jm = step * mat::<D>(&j[beta * dd..]);
                store_mat(&jm, &mut j[beta * dd..beta * dd + dd]);
            }
            move_tracers::<D>(chunk, &self.tv, tau, q, q_next);
        }
    }
}

impl<const D: usize> TracerSplit<D> {
    /// Move the tracers through the implicit position update of a `Right` (θ = 1) or
    /// `Midpoint` (θ = ½) stage at the converged grid velocity `u`: per tracer, the fixed
    /// point $x \leftarrow Q + \tau [u]^P((1-\theta)Q + \theta x)$ to the weighted tolerance
    /// `tol` (weight one over the smallest spacing `h`), then $J$. Returns the sweeps used.
    #[allow(clippy::too_many_arguments)]
    pub fn advect_implicit<X: VpmDistribution<D>>(
        &mut self,
        dist: &mut X,
        u: &GridField<D>,
        tau: f64,
        theta: f64,
        (tol, max_iter, h): (f64, usize, f64),
        q: &[f64],
        q_next: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<usize, (usize, f64)> {
        let m = self.passive.len();
        self.tq.clear();
        for beta in self.passive.iter().map(|&b| b as usize) {
            self.tq.extend_from_slice(&q[beta * D..beta * D + D]);
        }
        self.tv.resize(m * D, 0.0);
        let mut x = std::mem::take(&mut self.tx);
        let mut qbar = std::mem::take(&mut self.tbar);
        x.clear();
        x.extend_from_slice(&self.tq);
        qbar.resize(m * D, 0.0);
        let result =
            self.implicit_sweeps(dist, u, tau, theta, (tol, max_iter, h), &mut x, &mut qbar, q_next, j);
        self.tx = x;
        self.tbar = qbar;
        result
    }

    #[allow(clippy::too_many_arguments)]
    fn implicit_sweeps<X: VpmDistribution<D>>(
        &mut self,
        dist: &mut X,
        u: &GridField<D>,
        tau: f64,
        theta: f64,
        (tol, max_iter, h): (f64, usize, f64),
        x: &mut [f64],
        qbar: &mut [f64],
        q_next: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<usize, (usize, f64)> {
        let dd = D * D;
        let mut sweeps = 0;
        let mut r = f64::INFINITY;
        while sweeps < max_iter {
            for ((b, q0), x1) in qbar.iter_mut().zip(&self.tq).zip(x.iter()) {
                *b = if theta == 1.0 { *x1 } else { (1.0 - theta) * q0 + theta * x1 };
            }
            dist.interpolate(u, qbar, &mut self.tv, None);
            sweeps += 1;
            r = 0.0f64;
            let mut scale = 0.0f64;
            for ((xi, q0), v) in x.iter_mut().zip(&self.tq).zip(&self.tv) {
                let g = q0 + tau * v;
                r = r.max((g - *xi).abs() / h);
                scale = scale.max(g.abs() / h);
                *xi = g;
            }
            if !r.is_finite() {
                return Err((sweeps, r));
            }
            if r <= tol.max(8.0 * f64::EPSILON * scale) {
                break;
            }
        }
        if r > tol.max(8.0 * f64::EPSILON * x.iter().fold(0.0f64, |a, v| a.max(v.abs())) / h) {
            return Err((sweeps, r));
        }
        if let Some(j) = j {
            // A at the converged sample point.
            for ((b, q0), x1) in qbar.iter_mut().zip(&self.tq).zip(x.iter()) {
                *b = if theta == 1.0 { *x1 } else { (1.0 - theta) * q0 + theta * x1 };
            }
            self.ta.resize(self.passive.len() * dd, 0.0);
            dist.interpolate(u, qbar, &mut self.tv, Some(&mut self.ta));
            // Every factor first (over A in `ta`), so that a singular one leaves J untouched.
            for ta in self.ta.chunks_exact_mut(dd) {
                let a = mat::<D>(ta);
                let left = crate::linalg::small::inverse(&(Mat::<D>::identity() - a * (theta * tau)))
                    .ok_or((sweeps, f64::INFINITY))?;
                store_mat(&(left * (Mat::<D>::identity() + a * ((1.0 - theta) * tau))), ta);
            }
            for (i, beta) in self.passive.iter().map(|&b| b as usize).enumerate() {
                let jm = mat::<D>(&self.ta[i * dd..]) * mat::<D>(&j[beta * dd..]);
                store_mat(&jm, &mut j[beta * dd..beta * dd + dd]);
            }
        }
        for (i, beta) in self.passive.iter().map(|&b| b as usize).enumerate() {
            q_next[beta * D..beta * D + D].copy_from_slice(&x[i * D..i * D + D]);
        }
        Ok(sweeps)
    }
}

/// `dst[β] = src[β]` (rows of `D`) for the particles `idx` (ascending), in parallel over
/// disjoint ranges of particles; true when every copied row is zero (all of them are
/// copied whatever the answer).
fn copy_rows_while_zero<const D: usize>(idx: &[u32], src: &[f64], dst: &mut [f64]) -> bool {
    dst.par_chunks_mut(D * PAR)
        .enumerate()
        .map(|(c, out)| {
            let (lo, hi) = (c * PAR, c * PAR + out.len() / D);
            let (from, to) = (range_start(idx, lo), range_start(idx, hi));
            let mut zero = true;
            for beta in idx[from..to].iter().map(|&b| b as usize) {
                let (l, row) = (beta - lo, &src[beta * D..beta * D + D]);
                zero &= row.iter().all(|&x| x == 0.0);
                out[l * D..l * D + D].copy_from_slice(row);
            }
            zero
        })
        .reduce(|| true, |a, b| a && b)
}

/// $Q'_\beta = Q_\beta + \tau v_i$ for the tracers `idx` (ascending, `v` in their order), in
/// parallel over disjoint ranges of particles.
fn move_tracers<const D: usize>(idx: &[u32], v: &[f64], tau: f64, q: &[f64], q_next: &mut [f64]) {
    q_next.par_chunks_mut(D * PAR).enumerate().for_each(|qc| {
        let (c, qn) = qc;
        let (lo, hi) = (c * PAR, c * PAR + qn.len() / D);
        let (from, to) = (range_start(idx, lo), range_start(idx, hi));
        for (k, beta) in idx[from..to].iter().map(|&b| b as usize).enumerate() {
            let (i, l) = (from + k, beta - lo);
            for a in 0..D {
                qn[l * D + a] = q[beta * D + a] + tau * v[i * D + a];
            }
        }
    });
}

/// The first position in `idx` (ascending) whose particle is not below `lo`.
pub(crate) fn range_start(idx: &[u32], lo: usize) -> usize {
    idx.partition_point(|&b| (b as usize) < lo)
}

/// An error of the compact solve over the particles `active`, with the particle indices
/// of the full state.
pub(crate) fn original_indices(active: &[u32], e: SolveError) -> SolveError {
    match e {
        SolveError::Map { solver, iterations, error: MapError::SingularLocal { particle } } => {
            SolveError::Map {
                solver,
                iterations,
                error: MapError::SingularLocal { particle: active[particle] as usize },
            }
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::TracerSplit;

    #[test]
    fn a_kept_split_is_rebuilt_when_the_momenta_change_pattern() {
        let mut split = TracerSplit::<2>::default();
        let p1 = [1.0, 0.0, 0.0, 0.0, 0.0, -2.0];
        assert!(split.select(&p1, &mut [0.0; 6]));
        assert_eq!((split.active.clone(), split.passive.clone()), (vec![0, 2], vec![1]));
        // Same pattern, other values: the split holds.
        assert!(split.select(&[3.0, 0.0, 0.0, 0.0, 5.0, 0.0], &mut [0.0; 6]));
        assert_eq!((split.active.clone(), split.passive.clone()), (vec![0, 2], vec![1]));
        // A tracer gains momentum and a carrier loses it: rebuilt.
        assert!(split.select(&[0.0, 0.0, 0.0, 1e-300, 5.0, 0.0], &mut [0.0; 6]));
        assert_eq!((split.active.clone(), split.passive.clone()), (vec![1, 2], vec![0]));
        // Every particle active: no split; then a different count.
        assert!(!split.select(&[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], &mut [0.0; 6]));
        assert!(split.select(&[0.0, 0.0, 1.0, 0.0], &mut [0.0; 4]));
        assert_eq!((split.active.clone(), split.passive.clone()), (vec![1], vec![0]));
    }
}
