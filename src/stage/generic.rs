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
//!
//! **Cost of one map.** The particle passes are parallel ([`super::generic_passes`]): the
//! sample points, one `locate`, one sweep that spreads $\[\Pi\]^G$ and $\[m\]^G$ together
//! ([`VpmDistribution::spread_with_scalar`]), the grid solves, and one sweep that gathers
//! $v$, $A$ and $\nabla s$ and applies the update ([`VpmDistribution::gather_map`]). For a
//! [`crate::phi::ThetaPhi`] the Jacobians are constant and computed once per stage; at θ = 0
//! ($\bar Q = Q^n$) the particles are located and $\rho$ spread once per stage, and the
//! gather sweep also spreads the new $\Pi$, which the next map reads when it is chained
//! (its input is this output), as the `Left` stage does. A map stores only its output: $A$
//! and $\nabla s$ of the last map are gathered again, from the kept $u$ and $s$, when
//! `finish` or the derivative needs them (as `left.rs` does). The results are bit for bit
//! those of the separate passes.

use rayon::prelude::*;

use super::generic_passes::{self as passes, Jacobian, Update};
use super::{check_finite, StageProblem};
use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;
use crate::linalg::small::{inverse, mat, row_times, store_mat, store_vector, vector, Vector};
use crate::nearfield::NearField;
use crate::phi::{DiscretePhi, ThetaPhi};
use crate::solver::{FixedPointProblem, MapError};

/// Buffers of the generic stage, kept between steps.
#[derive(Debug)]
pub(crate) struct GenericBuffers<const D: usize> {
    pub b: GridField<D>,
    pub u: GridField<D>,
    /// $[G_\Pi]^G$ of the last map when its gather sweep spread it (θ = 0).
    b_next: GridField<D>,
    b_next_valid: bool,
    /// Whether the distribution holds this stage's $\bar Q$ (and `rho` its density).
    located: bool,
    /// Whether `a`, `g` hold the last map's $A$ and $\nabla s$.
    last_valid: bool,
    pub db: GridField<D>,
    pub db2: GridField<D>,
    pub du: GridField<D>,
    /// Grid density $\rho$, $s = \partial_\rho L / V$, and their perturbations.
    pub rho: Vec<f64>,
    s: Vec<f64>,
    drho: Vec<f64>,
    ds: Vec<f64>,
    /// Per particle: $\bar Q$ and $\Pi$ of the last map.
    qbar: Vec<f64>,
    pub pi: Vec<f64>,
    /// $C_0$, $C_1$, $\Phi_0$, $\Phi_1$: `D²` per particle, or one for all (`jac_stride` 0).
    jac: [Vec<f64>; 4],
    jac_stride: usize,
    /// $v$, $A$, $\nabla s$ of the last map as flat arrays: every map with the near field (its
    /// correction is added before the update), else on demand (`last_valid`).
    v: Vec<f64>,
    a: Vec<f64>,
    g: Vec<f64>,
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
            b_next: z(),
            b_next_valid: false,
            located: false,
            last_valid: false,
            db: z(),
            db2: z(),
            du: z(),
            rho: Vec::new(),
            s: Vec::new(),
            drho: Vec::new(),
            ds: Vec::new(),
            qbar: Vec::new(),
            pi: Vec::new(),
            jac: Default::default(),
            jac_stride: 0,
            v: Vec::new(),
            a: Vec::new(),
            g: Vec::new(),
            dqbar: Vec::new(),
            dv: Vec::new(),
            da: Vec::new(),
            da2: Vec::new(),
            df: Vec::new(),
            df2: Vec::new(),
            weights: Vec::new(),
        }
    }

    /// Size for `n` particles; `shared`: one set of Jacobians for all.
    fn resize(&mut self, n: usize, nodes: usize, density: bool, shared: bool) {
        let (nd, ndd) = (n * D, n * D * D);
        for v in [&mut self.qbar, &mut self.pi, &mut self.dqbar, &mut self.dv, &mut self.df, &mut self.df2] {
            v.resize(nd, 0.0);
        }
        self.v.resize(nd, 0.0);
        self.g.resize(if density { nd } else { 0 }, 0.0);
        for v in [&mut self.a, &mut self.da, &mut self.da2] {
            v.resize(ndd, 0.0);
        }
        self.jac_stride = if shared { 0 } else { D * D };
        let nj = if shared { D * D } else { ndd };
        for v in &mut self.jac {
            v.resize(nj, 0.0);
        }
        let g = if density { nodes } else { 0 };
        for v in [&mut self.rho, &mut self.s, &mut self.drho, &mut self.ds] {
            v.resize(g, 0.0);
        }
        self.located = false;
        self.b_next_valid = false;
        self.last_valid = false;
    }

    /// $C_0$, $C_1$, $\Phi_0$, $\Phi_1$.
    fn jac(jac: &[Vec<f64>; 4], stride: usize) -> [Jacobian<'_, D>; 4] {
        [&jac[0], &jac[1], &jac[2], &jac[3]].map(|data| Jacobian { data, stride })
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

    /// The φ map as a θ map, if it is one.
    fn theta(&self) -> Option<ThetaPhi> {
        self.phi.as_theta().copied()
    }

    /// Whether $\bar Q = Q^n$ whatever the iterate (θ = 0).
    fn fixed(&self) -> bool {
        self.theta().is_some_and(|t| t.theta == 0.0)
    }

    /// $\bar Q$ of `xq` (and, for a φ map that is not a θ map, the Jacobians), then locate.
    fn locate(&mut self, xq: &[f64]) -> Result<(), MapError> {
        let theta = self.theta();
        let buf = &mut *self.buf;
        match theta {
            Some(t) => passes::sample::<D, _>(&t, self.q0, xq, &mut buf.qbar),
            None => {
                passes::sample::<D, _>(self.phi, self.q0, xq, &mut buf.qbar);
                let [c0, c1, d0, d1] = &mut buf.jac;
                passes::jacobians::<D, _>(self.phi, self.q0, xq, self.tau, [c0, c1, d0, d1]);
            }
        }
        check_finite(&buf.qbar)?;
        self.dist.locate(&buf.qbar);
        Ok(())
    }

    /// $b = [\Pi]^G$ and, when the particles moved, $\rho = [m]^G/V$; `b` is the last map's
    /// spread of its output when `x` is that output at the same $\bar Q$.
    fn spread(&mut self, xp: &[f64], moved: bool, chained: bool) {
        let density = self.density();
        let buf = &mut *self.buf;
        if !moved && chained && buf.b_next_valid {
            std::mem::swap(&mut buf.b, &mut buf.b_next);
        } else if moved && density {
            self.dist.spread_with_scalar(xp, self.m, &mut buf.b, &mut buf.rho);
            let vol = self.dist.grid().cell_volume();
            buf.rho.iter_mut().for_each(|r| *r /= vol);
        } else {
            self.dist.spread(xp, &mut buf.b);
        }
        buf.b_next_valid = false;
    }

    /// $s = \partial_\rho L / V$ into `buf.s` (nothing without density).
    fn density_gradient(&mut self) {
        if self.density() {
            let buf = &mut *self.buf;
            let vol = self.dist.grid().cell_volume();
            self.lag.density_derivative(&buf.u, &buf.rho, &mut buf.s);
            buf.s.iter_mut().for_each(|x| *x /= vol);
        }
    }

    /// The update of every particle into `gq`, `gp`: one gather sweep (which at θ = 0 also
    /// spreads `gp` into `b_next`), or with the near field the gathers, the correction, then
    /// the update.
    fn update<P: DiscretePhi + ?Sized>(
        &mut self,
        phi: &P,
        xp: &[f64],
        gq: &mut [f64],
        gp: &mut [f64],
    ) -> Result<(), MapError> {
        let (density, fixed) = (self.density(), self.fixed());
        let buf = &mut *self.buf;
        let [c0, _, d0, _] = GenericBuffers::<D>::jac(&buf.jac, buf.jac_stride);
        let up = Update::new(self.q0, self.p0, self.m, c0, d0, self.tau);
        let s = if density { &buf.s[..] } else { &[] };
        match self.near.as_deref_mut() {
            None => {
                let map = |beta: usize, v: &[f64], a: &[f64], g: &[f64], gpb: &mut [f64], gqb: &mut [f64]| {
                    up.apply(phi, beta, v, a, g, gpb, gqb)
                };
                let next = if fixed { Some(&mut buf.b_next) } else { None };
                self.dist.gather_map(&buf.u, s, map, (gp, gq, D), next);
                buf.b_next_valid = fixed;
                buf.last_valid = false;
            }
            Some(near) => {
                self.dist.gather(&buf.u, Some(&mut buf.v), Some(&mut buf.a));
                near.prepare(&buf.qbar);
                near.add(xp, Some(&mut buf.v), Some(&mut buf.a));
                if density {
                    self.dist.gather_scalar_gradient(s, &mut buf.g);
                }
                up.apply_all(phi, (&buf.v, &buf.a, &buf.g), gp, gq);
                buf.last_valid = true;
            }
        }
        up.result()
    }

    /// $A$ and $\nabla s$ of the last map into `buf.a`, `buf.g` (gathered again from its $u$,
    /// $s$ at its $\bar Q$: the same bits).
    fn last_gradients(&mut self) {
        let buf = &mut *self.buf;
        if !buf.last_valid {
            self.dist.gather(&buf.u, None, Some(&mut buf.a));
            if !buf.s.is_empty() {
                self.dist.gather_scalar_gradient(&buf.s, &mut buf.g);
            }
            buf.last_valid = true;
        }
    }

    /// The update of the last map, from [`Self::last_gradients`].
    fn last_update(&self) -> Update<'_, D> {
        let [c0, _, d0, _] = GenericBuffers::<D>::jac(&self.buf.jac, self.buf.jac_stride);
        Update::new(self.q0, self.p0, self.m, c0, d0, self.tau)
    }
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> StageProblem
    for GenericStage<'a, D, L, X>
{
    /// Size the buffers, set the weights (and a θ map's Jacobians, the same for every
    /// particle); the guess is $(Q^{n+1}, \Pi) = (Q^n, P^n)$.
    fn prepare(&mut self, guess: &mut [f64]) {
        let n = self.q0.len();
        let nodes = self.dist.grid().nodes();
        let (density, theta) = (self.density(), self.theta());
        self.buf.resize(n / D, nodes, density, theta.is_some());
        super::position_momentum_weights(&mut self.buf.weights, self.dist.grid(), self.p0);
        if let (Some(t), true) = (theta, n > 0) {
            // They read neither position.
            let buf = &mut *self.buf;
            let [c0, c1, d0, d1] = &mut buf.jac;
            passes::jacobians::<D, _>(&t, &self.q0[..D], &self.q0[..D], self.tau, [c0, c1, d0, d1]);
        }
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
        self.last_gradients();
        let buf = &mut *self.buf;
        let (gq, gp) = gx.split_at(n);
        let [c0, c1, d0, d1] = GenericBuffers::<D>::jac(&buf.jac, buf.jac_stride);
        if let Some(j) = j {
            // All factors first (into `da`), so that a singular matrix leaves J untouched.
            for beta in 0..n / D {
                let a = mat::<D>(&buf.a[beta * dd..]);
                let left = inverse(&(d1.at(beta) - a * c1.at(beta)))
                    .ok_or(MapError::SingularLocal { particle: beta })?;
                store_mat(&(left * (a * c0.at(beta) - d0.at(beta))), &mut buf.da[beta * dd..beta * dd + dd]);
            }
            let factors = &buf.da;
            super::left_multiply_j::<D>(j, |beta| mat::<D>(&factors[beta * dd..]));
        }
        q.copy_from_slice(gq);
        let (a, g, m) = (&buf.a, &buf.g, self.m);
        p.par_chunks_mut(D).enumerate().with_min_len(1024).for_each(|(beta, pb)| {
            let pi = vector::<D>(&gp[beta * D..]);
            let f: Vector<D> = match m.get(beta) {
                Some(&mb) => vector::<D>(&g[beta * D..]) * mb,
                None => Vector::<D>::zeros(),
            };
            let g: Vector<D> = f - row_times(&pi, &mat::<D>(&a[beta * dd..]));
            store_vector(&((row_times(&pi, &d1.at(beta)) + row_times(&g, &c1.at(beta))) * tau), pb);
        });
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

    fn map(&mut self, x: &[f64], gx: &mut [f64], chained: bool) -> Result<(), MapError> {
        let n = self.q0.len();
        let (xq, xp) = x.split_at(n);
        // At θ = 0 the sample point is Qⁿ whatever x: located once per stage.
        let moved = !(self.buf.located && self.fixed());
        if moved {
            self.locate(xq)?;
        }
        self.spread(xp, moved, chained);
        let buf = &mut *self.buf;
        buf.located = true;
        buf.pi.copy_from_slice(xp);
        // The grid form of the near field solves with its own symbol (1/σ − Ĉ_S).
        if !self.near.as_deref().is_some_and(|near| near.grid_velocity(&buf.b, &mut buf.u)) {
            self.lag.velocity(&buf.b, &buf.rho, &mut buf.u)?;
        }
        self.density_gradient();
        let (gq, gp) = gx.split_at_mut(n);
        match self.theta() {
            Some(t) => self.update(&t, xp, gq, gp),
            None => self.update(self.phi, xp, gq, gp),
        }
    }

    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        let n = self.q0.len();
        let dd = D * D;
        let tau = self.tau;
        let density = self.density();
        let vol = self.dist.grid().cell_volume();
        let (dq1, dpi) = dx.split_at(n);
        self.last_gradients();
        let buf = &mut *self.buf;
        let c1 = GenericBuffers::<D>::jac(&buf.jac, buf.jac_stride)[1];
        for (beta, dqb) in buf.dqbar.chunks_exact_mut(D).enumerate() {
            store_vector(&(c1.at(beta) * vector::<D>(&dq1[beta * D..])), dqb);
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
        if !self.near.as_deref().is_some_and(|near| near.grid_velocity(&buf.db, &mut buf.du)) {
            self.lag.velocity_derivative(&buf.u, &buf.rho, &buf.db, &buf.drho, &mut buf.du)?;
        }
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
        let up = self.last_update();
        let buf = &*self.buf;
        let [c0, _, _, d1] = GenericBuffers::<D>::jac(&buf.jac, buf.jac_stride);
        for beta in 0..n / D {
            let (r, rr) = (beta * D..beta * D + D, beta * dd..beta * dd + dd);
            let a = mat::<D>(&buf.a[rr.clone()]);
            let dqbar = vector::<D>(&buf.dqbar[r.clone()]);
            let dv = vector::<D>(&buf.dv[r.clone()]) + a * dqbar;
            let d1inv = inverse(&d1.at(beta)).ok_or(MapError::SingularLocal { particle: beta })?;
            store_vector(&(d1inv * dv), &mut oq[r.clone()]);
            let da = mat::<D>(&buf.da[rr.clone()]) + mat::<D>(&buf.da2[rr.clone()]);
            let c0 = c0.at(beta);
            // M⁻¹ and G_Π of the last map, recomputed (the same bits).
            let zero = [0.0; 3];
            let g = if buf.g.is_empty() { &zero[..D] } else { &buf.g[r.clone()] };
            let (minv, gp) =
                up.solve(beta, &buf.a[rr], g).1.ok_or(MapError::SingularLocal { particle: beta })?;
            let df = vector::<D>(&buf.df[r.clone()]);
            let rhs = (row_times(&df, &c0) - row_times(&row_times(&gp, &da), &c0)) * tau;
            store_vector(&row_times(&rhs, &minv), &mut op[r]);
        }
        Ok(())
    }
}
