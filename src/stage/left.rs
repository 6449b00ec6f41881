//! `Left` stage (symplectic Euler A, the paper's eqs 12–14): implicit in $P$.
//!
//! Fixed-point map on $x = P'$: $G(x)_\beta = P_\beta (I + \tau A_\beta(x))^{-1}$, with
//! $A(x)$ the velocity gradient at the (fixed) positions of $u = u(Q, x)$. One map is a
//! spread, an inverse Legendre solve and one fused gather–update–spread sweep. Its derivative
//! is $G'(x)\,\delta x = -G(x)_\beta\, \tau\, \delta A_\beta\, (I + \tau A_\beta)^{-1}$ with
//! $\delta A = \nabla[\delta u]$, $\delta u = (\partial^2 L)^{-1} [\delta x]^G$.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::{check_finite, StageBuffers};
use crate::distribution::VpmDistribution;
use crate::lagrangian::GridLagrangian;
use crate::linalg::small::{inverse, mat, row_times, store_mat, store_vector, vector, Mat};
use crate::solver::{FixedPointProblem, MapError};

/// The Euler-A stage problem.
pub(crate) struct LeftStage<'a, const D: usize, L, X> {
    pub lag: &'a mut L,
    pub dist: &'a mut X,
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    pub tau: f64,
    pub buf: &'a mut StageBuffers<D>,
}

impl<'a, const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>> LeftStage<'a, D, L, X> {
    /// Locate the (fixed) positions and set the residual weights; the guess is $P' = P$.
    pub fn prepare(&mut self, guess: &mut [f64]) {
        self.dist.locate(self.q0);
        self.buf.resize(self.p0.len() / D);
        let scale = self.p0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let w = if scale > 0.0 { 1.0 / scale } else { 1.0 };
        self.buf.weights.clear();
        self.buf.weights.resize(self.p0.len(), w);
        guess.copy_from_slice(self.p0);
    }

    /// Form $Q' = Q + \tau [u]^P(Q)$, $P' = G(x)$ and $J' = (I + \tau A) J$ from the last map.
    pub fn finish(&mut self, gx: &[f64], q: &mut [f64], p: &mut [f64], j: Option<&mut [f64]>) {
        let buf = &mut *self.buf;
        self.dist.gather(&buf.u, Some(&mut buf.v), None);
        for ((qi, q0), vi) in q.iter_mut().zip(self.q0).zip(&buf.v) {
            *qi = q0 + self.tau * vi;
        }
        p.copy_from_slice(gx);
        if let Some(j) = j {
            let tau = self.tau;
            let buf = &*self.buf;
            super::left_multiply_j::<D>(j, |beta| Mat::<D>::identity() + buf.a(beta) * tau);
        }
    }
}

impl<'a, const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>> FixedPointProblem
    for LeftStage<'a, D, L, X>
{
    fn dim(&self) -> usize {
        self.p0.len()
    }

    fn weights(&self) -> &[f64] {
        &self.buf.weights
    }

    fn map(&mut self, x: &[f64], gx: &mut [f64], chained: bool) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        if chained && buf.b_next_valid {
            std::mem::swap(&mut buf.b, &mut buf.b_next);
        } else {
            self.dist.spread(x, &mut buf.b);
        }
        buf.b_next_valid = false;
        self.lag.velocity(&buf.b, &mut buf.u)?;
        let tau = self.tau;
        let p0 = self.p0;
        let singular = AtomicUsize::new(usize::MAX);
        self.dist.gradient_map_spread(
            &buf.u,
            |beta, a, out, extra| {
                let am = mat::<D>(a);
                let local = Mat::<D>::identity() + am * tau;
                let inv = match inverse(&local) {
                    Some(inv) => inv,
                    None => {
                        singular.fetch_min(beta, Ordering::Relaxed);
                        Mat::<D>::identity()
                    }
                };
                store_vector(&row_times(&vector::<D>(&p0[beta * D..]), &inv), out);
                extra[..D * D].copy_from_slice(a);
                store_mat(&inv, &mut extra[D * D..]);
            },
            gx,
            &mut buf.extra,
            2 * D * D,
            &mut buf.b_next,
        );
        let s = singular.into_inner();
        if s != usize::MAX {
            return Err(MapError::SingularLocal { particle: s });
        }
        check_finite(gx)?;
        buf.b_next_valid = true;
        Ok(())
    }

    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        self.dist.spread(dx, &mut buf.db);
        self.lag.velocity_derivative(&buf.u, &buf.db, &mut buf.du)?;
        self.dist.gather(&buf.du, None, Some(&mut buf.da));
        buf.b_next_valid = false;
        let dd = D * D;
        for (beta, ob) in out.chunks_exact_mut(D).enumerate() {
            let inv = buf.local_inverse(beta);
            let g = row_times(&vector::<D>(&self.p0[beta * D..]), &inv);
            let da = mat::<D>(&buf.da[beta * dd..]);
            store_vector(&(-row_times(&row_times(&g, &da), &inv) * self.tau), ob);
        }
        Ok(())
    }
}
