//! The generic stage: one implicit stage of any discrete φ map ([`DiscretePhi`]) for any
//! [`FluidLagrangian`], derived from the discrete action (equations in [`crate::phi`]).
//!
//! Unknowns $x = (Q^{n+1}, \Pi)$; the fixed-point map, with $\bar Q = \bar Q(Q^n, Q^{n+1})$,
//! $\rho = \[m\]^G(\bar Q)/V$, $u$ from $\partial_u L(u, \rho) = \[\Pi\]^G(\bar Q)$, $v = \[u\]^P(\bar Q)$,
//! $A = \nabla\[u\]^P(\bar Q)$ and the force $F_\beta = m_\beta \nabla\[\partial_\rho L / V\]^P(\bar Q_\beta)$:
//! $$G(x) = \Big(\phi^{-1}(Q^n, v),\; (P^n + \tau F C_0)\,M^{-1}\Big),\qquad M = \tau(A C_0 - \Phi_0),$$
//! where $\phi^{-1}(Q^n, v)$ solves $\phi(Q^n, Q^{n+1}) = v$ ([`DiscretePhi::position`]). For
//! θ = 0 and $F = 0$ this is the Euler-A map of `left.rs`, for θ = 1 the Euler-B map of
//! `right.rs`. `finish` forms $Q' = G_Q$, $P' = \tau(\Pi\Phi_1 + (F - \Pi A) C_1)$ and
//! $J' = (\Phi_1 - A C_1)^{-1}(A C_0 - \Phi_0) J$ from the last map.
//!
//! The derivative (Newton) at fixed $C, \Phi$: with $\delta\bar Q = C_1 \delta Q^{n+1}$,
//! $\delta\rho = \[m\,\nabla\psi\cdot\delta\bar Q\]^G / V$,
//! $\delta b = \[\delta\Pi\]^G + \[\Pi\,\nabla\psi\cdot\delta\bar Q\]^G$,
//! $\delta u = (\partial^2_{uu}L)^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)$,
//! $\delta v = \[\delta u\]^P + A\,\delta\bar Q$, $\delta A = \nabla\[\delta u\]^P + \nabla\nabla\[u\]^P\delta\bar Q$,
//! $\delta F = m(\nabla\[\delta s\]^P + \nabla\nabla\[s\]^P \delta\bar Q)$ with $s = \partial_\rho L / V$:
//! $$\delta G = \Big(\Phi_1^{-1}\delta v,\; \tau(\delta F C_0 - G_\Pi\,\delta A\, C_0) M^{-1}\Big).$$
//!
//! With the near field ([`crate::nearfield`]) the pairs are found at each map's $\bar Q$ and
//! $v$, $A$ are $u_{\text{tot}}$ and $\nabla u_{\text{tot}}$; the derivative adds the
//! correction's terms in $\delta\Pi$ and in $\delta\bar Q$ (its $\nabla_1$ part of $\delta v$
//! is already in $A\,\delta\bar Q$).

use super::{check_finite, StageProblem};
use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::small::{inverse, mat, row_times, store_mat, store_vector, vector, Vector};
use crate::nearfield::NearField;
use crate::phi::DiscretePhi;
use crate::solver::{FixedPointProblem, MapError};

/// Buffers of the generic stage, kept between steps.
#[derive(Debug)]
pub(crate) struct GenericBuffers<const D: usize> {
    pub b: GridField<D>,
    pub u: GridField<D>,
    pub db: GridField<D>,
    pub db2: GridField<D>,
    pub du: GridField<D>,
    /// Grid density $\rho$, $s = \partial_\rho L / V$, and their perturbations.
    pub rho: Vec<f64>,
    s: Vec<f64>,
    drho: Vec<f64>,
    ds: Vec<f64>,
    /// Per particle: $\bar Q$, $v$, $F$, $\Pi$ of the last map, $G_\Pi$ of the last map.
    qbar: Vec<f64>,
    v: Vec<f64>,
    f: Vec<f64>,
    pub pi: Vec<f64>,
    gp: Vec<f64>,
    /// Per particle, `D²` each: $A$, $C_0$, $C_1$, $\Phi_0$, $\Phi_1$, $M^{-1}$.
    a: Vec<f64>,
    c0: Vec<f64>,
    c1: Vec<f64>,
    d0: Vec<f64>,
    d1: Vec<f64>,
    minv: Vec<f64>,
    /// Derivative scratch.
    dqbar: Vec<f64>,
    dv: Vec<f64>,
    da: Vec<f64>,
    da2: Vec<f64>,
    df: Vec<f64>,
    df2: Vec<f64>,
    weights: Vec<f64>,
}

impl<const D: usize> GenericBuffers<D> {
    pub fn new(nodes: usize) -> Self {
        let z = || GridField::zeros(nodes);
        Self {
            b: z(),
            u: z(),
            db: z(),
            db2: z(),
            du: z(),
            rho: Vec::new(),
            s: Vec::new(),
            drho: Vec::new(),
            ds: Vec::new(),
            qbar: Vec::new(),
            v: Vec::new(),
            f: Vec::new(),
            pi: Vec::new(),
            gp: Vec::new(),
            a: Vec::new(),
            c0: Vec::new(),
            c1: Vec::new(),
            d0: Vec::new(),
            d1: Vec::new(),
            minv: Vec::new(),
            dqbar: Vec::new(),
            dv: Vec::new(),
            da: Vec::new(),
            da2: Vec::new(),
            df: Vec::new(),
            df2: Vec::new(),
            weights: Vec::new(),
        }
    }

    fn resize(&mut self, n: usize, nodes: usize, density: bool) {
        let (nd, ndd) = (n * D, n * D * D);
        for v in [&mut self.qbar, &mut self.v, &mut self.f, &mut self.pi, &mut self.gp, &mut self.dqbar] {
            v.resize(nd, 0.0);
        }
        for v in [&mut self.dv, &mut self.df, &mut self.df2] {
            v.resize(nd, 0.0);
        }
        for v in [&mut self.a, &mut self.c0, &mut self.c1, &mut self.d0, &mut self.d1, &mut self.minv] {
            v.resize(ndd, 0.0);
        }
        self.da.resize(ndd, 0.0);
        self.da2.resize(ndd, 0.0);
        let g = if density { nodes } else { 0 };
        for v in [&mut self.rho, &mut self.s, &mut self.drho, &mut self.ds] {
            v.resize(g, 0.0);
        }
    }
}

/// The generic stage problem.
pub(crate) struct GenericStage<'a, const D: usize, L, X> {
    pub lag: &'a mut L,
    pub dist: &'a mut X,
    pub phi: &'a dyn DiscretePhi,
    pub q0: &'a [f64],
    pub p0: &'a [f64],
    /// Masses (empty: none, or a Lagrangian without density).
    pub m: &'a [f64],
    pub tau: f64,
    pub buf: &'a mut GenericBuffers<D>,
    pub near: Option<&'a mut NearField<D>>,
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> GenericStage<'a, D, L, X> {
    fn density(&self) -> bool {
        !self.m.is_empty()
    }

    /// $\rho = \[m\]^G / V$ at the located $\bar Q$.
    fn spread_density(&mut self) {
        let vol = self.dist.grid().cell_volume();
        self.dist.spread_scalar(self.m, &mut self.buf.rho);
        self.buf.rho.iter_mut().for_each(|r| *r /= vol);
    }

    /// The force $F_\beta = m_\beta\nabla\[s\]^P(\bar Q_\beta)$, $s = \partial_\rho L/V$, into `buf.f`.
    fn force(&mut self) {
        let buf = &mut *self.buf;
        if self.m.is_empty() {
            buf.f.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        let vol = self.dist.grid().cell_volume();
        self.lag.density_derivative(&buf.u, &buf.rho, &mut buf.s);
        buf.s.iter_mut().for_each(|x| *x /= vol);
        self.dist.gather_scalar_gradient(&buf.s, &mut buf.f);
        for (fb, &mb) in buf.f.chunks_exact_mut(D).zip(self.m) {
            fb.iter_mut().for_each(|x| *x *= mb);
        }
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> StageProblem
    for GenericStage<'a, D, L, X>
{
    /// Size the buffers, set the weights; the guess is $(Q^{n+1}, \Pi) = (Q^n, P^n)$.
    fn prepare(&mut self, guess: &mut [f64]) {
        let n = self.q0.len();
        let nodes = self.dist.grid().nodes();
        let density = self.density();
        self.buf.resize(n / D, nodes, density);
        super::position_momentum_weights(&mut self.buf.weights, self.dist.grid(), self.p0);
        guess[..n].copy_from_slice(self.q0);
        guess[n..].copy_from_slice(self.p0);
    }

    /// Form $Q'$, $P'$ and $J'$ from the last map (see the module docs); on error the
    /// outputs are not written.
    fn finish(
        &mut self,
        gx: &[f64],
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<(), MapError> {
        let n = self.q0.len();
        let dd = D * D;
        let tau = self.tau;
        let buf = &mut *self.buf;
        let (gq, gp) = gx.split_at(n);
        if let Some(j) = j {
            // All factors first (into the M⁻¹ slots, no longer needed), so that a singular
            // matrix leaves J untouched.
            for beta in 0..n / D {
                let a = mat::<D>(&buf.a[beta * dd..]);
                let (c0, c1) = (mat::<D>(&buf.c0[beta * dd..]), mat::<D>(&buf.c1[beta * dd..]));
                let (d0, d1) = (mat::<D>(&buf.d0[beta * dd..]), mat::<D>(&buf.d1[beta * dd..]));
                let left = inverse(&(d1 - a * c1)).ok_or(MapError::SingularLocal { particle: beta })?;
                store_mat(&(left * (a * c0 - d0)), &mut buf.minv[beta * dd..beta * dd + dd]);
            }
            let factors = &buf.minv;
            super::left_multiply_j::<D>(j, |beta| mat::<D>(&factors[beta * dd..]));
        }
        q.copy_from_slice(gq);
        for (beta, pb) in p.chunks_exact_mut(D).enumerate() {
            let pi = vector::<D>(&gp[beta * D..]);
            let a = mat::<D>(&buf.a[beta * dd..]);
            let c1 = mat::<D>(&buf.c1[beta * dd..]);
            let d1 = mat::<D>(&buf.d1[beta * dd..]);
            let g: Vector<D> = vector::<D>(&buf.f[beta * D..]) - row_times(&pi, &a);
            store_vector(&((row_times(&pi, &d1) + row_times(&g, &c1)) * tau), pb);
        }
        Ok(())
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> FixedPointProblem
    for GenericStage<'a, D, L, X>
{
    fn dim(&self) -> usize {
        2 * self.q0.len()
    }

    fn weights(&self) -> &[f64] {
        &self.buf.weights
    }

    fn map(&mut self, x: &[f64], gx: &mut [f64], _chained: bool) -> Result<(), MapError> {
        let n = self.q0.len();
        let dd = D * D;
        let tau = self.tau;
        let (xq, xp) = x.split_at(n);
        {
            let buf = &mut *self.buf;
            for beta in 0..n / D {
                let (r, rr) = (beta * D..beta * D + D, beta * dd..beta * dd + dd);
                let (q0, q1) = (&self.q0[r.clone()], &xq[r.clone()]);
                self.phi.sample(q0, q1, &mut buf.qbar[r.clone()]);
                self.phi.sample_jacobians(q0, q1, &mut buf.c0[rr.clone()], &mut buf.c1[rr.clone()]);
                self.phi.velocity_jacobians(q0, q1, tau, &mut buf.d0[rr.clone()], &mut buf.d1[rr]);
            }
            check_finite(&buf.qbar)?;
        }
        self.dist.locate(&self.buf.qbar);
        if self.density() {
            self.spread_density();
        }
        let buf = &mut *self.buf;
        buf.pi.copy_from_slice(xp);
        self.dist.spread(xp, &mut buf.b);
        self.lag.velocity(&buf.b, &buf.rho, &mut buf.u)?;
        self.dist.gather(&buf.u, Some(&mut buf.v), Some(&mut buf.a));
        if let Some(near) = self.near.as_deref_mut() {
            near.prepare(&buf.qbar);
            near.add(xp, Some(&mut buf.v), Some(&mut buf.a));
        }
        self.force();
        let buf = &mut *self.buf;
        let (gq, gp) = gx.split_at_mut(n);
        for beta in 0..n / D {
            let (r, rr) = (beta * D..beta * D + D, beta * dd..beta * dd + dd);
            self.phi.position(&self.q0[r.clone()], &buf.v[r.clone()], tau, &mut gq[r.clone()]);
            let a = mat::<D>(&buf.a[rr.clone()]);
            let c0 = mat::<D>(&buf.c0[rr.clone()]);
            let d0 = mat::<D>(&buf.d0[rr.clone()]);
            let minv = inverse(&((a * c0 - d0) * tau)).ok_or(MapError::SingularLocal { particle: beta })?;
            let rhs =
                vector::<D>(&self.p0[r.clone()]) + row_times(&vector::<D>(&buf.f[r.clone()]), &c0) * tau;
            store_vector(&row_times(&rhs, &minv), &mut gp[r.clone()]);
            store_mat(&minv, &mut buf.minv[rr]);
        }
        buf.gp.copy_from_slice(gp);
        check_finite(gx)
    }

    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let n = self.q0.len();
        let dd = D * D;
        let tau = self.tau;
        let density = self.density();
        let vol = self.dist.grid().cell_volume();
        let (dq1, dpi) = dx.split_at(n);
        let buf = &mut *self.buf;
        for beta in 0..n / D {
            let c1 = mat::<D>(&buf.c1[beta * dd..]);
            store_vector(&(c1 * vector::<D>(&dq1[beta * D..])), &mut buf.dqbar[beta * D..beta * D + D]);
        }
        if density {
            self.dist.spread_scalar_position_derivative(self.m, &buf.dqbar, &mut buf.drho);
            buf.drho.iter_mut().for_each(|r| *r /= vol);
        }
        self.dist.spread(dpi, &mut buf.db);
        self.dist.spread_position_derivative(&buf.pi, &buf.dqbar, &mut buf.db2);
        for (a, b) in buf.db.as_mut_slice().iter_mut().zip(buf.db2.as_slice()) {
            *a += b;
        }
        self.lag.velocity_derivative(&buf.u, &buf.rho, &buf.db, &buf.drho, &mut buf.du)?;
        self.dist.gather(&buf.du, Some(&mut buf.dv), Some(&mut buf.da));
        self.dist.gradient_position_derivative(&buf.u, &buf.dqbar, &mut buf.da2);
        if let Some(near) = self.near.as_deref_mut() {
            // The second derivatives at the last map's Q̄ (a rebuild of its pairs).
            near.prepare_second(&buf.qbar);
            near.add(dpi, Some(&mut buf.dv), Some(&mut buf.da));
            near.add_position_derivative(&buf.pi, &buf.dqbar, &mut buf.dv, &mut buf.da2);
        }
        if density {
            self.lag.density_derivative_derivative(&buf.u, &buf.rho, &buf.du, &buf.drho, &mut buf.ds);
            buf.ds.iter_mut().for_each(|x| *x /= vol);
            self.dist.gather_scalar_gradient(&buf.ds, &mut buf.df);
            self.dist.gather_scalar_gradient_position_derivative(&buf.s, &buf.dqbar, &mut buf.df2);
            for ((fb, f2), &mb) in buf.df.chunks_exact_mut(D).zip(buf.df2.chunks_exact(D)).zip(self.m) {
                for (x, y) in fb.iter_mut().zip(f2) {
                    *x = mb * (*x + y);
                }
            }
        } else {
            buf.df.iter_mut().for_each(|x| *x = 0.0);
        }
        let (oq, op) = out.split_at_mut(n);
        for beta in 0..n / D {
            let (r, rr) = (beta * D..beta * D + D, beta * dd..beta * dd + dd);
            let a = mat::<D>(&buf.a[rr.clone()]);
            let dqbar = vector::<D>(&buf.dqbar[r.clone()]);
            let dv = vector::<D>(&buf.dv[r.clone()]) + a * dqbar;
            let d1 = mat::<D>(&buf.d1[rr.clone()]);
            let d1inv = inverse(&d1).ok_or(MapError::SingularLocal { particle: beta })?;
            store_vector(&(d1inv * dv), &mut oq[r.clone()]);
            let da = mat::<D>(&buf.da[rr.clone()]) + mat::<D>(&buf.da2[rr.clone()]);
            let c0 = mat::<D>(&buf.c0[rr.clone()]);
            let minv = mat::<D>(&buf.minv[rr]);
            let gp = vector::<D>(&buf.gp[r.clone()]);
            let df = vector::<D>(&buf.df[r.clone()]);
            let rhs = (row_times(&df, &c0) - row_times(&row_times(&gp, &da), &c0)) * tau;
            store_vector(&row_times(&rhs, &minv), &mut op[r]);
        }
        Ok(())
    }
}
