//! The per-particle passes of the generic stage ([`super::generic`]), parallel over the
//! particles: the φ map's sample points and Jacobians, and the update of one map,
//! $$\Pi = (P^n + \tau F C_0)\,M^{-1},\quad M = \tau(A C_0 - \Phi_0),\quad F = m\,\nabla[s]^P,\qquad
//! Q^{n+1} = \phi^{-1}(Q^n, v).$$
//! Each particle's arithmetic is that of the serial loops it replaced, in the same order, so
//! the results do not depend on the thread count; generic over the φ map so that a
//! [`crate::phi::ThetaPhi`] is called directly, and its Jacobians (the same for every
//! particle) are stored once ([`Jacobian`] with stride 0).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::linalg::small::{inverse, mat, row_times, store_vector, vector, Mat, Vector};
use crate::phi::DiscretePhi;
use crate::solver::MapError;

/// Particles per rayon task.
const TASK: usize = 1024;

/// A per-particle `D × D` Jacobian: particle β's at `data[β·stride..]` (stride 0: one for all).
#[derive(Clone, Copy)]
pub(super) struct Jacobian<'a, const D: usize> {
    pub data: &'a [f64],
    pub stride: usize,
}

impl<const D: usize> Jacobian<'_, D> {
    #[inline(always)]
    pub fn at(&self, beta: usize) -> Mat<D> {
        mat::<D>(&self.data[beta * self.stride..])
    }
}

/// $\bar Q(Q^n, Q^{n+1})$ per particle into `qbar`.
pub(super) fn sample<const D: usize, P: DiscretePhi + ?Sized>(
    phi: &P,
    q0: &[f64],
    q1: &[f64],
    qbar: &mut [f64],
) {
    qbar.par_chunks_mut(D * TASK).enumerate().for_each(|(t, qc)| {
        for (i, qb) in qc.chunks_exact_mut(D).enumerate() {
            let r = (t * TASK + i) * D..(t * TASK + i + 1) * D;
            phi.sample(&q0[r.clone()], &q1[r], qb);
        }
    });
}

/// $C_0$, $C_1$, $\Phi_0$, $\Phi_1$ of the particles of `q0`, `q1` (`jac`, in that order,
/// `D²` per particle each).
pub(super) fn jacobians<const D: usize, P: DiscretePhi + ?Sized>(
    phi: &P,
    q0: &[f64],
    q1: &[f64],
    tau: f64,
    jac: [&mut [f64]; 4],
) {
    let (dd, task) = (D * D, TASK);
    let [c0, c1, d0, d1] = jac;
    let chunks = c0.par_chunks_mut(dd * task).zip(c1.par_chunks_mut(dd * task));
    let chunks = chunks.zip(d0.par_chunks_mut(dd * task).zip(d1.par_chunks_mut(dd * task)));
    chunks.enumerate().for_each(|(t, ((c0, c1), (d0, d1)))| {
        for i in 0..c0.len() / dd {
            let (r, rr) = ((t * task + i) * D..(t * task + i + 1) * D, i * dd..(i + 1) * dd);
            let (a, b) = (&q0[r.clone()], &q1[r]);
            phi.sample_jacobians(a, b, &mut c0[rr.clone()], &mut c1[rr.clone()]);
            phi.velocity_jacobians(a, b, tau, &mut d0[rr.clone()], &mut d1[rr]);
        }
    });
}

/// The update of one map and what it reads besides the particle's samples.
pub(super) struct Update<'a, const D: usize> {
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    /// Masses (empty: no force).
    pub m: &'a [f64],
    pub c0: Jacobian<'a, D>,
    pub d0: Jacobian<'a, D>,
    pub tau: f64,
    /// The lowest particle whose $M$ is singular; whether some output is not finite.
    singular: AtomicUsize,
    nonfinite: AtomicBool,
}

impl<'a, const D: usize> Update<'a, D> {
    pub fn new(
        q0: &'a [f64],
        p0: &'a [f64],
        m: &'a [f64],
        c0: Jacobian<'a, D>,
        d0: Jacobian<'a, D>,
        tau: f64,
    ) -> Self {
        Update {
            q0,
            p0,
            m,
            c0,
            d0,
            tau,
            singular: AtomicUsize::new(usize::MAX),
            nonfinite: AtomicBool::new(false),
        }
    }

    /// Particle β's force $F = m\,g$ and, unless $M$ is singular, $M^{-1}$ and $\Pi$, from its
    /// gradients `a` ($A$) and `g` ($\nabla s$).
    #[inline(always)]
    pub fn solve(&self, beta: usize, a: &[f64], g: &[f64]) -> (Vector<D>, Option<(Mat<D>, Vector<D>)>) {
        let (am, c0, d0) = (mat::<D>(a), self.c0.at(beta), self.d0.at(beta));
        let f: Vector<D> = match self.m.get(beta) {
            Some(&mb) => vector::<D>(g) * mb,
            None => Vector::<D>::zeros(),
        };
        let pi = inverse(&((am * c0 - d0) * self.tau)).map(|minv| {
            let rhs = vector::<D>(&self.p0[beta * D..beta * D + D]) + row_times(&f, &c0) * self.tau;
            (minv, row_times(&rhs, &minv))
        });
        (f, pi)
    }

    /// Particle β with velocity `v` and gradients `a`, `g`: $\Pi_\beta$ into `gp` (zero, and the
    /// particle noted, when $M$ is singular) and $Q^{n+1}_\beta$ into `gq`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn apply<P: DiscretePhi + ?Sized>(
        &self,
        phi: &P,
        beta: usize,
        v: &[f64],
        a: &[f64],
        g: &[f64],
        gp: &mut [f64],
        gq: &mut [f64],
    ) {
        match self.solve(beta, a, g).1 {
            Some((_, pi)) => store_vector(&pi, gp),
            None => {
                self.singular.fetch_min(beta, Ordering::Relaxed);
                gp.iter_mut().for_each(|o| *o = 0.0);
            }
        }
        phi.position(&self.q0[beta * D..beta * D + D], v, self.tau, gq);
        if !gp.iter().chain(gq.iter()).all(|x| x.is_finite()) {
            self.nonfinite.store(true, Ordering::Relaxed);
        }
    }

    /// [`apply`](Self::apply) from flat arrays `v` (`n D`), `a` (`n D²`) and `g` (`n D`, or
    /// empty), in parallel.
    pub fn apply_all<P: DiscretePhi + ?Sized>(
        &self,
        phi: &P,
        (v, a, g): (&[f64], &[f64], &[f64]),
        gp: &mut [f64],
        gq: &mut [f64],
    ) {
        let dd = D * D;
        gp.par_chunks_mut(D).zip(gq.par_chunks_mut(D)).enumerate().with_min_len(TASK).for_each(
            |(beta, (pb, qb))| {
                let zero = [0.0; 3];
                let gb = if g.is_empty() { &zero[..D] } else { &g[beta * D..beta * D + D] };
                self.apply(phi, beta, &v[beta * D..beta * D + D], &a[beta * dd..(beta + 1) * dd], gb, pb, qb);
            },
        );
    }

    /// The first singular particle, else a non-finite output, as an error.
    pub fn result(&self) -> Result<(), MapError> {
        match self.singular.load(Ordering::Relaxed) {
            usize::MAX if self.nonfinite.load(Ordering::Relaxed) => Err(MapError::NonFinite),
            usize::MAX => Ok(()),
            particle => Err(MapError::SingularLocal { particle }),
        }
    }
}
