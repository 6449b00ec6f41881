//! `Midpoint` stage (implicit midpoint): implicit in $Q$ and $P$.
//!
//! Unknowns $x = (\bar Q, \bar P)$ with map
//! $G(x) = \big(Q + \tfrac12\tau [u]^P(\bar Q),\; P (I + \tfrac12\tau A(\bar Q))^{-1}\big)$,
//! $u = u(\bar Q, \bar P)$; then $Q' = 2\bar Q - Q$, $P' = P(I + \tfrac12\tau A)^{-1}(I - \tfrac12\tau A)$.
//! The derivative needs the second derivatives of the basis (the change of $A$ with $\bar Q$).

use super::{check_finite, StageBuffers, StageProblem};
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::small::{inverse, mat, row_times, store_mat, store_vector, vector, Mat};
use crate::solver::{FixedPointProblem, MapError};

/// The implicit-midpoint stage problem.
pub(crate) struct MidpointStage<'a, const D: usize, L, X> {
    pub lag: &'a mut L,
    pub dist: &'a mut X,
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    pub tau: f64,
    pub buf: &'a mut StageBuffers<D>,
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> StageProblem
    for MidpointStage<'a, D, L, X>
{
    /// Set weights; the guess is $(\bar Q, \bar P) = (Q, P)$.
    fn prepare(&mut self, guess: &mut [f64]) {
        let n = self.q0.len();
        self.buf.resize(n / D);
        super::position_momentum_weights(&mut self.buf.weights, self.dist.grid(), self.p0);
        guess[..n].copy_from_slice(self.q0);
        guess[n..].copy_from_slice(self.p0);
    }

    /// Form $Q' = Q + \tau v$, $P'$ and $J' = (I - \tfrac12\tau A)^{-1}(I + \tfrac12\tau A)J$.
    fn finish(
        &mut self,
        gx: &[f64],
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<(), MapError> {
        let n = self.q0.len();
        let half = 0.5 * self.tau;
        let buf = &mut *self.buf;
        // Form the J factor (into the local-inverse slot, no longer needed) before touching
        // the state, so a singular factor leaves it unchanged.
        if j.is_some() {
            let dd = D * D;
            for (beta, eb) in buf.extra.chunks_exact_mut(2 * dd).enumerate() {
                let a = mat::<D>(&eb[..dd]);
                let minus = inverse(&(Mat::<D>::identity() - a * half))
                    .ok_or(MapError::SingularLocal { particle: beta })?;
                store_mat(&(minus * (Mat::<D>::identity() + a * half)), &mut eb[dd..]);
            }
        }
        for ((qi, q0), vi) in q.iter_mut().zip(self.q0).zip(&buf.v) {
            *qi = q0 + self.tau * vi;
        }
        for (beta, pb) in p.chunks_exact_mut(D).enumerate() {
            let a = buf.a(beta);
            let pbar = vector::<D>(&gx[n + beta * D..]);
            store_vector(&row_times(&pbar, &(Mat::<D>::identity() - a * half)), pb);
        }
        if let Some(j) = j {
            let buf = &*self.buf;
            super::left_multiply_j::<D>(j, |beta| buf.local_inverse(beta));
        }
        Ok(())
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> FixedPointProblem
    for MidpointStage<'a, D, L, X>
{
    fn dim(&self) -> usize {
        2 * self.q0.len()
    }

    fn weights(&self) -> &[f64] {
        &self.buf.weights
    }

    fn map(&mut self, x: &[f64], gx: &mut [f64], _chained: bool) -> Result<(), MapError> {
        let n = self.q0.len();
        let half = 0.5 * self.tau;
        let buf = &mut *self.buf;
        let (xq, xp) = x.split_at(n);
        self.dist.locate(xq);
        buf.pbar.copy_from_slice(xp);
        self.dist.spread(xp, &mut buf.b);
        self.lag.velocity(&buf.b, &[], &mut buf.u)?;
        self.dist.gather(&buf.u, Some(&mut buf.v), Some(&mut buf.da));
        let (gq, gp) = gx.split_at_mut(n);
        for ((g, q), v) in gq.iter_mut().zip(self.q0).zip(&buf.v) {
            *g = q + half * v;
        }
        let dd = D * D;
        for (beta, (gb, eb)) in gp.chunks_exact_mut(D).zip(buf.extra.chunks_exact_mut(2 * dd)).enumerate() {
            let a = mat::<D>(&buf.da[beta * dd..]);
            let inv = inverse(&(Mat::<D>::identity() + a * half))
                .ok_or(MapError::SingularLocal { particle: beta })?;
            store_vector(&row_times(&vector::<D>(&self.p0[beta * D..]), &inv), gb);
            eb[..dd].copy_from_slice(&buf.da[beta * dd..beta * dd + dd]);
            store_mat(&inv, &mut eb[dd..]);
        }
        check_finite(gx)
    }

    fn map_derivative(&mut self, d: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let n = self.q0.len();
        let half = 0.5 * self.tau;
        let buf = &mut *self.buf;
        let (dq, dp) = d.split_at(n);
        self.dist.spread(dp, &mut buf.db);
        self.dist.spread_position_derivative(&buf.pbar, dq, &mut buf.db2);
        for (a, b) in buf.db.as_mut_slice().iter_mut().zip(buf.db2.as_slice()) {
            *a += b;
        }
        self.lag.velocity_derivative(&buf.u, &[], &buf.db, &[], &mut buf.du)?;
        self.dist.gather(&buf.du, Some(&mut buf.dv), Some(&mut buf.da));
        self.dist.gradient_position_derivative(&buf.u, dq, &mut buf.da2);
        let dd = D * D;
        let (oq, op) = out.split_at_mut(n);
        for beta in 0..n / D {
            let a = buf.a(beta);
            let inv = buf.local_inverse(beta);
            let dqb = vector::<D>(&dq[beta * D..]);
            let adq = a * dqb;
            for i in 0..D {
                oq[beta * D + i] = half * (adq[i] + buf.dv[beta * D + i]);
            }
            let da = mat::<D>(&buf.da[beta * dd..]) + mat::<D>(&buf.da2[beta * dd..]);
            let g = row_times(&vector::<D>(&self.p0[beta * D..]), &inv);
            store_vector(&(-row_times(&row_times(&g, &da), &inv) * half), &mut op[beta * D..]);
        }
        Ok(())
    }
}
