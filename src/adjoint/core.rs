//! The linearised particle–grid core shared by every stage, and its exact transpose.
//!
//! At sample positions $X$ with particle momenta $c$, the stage equations use
//! $$u = K\,S_X c,\qquad v_\beta = \[u\]^P(X_\beta),\qquad A_\beta = \textstyle\sum_k u_k \otimes \nabla\psi_k(X_\beta),$$
//! with $S_X$ the spread, $K = (\partial^2_{uu} L)^{-1}$ the inverse Legendre map's
//! derivative ($H^{-1}$ for $L = \tfrac12 u\cdot Hu$; symmetric for every $L(u)$, being the
//! inverse of a Hessian). The tangent in direction $(\delta X, \delta c)$ is
//! $$\delta u = K\big(S_X\,\delta c + S'_X[\delta X]\,c\big),\quad
//! \delta v = \[\delta u\]^P + A\,\delta X,\quad
//! \delta A = \nabla\[\delta u\] + \nabla^2\[u\]\,\delta X,$$
//! and its transpose, for cotangents $(\bar v, \bar A)$, is
//! $$\bar u = S_X \bar v + \textstyle\sum_\beta \bar A_\beta : \nabla\psi(X_\beta),\quad \bar b = K\bar u,\quad
//! \bar c = \[\bar b\]^P,\quad
//! \bar X_\beta = A_\beta^\top \bar v_\beta + \bar A_\beta : \partial_X A_\beta + c_\beta A_\beta(\bar b),$$
//! where $(\bar A : \nabla\psi)_{k,i} = \sum_j \bar A_{ij}\,\partial_j\psi_k$ and
//! $(\bar A : \partial_X A)_l = \sum_{ij} \bar A_{ij}\,\partial_l A_{ij}$. Every product is
//! built from the [`VpmDistribution`] methods (spread, gather, their position derivatives),
//! so the transpose is exact for any distribution that implements them exactly.
//!
//! With masses (a [`FluidLagrangian`] with density) the core also forms the density
//! $\rho(X)$, the force $F$ and their tangents and transposes (`mass.rs`): $u$ solves
//! $\partial_u L(u, \rho) = S_X c$, $\delta u$ gains $-K\partial^2_{u\rho}L\,\delta\rho$, and the
//! transpose takes a force cotangent $\bar F$ too.

use super::mass::Mass;
use super::AdjointError;
use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;

/// The core at one sample point: base fields and scratch buffers.
#[derive(Debug)]
pub(crate) struct Core<const D: usize> {
    /// Momenta $c$ at the sample point.
    pub c: Vec<f64>,
    /// Grid velocity $u = K S_X c$.
    pub u: GridField<D>,
    /// $A_\beta$ at the sample point (`n D²`).
    pub a: Vec<f64>,
    /// The force $F$ at the sample point and $\delta F$ of the last tangent (`n D` each;
    /// zero without density).
    pub f: Vec<f64>,
    pub df: Vec<f64>,
    mass: Mass,
    b: GridField<D>,
    db: GridField<D>,
    du: GridField<D>,
    tmp: GridField<D>,
    ones: Vec<f64>,
    row: Vec<f64>,
    work: Vec<f64>,
}

impl<const D: usize> Core<D> {
    pub fn new(nodes: usize) -> Self {
        Self {
            c: Vec::new(),
            u: GridField::zeros(nodes),
            a: Vec::new(),
            f: Vec::new(),
            df: Vec::new(),
            mass: Mass::default(),
            b: GridField::zeros(nodes),
            db: GridField::zeros(nodes),
            du: GridField::zeros(nodes),
            tmp: GridField::zeros(nodes),
            ones: Vec::new(),
            row: Vec::new(),
            work: Vec::new(),
        }
    }

    /// Locate `x`, form $u$, $A$ and (with masses `m`; empty: none) $\rho$ and $F$ for
    /// momenta `c`.
    pub fn setup<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        (x, c): (&[f64], &[f64]),
        m: &[f64],
    ) -> Result<(), AdjointError> {
        let n = x.len() / D;
        dist.locate(x);
        self.c.clear();
        self.c.extend_from_slice(c);
        self.a.resize(n * D * D, 0.0);
        self.f.resize(n * D, 0.0);
        self.df.resize(n * D, 0.0);
        self.ones.resize(n * D, 0.0);
        self.row.resize(n * D, 0.0);
        self.work.resize(n * D * D, 0.0);
        self.mass.density(dist, m);
        dist.spread(c, &mut self.b);
        lag.velocity(&self.b, &self.mass.rho, &mut self.u)?;
        dist.gather(&self.u, None, Some(&mut self.a));
        self.mass.force(lag, dist, &self.u, &mut self.f);
        Ok(())
    }

    /// Tangent: $(\delta X, \delta c) \mapsto (\delta v, \delta A)$, and $\delta F$ into
    /// [`Self::df`].
    pub fn tangent<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        dx: &[f64],
        dc: &[f64],
        dv: &mut [f64],
        da: &mut [f64],
    ) -> Result<(), AdjointError> {
        dist.spread(dc, &mut self.db);
        dist.spread_position_derivative(&self.c, dx, &mut self.tmp);
        add_field(&mut self.db, &self.tmp);
        self.mass.tangent_density(dist, dx);
        lag.velocity_derivative(&self.u, &self.mass.rho, &self.db, &self.mass.drho, &mut self.du)?;
        self.mass.tangent_force(lag, dist, (&self.u, &self.du), dx, &mut self.df);
        dist.gather(&self.du, Some(dv), Some(da));
        dist.gradient_position_derivative(&self.u, dx, &mut self.work);
        let dd = D * D;
        for beta in 0..dx.len() / D {
            for i in 0..D {
                let mut s = 0.0;
                for j in 0..D {
                    s += self.a[beta * dd + i * D + j] * dx[beta * D + j];
                }
                dv[beta * D + i] += s;
            }
        }
        da.iter_mut().zip(&self.work).for_each(|(d, w)| *d += w);
        Ok(())
    }

    /// Transpose: $(\bar v, \bar A, \bar F) \mapsto$ `xbar += ` $\bar X$, `cbar += ` $\bar c$
    /// (`fbar` empty: $\bar F = 0$).
    pub fn transpose<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        lag: &mut L,
        dist: &mut X,
        (vbar, abar, fbar): (&[f64], &[f64], &[f64]),
        xbar: &mut [f64],
        cbar: &mut [f64],
    ) -> Result<(), AdjointError> {
        let n = vbar.len() / D;
        let dd = D * D;
        // ū = S v̄ + Σ_i (spread of the gradient of row i of Ā).
        dist.spread(vbar, &mut self.db);
        for i in 0..D {
            self.ones.iter_mut().enumerate().for_each(|(k, o)| *o = if k % D == i { 1.0 } else { 0.0 });
            for beta in 0..n {
                self.row[beta * D..beta * D + D]
                    .copy_from_slice(&abar[beta * dd + i * D..beta * dd + i * D + D]);
            }
            dist.spread_position_derivative(&self.ones, &self.row, &mut self.tmp);
            add_field(&mut self.db, &self.tmp);
        }
        // X̄ += Aᵀ v̄ + Ā : ∂_X A.
        for beta in 0..n {
            for j in 0..D {
                let mut s = 0.0;
                for i in 0..D {
                    s += vbar[beta * D + i] * self.a[beta * dd + i * D + j];
                }
                xbar[beta * D + j] += s;
            }
        }
        for l in 0..D {
            self.ones.iter_mut().enumerate().for_each(|(k, o)| *o = if k % D == l { 1.0 } else { 0.0 });
            dist.gradient_position_derivative(&self.u, &self.ones, &mut self.work);
            for beta in 0..n {
                let s: f64 = (0..dd).map(|m| abar[beta * dd + m] * self.work[beta * dd + m]).sum();
                xbar[beta * D + l] += s;
            }
        }
        // With density: the force's part of X̄ and −σ̄; b̄ = K(ū + L_uρ σ̄); ρ̄'s part of X̄.
        self.mass.transpose_force(dist, fbar, xbar);
        lag.velocity_derivative(&self.u, &self.mass.rho, &self.db, &self.mass.drho, &mut self.du)?;
        self.mass.transpose_density(lag, dist, (&self.u, &self.du), xbar);
        // c̄ += [b̄]^P; X̄ += c · A(b̄).
        dist.gather(&self.du, Some(&mut self.row), Some(&mut self.work));
        cbar.iter_mut().zip(&self.row).for_each(|(c, r)| *c += r);
        for beta in 0..n {
            for j in 0..D {
                let mut s = 0.0;
                for i in 0..D {
                    s += self.c[beta * D + i] * self.work[beta * dd + i * D + j];
                }
                xbar[beta * D + j] += s;
            }
        }
        Ok(())
    }
}

fn add_field<const D: usize>(a: &mut GridField<D>, b: &GridField<D>) {
    a.as_mut_slice().iter_mut().zip(b.as_slice()).for_each(|(x, y)| *x += y);
}
