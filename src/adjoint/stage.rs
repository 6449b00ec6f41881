//! One stage as an implicit map $z_{out} = H(x; z_{in})$, $F(x; z_{in}) = 0$, linearised at
//! its solution, with the tangent and adjoint solves.
//!
//! With $z = (Q, P)$, step $\tau$, $h = \tau/2$ and the core fields $v, A$ of
//! [`super::core`] at the sample point $(X, c)$:
//!
//! | stage | unknown $x$ | $(X, c)$ | residual $F$ | output |
//! |---|---|---|---|---|
//! | `Left` | $\Pi = P'$ | $(Q, \Pi)$ | $\Pi(I + \tau A) - P$ | $Q' = Q + \tau v$, $P' = \Pi$ |
//! | `Right` | $Y = Q'$ | $(Y, P)$ | $Y - Q - \tau v$ | $Q' = Y$, $P' = P(I - \tau A)$ |
//! | `Midpoint` | $(Y, \Pi) = (\bar Q, \bar P)$ | $(Y, \Pi)$ | $(Y - Q - h v,\ \Pi(I + hA) - P)$ | $Q' = 2Y - Q$, $P' = 2\Pi - P$ |
//!
//! The unknown is read back from the stage's input and output ($\Pi = P'$, $Y = Q'$,
//! $(\bar Q, \bar P) = \tfrac12(z_{in} + z_{out})$). [`StageLin::apply`] is the joint
//! linear map $(\delta x, \delta z) \mapsto (F_x\delta x + F_z\delta z,\ H_x\delta x + H_z\delta z)$
//! and [`StageLin::apply_t`] its exact transpose. Tangent: solve $F_x\delta x = -F_z\delta z$,
//! then $\delta z_{out} = H_x\delta x + H_z\delta z$. Adjoint: solve
//! $F_x^\top\lambda = -H_x^\top\bar z_{out}$, then $\bar z_{in} = H_z^\top\bar z_{out} + F_z^\top\lambda$.
//! Both solves run GMRES ([`crate::linalg::gmres`]) on the matrix-free products.
//!
//! A Lagrangian with density runs every stage as the generic stage: [`Kind::Theta`], with
//! unknown $(Q', \Pi)$ and the masses' density and force (equations in `theta.rs`).

use super::core::Core;
use super::theta::ThetaLin;
use super::{AdjointError, AdjointParams};
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::gmres::{gmres, GmresParams, GmresWorkspace};

/// Which stage equations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Kind {
    Left,
    Right,
    Midpoint,
    /// The generic stage with density, sampled at θ (0 `Left`, 1 `Right`, ½ `Midpoint`).
    Theta(f64),
}

/// A stage linearised at its solution.
#[derive(Debug)]
pub(crate) struct StageLin<const D: usize> {
    kind: Kind,
    tau: f64,
    /// Input momenta $P$.
    p: Vec<f64>,
    /// Masses (empty: none).
    m: Vec<f64>,
    core: Core<D>,
    theta: ThetaLin,
    dv: Vec<f64>,
    da: Vec<f64>,
    abar: Vec<f64>,
    vbar: Vec<f64>,
    zero_x: Vec<f64>,
    zero_z: Vec<f64>,
    sink_x: Vec<f64>,
    sink_z: Vec<f64>,
    rhs: Vec<f64>,
    ones: Vec<f64>,
    ws: GmresWorkspace,
}

/// `out_β += s · p_β A_β` (row vector times matrix).
pub(super) fn add_pa<const D: usize>(p: &[f64], a: &[f64], s: f64, beta: usize, out: &mut [f64]) {
    for j in 0..D {
        let mut acc = 0.0;
        for i in 0..D {
            acc += p[beta * D + i] * a[beta * D * D + i * D + j];
        }
        out[beta * D + j] += s * acc;
    }
}

/// `out_β += s · A_β λ_β` (matrix times column).
pub(super) fn add_al<const D: usize>(a: &[f64], lam: &[f64], s: f64, beta: usize, out: &mut [f64]) {
    for i in 0..D {
        let mut acc = 0.0;
        for j in 0..D {
            acc += a[beta * D * D + i * D + j] * lam[beta * D + j];
        }
        out[beta * D + i] += s * acc;
    }
}

/// `abar_β += s · p_β ⊗ λ_β`.
pub(super) fn add_outer<const D: usize>(p: &[f64], lam: &[f64], s: f64, beta: usize, abar: &mut [f64]) {
    for i in 0..D {
        for j in 0..D {
            abar[beta * D * D + i * D + j] += s * p[beta * D + i] * lam[beta * D + j];
        }
    }
}

impl<const D: usize> StageLin<D> {
    pub fn new(nodes: usize) -> Self {
        Self {
            kind: Kind::Left,
            tau: 0.0,
            p: Vec::new(),
            m: Vec::new(),
            core: Core::new(nodes),
            theta: ThetaLin::default(),
            dv: Vec::new(),
            da: Vec::new(),
            abar: Vec::new(),
            vbar: Vec::new(),
            zero_x: Vec::new(),
            zero_z: Vec::new(),
            sink_x: Vec::new(),
            sink_z: Vec::new(),
            rhs: Vec::new(),
            ones: Vec::new(),
            ws: GmresWorkspace::default(),
        }
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        match self.kind {
            Kind::Midpoint | Kind::Theta(_) => 2 * self.p.len(),
            _ => self.p.len(),
        }
    }

    /// The particles' masses for [`Kind::Theta`] stages.
    pub fn set_masses(&mut self, m: &[f64]) {
        self.m.clear();
        self.m.extend_from_slice(m);
    }

    /// Linearise stage `kind` of step `tau` from input `(q0, p0)` to output `(q1, p1)`.
    #[allow(clippy::too_many_arguments)]
    pub fn setup<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        kind: Kind,
        tau: f64,
        (q0, p0): (&[f64], &[f64]),
        (q1, p1): (&[f64], &[f64]),
    ) -> Result<(), AdjointError> {
        let n = q0.len();
        self.kind = kind;
        self.tau = tau;
        self.p.clear();
        self.p.extend_from_slice(p0);
        match kind {
            Kind::Left => self.core.setup(lag, dist, (q0, p1), &[])?,
            Kind::Right => self.core.setup(lag, dist, (q1, p0), &[])?,
            Kind::Midpoint => {
                let y: Vec<f64> = q0.iter().zip(q1).map(|(a, b)| 0.5 * (a + b)).collect();
                let pi: Vec<f64> = p0.iter().zip(p1).map(|(a, b)| 0.5 * (a + b)).collect();
                self.core.setup(lag, dist, (&y, &pi), &[])?;
            }
            Kind::Theta(theta) => {
                let (x, pi) = self.theta.setup::<D>((theta, tau), (q0, p0), (q1, p1));
                self.core.setup(lag, dist, (&x, &pi), &self.m)?;
            }
        }
        let m = self.dim();
        self.dv.resize(n, 0.0);
        self.da.resize(n * D, 0.0);
        self.abar.resize(n * D, 0.0);
        self.vbar.resize(n, 0.0);
        self.zero_x.clear();
        self.zero_x.resize(m, 0.0);
        self.zero_z.clear();
        self.zero_z.resize(2 * n, 0.0);
        self.sink_x.resize(m, 0.0);
        self.sink_z.resize(2 * n, 0.0);
        self.rhs.resize(m, 0.0);
        self.ones.clear();
        self.ones.resize(m, 1.0);
        Ok(())
    }

    /// `(df, dzo) = (F_x dx + F_z dz, H_x dx + H_z dz)`.
    pub fn apply<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        dx: &[f64],
        dz: &[f64],
        df: &mut [f64],
        dzo: &mut [f64],
    ) -> Result<(), AdjointError> {
        let n = self.p.len();
        let (dq, dp) = dz.split_at(n);
        let (dqo, dpo) = dzo.split_at_mut(n);
        let tau = self.tau;
        let (dv, da) = (&mut self.dv, &mut self.da);
        match self.kind {
            Kind::Left => {
                self.core.tangent(lag, dist, dq, dx, dv, da)?;
                let (a, pi) = (&self.core.a, &self.core.c);
                for k in 0..n {
                    df[k] = dx[k] - dp[k];
                    dqo[k] = dq[k] + tau * dv[k];
                }
                for beta in 0..n / D {
                    add_pa::<D>(dx, a, tau, beta, df);
                    add_pa::<D>(pi, da, tau, beta, df);
                }
                dpo.copy_from_slice(dx);
            }
            Kind::Right => {
                self.core.tangent(lag, dist, dx, dp, dv, da)?;
                let a = &self.core.a;
                for k in 0..n {
                    df[k] = dx[k] - dq[k] - tau * dv[k];
                    dqo[k] = dx[k];
                    dpo[k] = dp[k];
                }
                for beta in 0..n / D {
                    add_pa::<D>(dp, a, -tau, beta, dpo);
                    add_pa::<D>(&self.p, da, -tau, beta, dpo);
                }
            }
            Kind::Midpoint => {
                let h = 0.5 * tau;
                let (dy, dpi) = dx.split_at(n);
                self.core.tangent(lag, dist, dy, dpi, dv, da)?;
                let (a, pi) = (&self.core.a, &self.core.c);
                let (f1, f2) = df.split_at_mut(n);
                for k in 0..n {
                    f1[k] = dy[k] - dq[k] - h * dv[k];
                    f2[k] = dpi[k] - dp[k];
                    dqo[k] = 2.0 * dy[k] - dq[k];
                    dpo[k] = 2.0 * dpi[k] - dp[k];
                }
                for beta in 0..n / D {
                    add_pa::<D>(dpi, a, h, beta, f2);
                    add_pa::<D>(pi, da, h, beta, f2);
                }
            }
            Kind::Theta(_) => self.theta.apply(&mut self.core, lag, dist, (dx, dz), (df, dzo))?,
        }
        Ok(())
    }

    /// `(xbar, zbar) = (F_xᵀ λ + H_xᵀ zo, F_zᵀ λ + H_zᵀ zo)`: the transpose of [`Self::apply`].
    pub fn apply_t<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        lam: &[f64],
        zo: &[f64],
        xbar: &mut [f64],
        zbar: &mut [f64],
    ) -> Result<(), AdjointError> {
        let n = self.p.len();
        let (qo, po) = zo.split_at(n);
        let (qb, pb) = zbar.split_at_mut(n);
        let tau = self.tau;
        let (vbar, abar) = (&mut self.vbar, &mut self.abar);
        abar.iter_mut().for_each(|v| *v = 0.0);
        match self.kind {
            Kind::Left => {
                // dF = dΠ(I+τA) + τΠ dA − dP; dQ' = dQ + τ dv; dP' = dΠ.
                let (a, pi) = (&self.core.a, &self.core.c);
                for k in 0..n {
                    vbar[k] = tau * qo[k];
                    xbar[k] = lam[k] + po[k];
                    qb[k] = qo[k];
                    pb[k] = -lam[k];
                }
                for beta in 0..n / D {
                    add_al::<D>(a, lam, tau, beta, xbar);
                    add_outer::<D>(pi, lam, tau, beta, abar);
                }
                self.core.transpose(lag, dist, (vbar, abar, &[]), qb, xbar)?;
            }
            Kind::Right => {
                // dF = dY − dQ − τ dv; dQ' = dY; dP' = dP(I−τA) − τP dA.
                let a = &self.core.a;
                for k in 0..n {
                    vbar[k] = -tau * lam[k];
                    xbar[k] = lam[k] + qo[k];
                    qb[k] = -lam[k];
                    pb[k] = po[k];
                }
                for beta in 0..n / D {
                    add_al::<D>(a, po, -tau, beta, pb);
                    add_outer::<D>(&self.p, po, -tau, beta, abar);
                }
                self.core.transpose(lag, dist, (vbar, abar, &[]), xbar, pb)?;
            }
            Kind::Midpoint => {
                let h = 0.5 * tau;
                let (l1, l2) = lam.split_at(n);
                let (a, pi) = (&self.core.a, &self.core.c);
                let (yb, pib) = xbar.split_at_mut(n);
                for k in 0..n {
                    vbar[k] = -h * l1[k];
                    yb[k] = l1[k] + 2.0 * qo[k];
                    pib[k] = l2[k] + 2.0 * po[k];
                    qb[k] = -l1[k] - qo[k];
                    pb[k] = -l2[k] - po[k];
                }
                for beta in 0..n / D {
                    add_al::<D>(a, l2, h, beta, pib);
                    add_outer::<D>(pi, l2, h, beta, abar);
                }
                self.core.transpose(lag, dist, (vbar, abar, &[]), yb, pib)?;
            }
            Kind::Theta(_) => self.theta.apply_t(&mut self.core, lag, dist, (lam, zo), (xbar, zbar))?,
        }
        Ok(())
    }

    /// Tangent of the stage: `dz` (input) ↦ `dzo` (output); returns the GMRES products.
    pub fn tangent<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        params: &AdjointParams,
        dz: &[f64],
        dzo: &mut [f64],
    ) -> Result<usize, AdjointError> {
        self.solve(lag, dist, params, false, dz, dzo)
    }

    /// Adjoint of the stage: `zo` (output cotangent) ↦ `zbar` (input cotangent).
    pub fn adjoint<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        params: &AdjointParams,
        zo: &[f64],
        zbar: &mut [f64],
    ) -> Result<usize, AdjointError> {
        self.solve(lag, dist, params, true, zo, zbar)
    }

    /// [`apply`](Self::apply), or [`apply_t`](Self::apply_t) when `transpose`.
    #[allow(clippy::too_many_arguments)]
    fn apply_dir<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        transpose: bool,
        lag: &mut L,
        dist: &mut X,
        x: &[f64],
        z: &[f64],
        out_x: &mut [f64],
        out_z: &mut [f64],
    ) -> Result<(), AdjointError> {
        if transpose {
            self.apply_t(lag, dist, x, z, out_x, out_z)
        } else {
            self.apply(lag, dist, x, z, out_x, out_z)
        }
    }

    /// The stage's linear solve in either direction: with `M = [F_x F_z; H_x H_z]` (or its
    /// transpose), solve `M_xx x = −M_xz z` by GMRES, then return `M_zx x + M_zz z` in `out`.
    /// Tangent: `z = dz`, `x = dx`; adjoint: `z = zo`, `x = λ`.
    fn solve<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        params: &AdjointParams,
        transpose: bool,
        z: &[f64],
        out: &mut [f64],
    ) -> Result<usize, AdjointError> {
        let m = self.dim();
        let mut rhs = std::mem::take(&mut self.rhs);
        let (zx, mut sink_z) = (std::mem::take(&mut self.zero_x), std::mem::take(&mut self.sink_z));
        self.apply_dir(transpose, lag, dist, &zx, z, &mut rhs, &mut sink_z)?;
        rhs.iter_mut().for_each(|v| *v = -*v);
        let zz = std::mem::take(&mut self.zero_z);
        let mut x = vec![0.0; m];
        let (ones, mut ws) = (std::mem::take(&mut self.ones), std::mem::take(&mut self.ws));
        let res = gmres(
            |v, o| self.apply_dir(transpose, lag, dist, v, &zz, o, &mut sink_z),
            &rhs,
            &ones,
            &mut x,
            gmres_params(params),
            &mut ws,
        );
        let mut sink_x = std::mem::take(&mut self.sink_x);
        let result = res.and_then(|info| {
            check_converged(info)?;
            self.apply_dir(transpose, lag, dist, &x, z, &mut sink_x, out)?;
            Ok(info.matvecs)
        });
        (self.rhs, self.zero_x, self.sink_z, self.zero_z, self.ones, self.ws, self.sink_x) =
            (rhs, zx, sink_z, zz, ones, ws, sink_x);
        result
    }
}

fn gmres_params(p: &AdjointParams) -> GmresParams {
    GmresParams { rtol: p.rtol, restart: p.krylov_dim, max_matvecs: p.max_matvecs }
}

fn check_converged(info: crate::linalg::gmres::GmresInfo) -> Result<(), AdjointError> {
    if info.converged {
        Ok(())
    } else {
        Err(AdjointError::LinearSolve {
            step: 0,
            stage: 0,
            matvecs: info.matvecs,
            residual: info.relative_residual,
        })
    }
}
