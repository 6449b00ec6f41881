//! The density part of the linearised core: the grid density of the particles' masses,
//! the force it exerts, their tangents and their exact transposes.
//!
//! At sample positions $X$ with constant masses $m$ (the state is $(Q, P)$, $m$ a
//! parameter), with $V$ the cell volume,
//! $$\rho = \[m\]^G(X)/V,\qquad \sigma = \partial_\rho L(u, \rho),\qquad s = \sigma/V,\qquad
//! F_\beta = m_\beta\,\nabla\[s\]^P(X_\beta).$$
//! The tangent in direction $\delta X$ (with $\delta u$ from the core) is
//! $$\delta\rho = \[m\,\nabla\psi\cdot\delta X\]^G/V,\qquad
//! \delta\sigma = \partial^2_{\rho u}L\,\delta u + \partial^2_{\rho\rho}L\,\delta\rho,\qquad
//! \delta F_\beta = m_\beta\big(\nabla\[\delta\sigma/V\]^P + \nabla\nabla\[s\]^P\,\delta X\big)(X_\beta).$$
//! With $K = (\partial^2_{uu}L)^{-1}$ the inverse Legendre map's derivative is
//! $\delta u = K(\delta b - \partial^2_{u\rho}L\,\delta\rho)$ (`velocity_derivative`), so the
//! block $(\delta b, \delta\rho) \mapsto (\delta u, \delta\sigma)$ is
//! $$\begin{pmatrix} K & -K L_{u\rho} \\ L_{\rho u}K & L_{\rho\rho} - L_{\rho u}KL_{u\rho}\end{pmatrix},$$
//! and, $L$'s Hessian being symmetric, its transpose at cotangents $(\bar u, \bar\sigma)$ is
//! $$\bar b = K(\bar u + L_{u\rho}\bar\sigma) = \texttt{velocity\_derivative}(\bar u, -\bar\sigma),\qquad
//! \bar\rho = -L_{\rho u}\bar b + L_{\rho\rho}\bar\sigma = -\texttt{density\_derivative\_derivative}(\bar b, -\bar\sigma):$$
//! the two derivative methods every [`FluidLagrangian`] has, nothing more. The particle
//! pieces transpose as spreads and interpolations do: with $g_\beta = m_\beta\bar F_\beta$,
//! $$\bar\sigma = \[\nabla\psi\cdot g\]^G / V,\qquad
//! \bar X_\beta \mathrel{+}= \nabla\nabla\[s\]^P(X_\beta)\,g_\beta + m_\beta\nabla\[\bar\rho/V\]^P(X_\beta)$$
//! (the Hessian of $\[s\]$ is symmetric).

use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;

/// The density part at one sample point (empty masses: no density).
#[derive(Debug, Default)]
pub(crate) struct Mass {
    /// Masses $m$ (empty: the Lagrangian has no density, or the state no masses).
    pub m: Vec<f64>,
    /// Grid density $\rho$ (empty without density).
    pub rho: Vec<f64>,
    /// $\delta\rho$ of the last tangent, or $-\bar\sigma$ of the last transpose (empty
    /// without density).
    pub drho: Vec<f64>,
    /// $s = \partial_\rho L/V$.
    s: Vec<f64>,
    /// $\delta\sigma$ / $\bar\rho$ scratch.
    sig: Vec<f64>,
    /// Per-particle scratch (`n D`) and ones (`n`).
    g: Vec<f64>,
    g2: Vec<f64>,
    ones: Vec<f64>,
}

impl Mass {
    /// Whether the sample point has a density.
    pub fn active(&self) -> bool {
        !self.m.is_empty()
    }

    /// Set the masses (empty: none) and, at the located $X$, $\rho$.
    pub fn density<const D: usize, X: VpmDistribution<D>>(&mut self, dist: &mut X, m: &[f64]) {
        self.m.clear();
        self.m.extend_from_slice(m);
        let (nodes, n) = (dist.grid().nodes(), m.len());
        let len = if m.is_empty() { 0 } else { nodes };
        for v in [&mut self.rho, &mut self.drho, &mut self.s, &mut self.sig] {
            v.clear();
            v.resize(len, 0.0);
        }
        self.g.resize(n * D, 0.0);
        self.g2.resize(n * D, 0.0);
        self.ones.clear();
        self.ones.resize(n, 1.0);
        if self.active() {
            let vol = dist.grid().cell_volume();
            dist.spread_scalar(m, &mut self.rho);
            self.rho.iter_mut().for_each(|r| *r /= vol);
        }
    }

    /// $s$ and the force $F$ (`n D`, zero without density) at the velocity `u`.
    pub fn force<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &L,
        dist: &mut X,
        u: &GridField<D>,
        f: &mut [f64],
    ) {
        f.iter_mut().for_each(|x| *x = 0.0);
        if !self.active() {
            return;
        }
        let vol = dist.grid().cell_volume();
        lag.density_derivative(u, &self.rho, &mut self.s);
        self.s.iter_mut().for_each(|x| *x /= vol);
        dist.gather_scalar_gradient(&self.s, f);
        scale_by_mass::<D>(f, &self.m);
    }

    /// $\delta\rho$ in direction `dx` into [`Self::drho`] (nothing without density).
    pub fn tangent_density<const D: usize, X: VpmDistribution<D>>(&mut self, dist: &mut X, dx: &[f64]) {
        if self.active() {
            let vol = dist.grid().cell_volume();
            dist.spread_scalar_position_derivative(&self.m, dx, &mut self.drho);
            self.drho.iter_mut().for_each(|r| *r /= vol);
        }
    }

    /// $\delta F$ from $\delta u$, the last [`Self::tangent_density`] and `dx`, into `df`.
    pub fn tangent_force<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &L,
        dist: &mut X,
        (u, du): (&GridField<D>, &GridField<D>),
        dx: &[f64],
        df: &mut [f64],
    ) {
        df.iter_mut().for_each(|x| *x = 0.0);
        if !self.active() {
            return;
        }
        let vol = dist.grid().cell_volume();
        lag.density_derivative_derivative(u, &self.rho, du, &self.drho, &mut self.sig);
        self.sig.iter_mut().for_each(|x| *x /= vol);
        dist.gather_scalar_gradient(&self.sig, df);
        dist.gather_scalar_gradient_position_derivative(&self.s, dx, &mut self.g);
        df.iter_mut().zip(&self.g).for_each(|(d, g)| *d += g);
        scale_by_mass::<D>(df, &self.m);
    }

    /// First half of the transpose, from $\bar F$ (`fbar`, empty: zero): `xbar += `
    /// $\nabla\nabla\[s\]^P g$ and [`Self::drho`] $= -\bar\sigma$, ready for
    /// `velocity_derivative`$(\bar u, -\bar\sigma)$.
    pub fn transpose_force<const D: usize, X: VpmDistribution<D>>(
        &mut self,
        dist: &mut X,
        fbar: &[f64],
        xbar: &mut [f64],
    ) {
        if !self.active() {
            return;
        }
        if fbar.is_empty() {
            self.drho.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        let vol = dist.grid().cell_volume();
        self.g.copy_from_slice(fbar);
        scale_by_mass::<D>(&mut self.g, &self.m);
        dist.spread_scalar_position_derivative(&self.ones, &self.g, &mut self.drho);
        self.drho.iter_mut().for_each(|x| *x /= -vol);
        dist.gather_scalar_gradient_position_derivative(&self.s, &self.g, &mut self.g2);
        xbar.iter_mut().zip(&self.g2).for_each(|(x, g)| *x += g);
    }

    /// Second half, from $\bar b$: $\bar\rho = -$`density_derivative_derivative`$(\bar b, -\bar\sigma)$
    /// and `xbar += ` $m\nabla\[\bar\rho/V\]^P$.
    pub fn transpose_density<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &L,
        dist: &mut X,
        (u, bbar): (&GridField<D>, &GridField<D>),
        xbar: &mut [f64],
    ) {
        if !self.active() {
            return;
        }
        let vol = dist.grid().cell_volume();
        lag.density_derivative_derivative(u, &self.rho, bbar, &self.drho, &mut self.sig);
        self.sig.iter_mut().for_each(|x| *x /= -vol);
        dist.gather_scalar_gradient(&self.sig, &mut self.g);
        scale_by_mass::<D>(&mut self.g, &self.m);
        xbar.iter_mut().zip(&self.g).for_each(|(x, g)| *x += g);
    }
}

/// `v_β *= m_β` per particle (`D` entries each).
fn scale_by_mass<const D: usize>(v: &mut [f64], m: &[f64]) {
    for (vb, &mb) in v.chunks_exact_mut(D).zip(m) {
        vb.iter_mut().for_each(|x| *x *= mb);
    }
}
