//! EPDiff-H¹ with potential energy (the two-component Camassa–Holm system on the grid):
//! $$L(u, \rho) = \tfrac12 u\cdot H u - \tfrac g2 V \sum_k \rho_k (S\rho)_k,\qquad \rho = \[m\]^G/V,$$
//! with $H = M + \alpha^2 K$ of [`super::h1_lagrangian`] and $S = (I - \ell^2\Delta_h)^{-1}$
//! ([`vpm::linalg::smoothing`]). The momentum is the H¹ one, $u = H^{-1}\[P\]^G$, and the
//! force $F_\beta = -g\,m_\beta \nabla\[S\rho\]^P(Q_\beta)$. Linear waves on a uniform density
//! $\rho_0$: $\omega^2 = g\rho_0^2 k^2 / ((1 + \ell^2k^2)(1 + \alpha^2k^2))$. With $g = 0$ the
//! Lagrangian does not use the density and the integrator runs exactly today's EPDiff.

use vpm::linalg::smoothing::SmoothedPotential;
use vpm::{CirculantLagrangian, FluidLagrangian, Grid, GridField, GridLagrangian, LagrangianError};

use super::{h1_lagrangian, ModelError};

/// EPDiff-H¹ plus the smoothed potential energy of an advected density.
#[derive(Debug)]
pub struct H1Potential<const D: usize> {
    h1: CirculantLagrangian<D>,
    potential: SmoothedPotential<D>,
}

impl<const D: usize> H1Potential<D> {
    /// Length scale `alpha > 0`, gravity `g ≥ 0` (0: plain EPDiff), smoothing `ell ≥ 0`.
    pub fn new(grid: &Grid<D>, alpha: f64, g: f64, ell: f64) -> Result<Self, ModelError> {
        if !(g.is_finite() && g >= 0.0) {
            return Err(ModelError::BadGravity { g });
        }
        if !(ell.is_finite() && ell >= 0.0) {
            return Err(ModelError::BadSmoothing { ell });
        }
        let h1 = h1_lagrangian(grid, alpha)?;
        let potential = SmoothedPotential::new(grid, g, ell)?;
        Ok(Self { h1, potential })
    }

    /// The H¹ part.
    pub fn h1(&self) -> &CirculantLagrangian<D> {
        &self.h1
    }

    /// The potential energy $\tfrac g2 V\rho\cdot S\rho$.
    pub fn potential(&self, rho: &[f64]) -> f64 {
        self.potential.energy(rho)
    }
}

impl<const D: usize> FluidLagrangian<D> for H1Potential<D> {
    fn grid(&self) -> &Grid<D> {
        GridLagrangian::grid(&self.h1)
    }
    fn uses_density(&self) -> bool {
        self.potential.gravity() != 0.0
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        let pot = if rho.is_empty() { 0.0 } else { self.potential(rho) };
        GridLagrangian::value(&self.h1, u) - pot
    }
    fn momentum(&self, u: &GridField<D>, _rho: &[f64], b: &mut GridField<D>) {
        GridLagrangian::momentum(&self.h1, u, b)
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        _rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        GridLagrangian::velocity(&mut self.h1, b, u)
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        _rho: &[f64],
        db: &GridField<D>,
        _drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        GridLagrangian::velocity_derivative(&mut self.h1, u, db, du)
    }
    fn density_derivative(&self, _u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        self.potential.gradient(rho, out);
        out.iter_mut().for_each(|x| *x = -*x);
    }
    fn density_derivative_derivative(
        &self,
        _u: &GridField<D>,
        _rho: &[f64],
        _du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        if drho.is_empty() {
            out.iter_mut().for_each(|o| *o = 0.0);
            return;
        }
        self.potential.gradient(drho, out);
        out.iter_mut().for_each(|x| *x = -*x);
    }
}
