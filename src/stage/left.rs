//! `Left` stage (symplectic Euler A, the paper's eqs 12–14): implicit in $P$.
//!
//! Fixed-point map on $x = P'$: $G(x)_\beta = P_\beta (I + \tau A_\beta(x))^{-1}$, with
//! $A(x)$ the velocity gradient at the (fixed) positions of $u = u(Q, x)$. One map is a
//! spread, an inverse Legendre solve and one fused gather–update–spread sweep. Its derivative
//! is $G'(x)\,\delta x = -G(x)_\beta\, \tau\, \delta A_\beta\, (I + \tau A_\beta)^{-1}$ with
//! $\delta A = \nabla[\delta u]$, $\delta u = (\partial^2 L)^{-1} [\delta x]^G$.
//!
//! The map stores per particle only its output and the particle velocity $[u]^P(Q)$ (which
//! `finish` needs for $Q'$): $A$ at the last iterate is recomputed from the cached grid
//! velocity when Newton or the $J$ update needs it (one gather), which keeps the fixed-point
//! sweep to the minimum of memory traffic.
//!
//! With the near field ([`crate::nearfield`]) the positions' pairs are found once in
//! `prepare`; each map adds $\sum_b x_b\otimes\nabla_1\delta K_{ab}$ to $A$ before the
//! update, and the derivative adds the same sums of $\delta x$ (they are linear in $x$ at
//! fixed $Q$). The velocity's sum $\sum_b\delta K_{ab}x_b$ is needed only for $Q'$: `finish`
//! takes it once, at the last map's iterate (kept in `near_x`), not in every map. In the near field's grid
//! form the solve is its modified circulant ($H^{-1} - C_S$) instead of the Lagrangian's.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::{check_finite, StageBuffers, StageProblem};
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::small::{mat, row_solve_shifted, row_times, store_vector, vector, Mat};
use crate::nearfield::NearField;
use crate::solver::{FixedPointProblem, MapError};

/// The Euler-A stage problem.
pub(crate) struct LeftStage<'a, const D: usize, L, X> {
    pub lag: &'a mut L,
    pub dist: &'a mut X,
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    pub tau: f64,
    pub buf: &'a mut StageBuffers<D>,
    pub near: Option<&'a mut NearField<D>>,
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> StageProblem
    for LeftStage<'a, D, L, X>
{
    /// Locate the (fixed) positions and set the residual weights; the guess is $P' = P$.
    fn prepare(&mut self, guess: &mut [f64]) {
        self.dist.locate(self.q0);
        self.buf.resize(self.p0.len() / D);
        self.buf.weights.clear();
        self.buf.weights.resize(self.p0.len(), super::momentum_weight(self.p0));
        guess.copy_from_slice(self.p0);
        let n = self.p0.len() / D;
        match self.near.as_deref_mut() {
            Some(near) => {
                near.prepare(self.q0);
                self.buf.near_v.resize(n * D, 0.0);
                self.buf.near_a.resize(n * D * D, 0.0);
            }
            None => {
                self.buf.near_v.clear();
                self.buf.near_a.clear();
            }
        }
    }

    /// Form $Q' = Q + \tau [u]^P(Q)$, $P' = G(x)$ and $J' = (I + \tau A) J$ from the last map.
    fn finish(
        &mut self,
        gx: &[f64],
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        let tau = self.tau;
        // The last map left $[u]^P(Q)$ (without the near field's part) in `buf.v`; J also
        // needs A.
        if let Some(j) = j {
            self.dist.gather(&buf.u, None, Some(&mut buf.da));
            add_into(&mut buf.da, &buf.near_a);
            let da = &buf.da;
            super::left_multiply_j::<D>(j, |beta| Mat::<D>::identity() + mat::<D>(&da[beta * D * D..]) * tau);
        }
        if let Some(near) = self.near.as_deref() {
            buf.near_v.iter_mut().for_each(|x| *x = 0.0);
            near.add(&buf.near_x, Some(&mut buf.near_v), None);
            add_into(&mut buf.v, &buf.near_v);
        }
        for ((qi, q0), vi) in q.iter_mut().zip(self.q0).zip(&buf.v) {
            *qi = q0 + tau * vi;
        }
        p.copy_from_slice(gx);
        Ok(())
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> FixedPointProblem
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
        // The grid form of the near field solves with its own symbol (1/σ − Ĉ_S).
        if !self.near.as_deref().is_some_and(|near| near.grid_velocity(&buf.b, &mut buf.u)) {
            self.lag.velocity(&buf.b, &[], &mut buf.u)?;
        }
        if let Some(near) = self.near.as_deref() {
            buf.near_a.iter_mut().for_each(|x| *x = 0.0);
            near.add(x, None, Some(&mut buf.near_a));
            buf.near_x.clear();
            buf.near_x.extend_from_slice(x);
        }
        let tau = self.tau;
        let p0 = self.p0;
        let singular = AtomicUsize::new(usize::MAX);
        let near_a = &buf.near_a;
        self.dist.gradient_map_spread(
            &buf.u,
            |beta, v, a, out, vb| {
                vb.copy_from_slice(v);
                let mut total = [0.0; 9];
                let a = if near_a.is_empty() {
                    a
                } else {
                    for ((t, x), w) in total.iter_mut().zip(a).zip(&near_a[beta * D * D..(beta + 1) * D * D])
                    {
                        *t = x + w;
                    }
                    &total[..D * D]
                };
                if !row_solve_shifted::<D>(&p0[beta * D..beta * D + D], a, tau, out) {
                    singular.fetch_min(beta, Ordering::Relaxed);
                    out.iter_mut().for_each(|o| *o = 0.0);
                }
            },
            gx,
            &mut buf.v,
            D,
            &mut buf.b_next,
        );
        let s = singular.into_inner();
        if s != usize::MAX {
            return Err(MapError::SingularLocal { particle: s });
        }
        check_finite(gx)?;
        buf.b_next_valid = true;
        buf.a_valid = false;
        Ok(())
    }

    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let buf = &mut *self.buf;
        if !buf.a_valid {
            // A at the last iterate, and the local inverses, for this and later products.
            self.dist.gather(&buf.u, None, Some(&mut buf.da));
            add_into(&mut buf.da, &buf.near_a);
            let a_all = std::mem::take(&mut buf.da);
            let res = buf.store_a_and_inverse(&a_all, self.tau);
            buf.da = a_all;
            res?;
            buf.a_valid = true;
        }
        self.dist.spread(dx, &mut buf.db);
        if !self.near.as_deref().is_some_and(|near| near.grid_velocity(&buf.db, &mut buf.du)) {
            self.lag.velocity_derivative(&buf.u, &[], &buf.db, &[], &mut buf.du)?;
        }
        self.dist.gather(&buf.du, None, Some(&mut buf.da));
        if let Some(near) = self.near.as_deref() {
            near.add(dx, None, Some(&mut buf.da));
        }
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

/// `x += y` elementwise (nothing when `y` is empty).
fn add_into(x: &mut [f64], y: &[f64]) {
    for (a, b) in x.iter_mut().zip(y) {
        *a += b;
    }
}
