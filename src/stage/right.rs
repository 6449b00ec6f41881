//! `Right` stage (symplectic Euler B): implicit in $Q$.
//!
//! Fixed-point map on $x = Q'$: $G(x) = Q + \tau [u]^P(x)$ with $u = u(x, P)$. Each map
//! relocates the particles. Derivative:
//! $G'(x)\,\delta q = \tau\,(A\,\delta q + [\delta u]^P)$,
//! $\delta u = (\partial^2 L)^{-1} \sum_\beta P_\beta (\nabla\psi_k \cdot \delta q_\beta)$.

use super::{check_finite, StageBuffers, StageProblem};
use crate::distribution::VpmDistribution;
use crate::grid::Grid;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::small::{mat, row_times, store_vector, vector, Mat};
use crate::solver::{FixedPointProblem, MapError};

/// The Euler-B stage problem.
pub(crate) struct RightStage<'a, const D: usize, L, X> {
    pub lag: &'a mut L,
    pub dist: &'a mut X,
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    pub tau: f64,
    pub buf: &'a mut StageBuffers<D>,
}

/// Residual weights for positions: one over the smallest grid spacing.
pub(crate) fn position_weight<const D: usize>(grid: &Grid<D>) -> f64 {
    1.0 / grid.min_spacing()
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> StageProblem
    for RightStage<'a, D, L, X>
{
    /// Set the weights; the guess is $Q' = Q$.
    fn prepare(&mut self, guess: &mut [f64]) {
        self.buf.resize(self.q0.len() / D);
        let w = position_weight(self.dist.grid());
        self.buf.weights.clear();
        self.buf.weights.resize(self.q0.len(), w);
        guess.copy_from_slice(self.q0);
    }

    /// Form $Q' = G(x)$, $P' = P (I - \tau A)$, $J' = (I - \tau A)^{-1} J$ from the last map.
    fn finish(
        &mut self,
        gx: &[f64],
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<(), MapError> {
        let dd = D * D;
        let tau = self.tau;
        q.copy_from_slice(gx);
        for (beta, pb) in p.chunks_exact_mut(D).enumerate() {
            let a = mat::<D>(&self.buf.da[beta * dd..]);
            let m = Mat::<D>::identity() - a * tau;
            store_vector(&row_times(&vector::<D>(&self.p0[beta * D..]), &m), pb);
        }
        if let Some(j) = j {
            // Invert first so a singular matrix leaves J untouched.
            let buf = &mut *self.buf;
            let a_all = std::mem::take(&mut buf.da);
            let res = buf.store_a_and_inverse(&a_all, -tau);
            buf.da = a_all;
            res?;
            let buf = &*self.buf;
            super::left_multiply_j::<D>(j, |beta| buf.local_inverse(beta));
        }
        Ok(())
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> FixedPointProblem
    for RightStage<'a, D, L, X>
{
    fn dim(&self) -> usize {
        self.q0.len()
    }

    fn weights(&self) -> &[f64] {
        &self.buf.weights
    }

    fn map(&mut self, x: &[f64], gx: &mut [f64], _chained: bool) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        self.dist.locate(x);
        self.dist.spread(self.p0, &mut buf.b);
        self.lag.velocity(&buf.b, &[], &mut buf.u)?;
        // The velocity gradient of this map lives in `da` (read by `finish` and the derivative).
        self.dist.gather(&buf.u, Some(&mut buf.v), Some(&mut buf.da));
        for ((g, q), v) in gx.iter_mut().zip(self.q0).zip(&buf.v) {
            *g = q + self.tau * v;
        }
        check_finite(gx)
    }

    fn map_derivative(&mut self, dq: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        self.dist.spread_position_derivative(self.p0, dq, &mut buf.db);
        self.lag.velocity_derivative(&buf.u, &[], &buf.db, &[], &mut buf.du)?;
        self.dist.gather(&buf.du, Some(&mut buf.dv), None);
        let dd = D * D;
        for (beta, ob) in out.chunks_exact_mut(D).enumerate() {
            let a = mat::<D>(&buf.da[beta * dd..]);
            let adq = a * vector::<D>(&dq[beta * D..]);
            for i in 0..D {
                ob[i] = self.tau * (adq[i] + buf.dv[beta * D + i]);
            }
        }
        Ok(())
    }
}
