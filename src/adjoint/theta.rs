//! The generic stage of a Lagrangian with density (`src/stage/generic.rs` with the θ map
//! [`crate::phi::ThetaPhi`]), linearised at its solution, and its exact transpose.
//!
//! With masses the integrator runs every stage as the generic discrete-action stage. For
//! the difference quotient sampled at $\bar Q = (1-\theta)Q + \theta Y$ (θ = 0 `Left`, 1
//! `Right`, ½ `Midpoint`; $\Phi_0 = -I/\tau$, $\Phi_1 = I/\tau$, $C_0 = (1-\theta)I$,
//! $C_1 = \theta I$ in [`crate::phi`]), with $h_0 = (1-\theta)\tau$, $h_1 = \theta\tau$ and the
//! core fields $v, A, F$ of [`super::core`] at $(X, c) = (\bar Q, \Pi)$ with the masses $m$,
//! the stage is $F(x; z) = 0$, $z_{out} = H(x; z)$ with unknown $x = (Y, \Pi)$:
//! $$F = \big(Y - Q - \tau v,\ \ \Pi(I + h_0A) - P - h_0F\big),\qquad
//! H = \big(Y,\ \ \Pi + h_1(F - \Pi A)\big).$$
//! (The generic stage's $\Pi = (P + \tau F C_0)M^{-1}$, $M = \tau(AC_0 - \Phi_0)$, and
//! $P' = \tau(\Pi\Phi_1 + (F - \Pi A)C_1)$ read so.) The unknowns are read back from the
//! stage's ends: $Y = Q'$, and eliminating $F - \Pi A$ between the two momentum equations,
//! $\Pi = (1-\theta)P' + \theta P$. Linearised, with $\delta X = (1-\theta)\delta Q + \theta\,\delta Y$:
//! $$\delta F = \big(\delta Y - \delta Q - \tau\,\delta v,\ \ \delta\Pi(I + h_0A) + h_0\Pi\,\delta A - \delta P - h_0\,\delta F\big),$$
//! $$\delta H = \big(\delta Y,\ \ \delta\Pi + h_1(\delta F - \delta\Pi A - \Pi\,\delta A)\big),$$
//! and for multipliers $\lambda = (\lambda_1, \lambda_2)$ and output cotangents $(\bar Q', \bar P')$
//! the transpose feeds the core the cotangents
//! $$\bar v = -\tau\lambda_1,\quad \bar A = h_0\,\Pi\otimes\lambda_2 - h_1\,\Pi\otimes\bar P',\quad
//! \bar F = -h_0\lambda_2 + h_1\bar P',$$
//! and collects $\bar Y = \lambda_1 + \bar Q' + \theta\bar X$,
//! $\bar\Pi = \lambda_2 + h_0A\lambda_2 + \bar P' - h_1A\bar P' + \bar c$,
//! $\bar Q = -\lambda_1 + (1-\theta)\bar X$, $\bar P = -\lambda_2$.

use super::core::Core;
use super::stage::{add_al, add_outer, add_pa};
use super::AdjointError;
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::phi::{DiscretePhi, ThetaPhi};

/// The θ stage's parameters and scratch.
#[derive(Debug, Default)]
pub(crate) struct ThetaLin {
    theta: f64,
    tau: f64,
    dxs: Vec<f64>,
    dv: Vec<f64>,
    da: Vec<f64>,
    vbar: Vec<f64>,
    abar: Vec<f64>,
    fbar: Vec<f64>,
    xs: Vec<f64>,
}

impl ThetaLin {
    /// Set θ and τ; return the sample point $(X, \Pi)$ of the stage from `(q0, p0)` to `(q1, p1)`.
    pub fn setup<const D: usize>(
        &mut self,
        (theta, tau): (f64, f64),
        (q0, p0): (&[f64], &[f64]),
        (q1, p1): (&[f64], &[f64]),
    ) -> (Vec<f64>, Vec<f64>) {
        self.theta = theta;
        self.tau = tau;
        let n = q0.len();
        for v in [&mut self.dxs, &mut self.dv, &mut self.vbar, &mut self.fbar, &mut self.xs] {
            v.resize(n, 0.0);
        }
        self.da.resize(n * D, 0.0);
        self.abar.resize(n * D, 0.0);
        let mut x = vec![0.0; n];
        let phi = ThetaPhi { theta };
        for ((xb, a), b) in x.chunks_exact_mut(D).zip(q0.chunks_exact(D)).zip(q1.chunks_exact(D)) {
            phi.sample(a, b, xb);
        }
        let pi = if theta == 0.0 {
            p1.to_vec()
        } else if theta == 1.0 {
            p0.to_vec()
        } else {
            p0.iter().zip(p1).map(|(a, b)| theta * a + (1.0 - theta) * b).collect()
        };
        (x, pi)
    }

    /// `(df, dzo) = (F_x dx + F_z dz, H_x dx + H_z dz)`.
    pub fn apply<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        core: &mut Core<D>,
        lag: &mut L,
        dist: &mut X,
        (dx, dz): (&[f64], &[f64]),
        (df, dzo): (&mut [f64], &mut [f64]),
    ) -> Result<(), AdjointError> {
        let n = dz.len() / 2;
        let (theta, tau) = (self.theta, self.tau);
        let (h0, h1) = ((1.0 - theta) * tau, theta * tau);
        let (dq, dp) = dz.split_at(n);
        let (dy, dpi) = dx.split_at(n);
        for k in 0..n {
            self.dxs[k] = (1.0 - theta) * dq[k] + theta * dy[k];
        }
        core.tangent(lag, dist, &self.dxs, dpi, &mut self.dv, &mut self.da)?;
        let (r1, r2) = df.split_at_mut(n);
        let (dqo, dpo) = dzo.split_at_mut(n);
        for k in 0..n {
            r1[k] = dy[k] - dq[k] - tau * self.dv[k];
            r2[k] = dpi[k] - dp[k] - h0 * core.df[k];
            dqo[k] = dy[k];
            dpo[k] = dpi[k] + h1 * core.df[k];
        }
        let (a, pi) = (&core.a, &core.c);
        for beta in 0..n / D {
            add_pa::<D>(dpi, a, h0, beta, r2);
            add_pa::<D>(pi, &self.da, h0, beta, r2);
            add_pa::<D>(dpi, a, -h1, beta, dpo);
            add_pa::<D>(pi, &self.da, -h1, beta, dpo);
        }
        Ok(())
    }

    /// `(xbar, zbar) = (F_xᵀ λ + H_xᵀ zo, F_zᵀ λ + H_zᵀ zo)`: the transpose of [`Self::apply`].
    pub fn apply_t<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        core: &mut Core<D>,
        lag: &mut L,
        dist: &mut X,
        (lam, zo): (&[f64], &[f64]),
        (xbar, zbar): (&mut [f64], &mut [f64]),
    ) -> Result<(), AdjointError> {
        let n = zo.len() / 2;
        let (theta, tau) = (self.theta, self.tau);
        let (h0, h1) = ((1.0 - theta) * tau, theta * tau);
        let (l1, l2) = lam.split_at(n);
        let (qo, po) = zo.split_at(n);
        let (yb, pib) = xbar.split_at_mut(n);
        let (qb, pb) = zbar.split_at_mut(n);
        self.abar.iter_mut().for_each(|v| *v = 0.0);
        self.xs.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            self.vbar[k] = -tau * l1[k];
            self.fbar[k] = -h0 * l2[k] + h1 * po[k];
            yb[k] = l1[k] + qo[k];
            pib[k] = l2[k] + po[k];
            qb[k] = -l1[k];
            pb[k] = -l2[k];
        }
        let (a, pi) = (&core.a, &core.c);
        for beta in 0..n / D {
            add_al::<D>(a, l2, h0, beta, pib);
            add_al::<D>(a, po, -h1, beta, pib);
            add_outer::<D>(pi, l2, h0, beta, &mut self.abar);
            add_outer::<D>(pi, po, -h1, beta, &mut self.abar);
        }
        core.transpose(lag, dist, (&self.vbar, &self.abar, &self.fbar), &mut self.xs, pib)?;
        for k in 0..n {
            yb[k] += theta * self.xs[k];
            qb[k] += (1.0 - theta) * self.xs[k];
        }
        Ok(())
    }
}
