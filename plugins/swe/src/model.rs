//! The shallow-water grid Lagrangian (equations in the crate docs).

use std::fmt;

use vpm::linalg::smoothing::SmoothedPotential;
use vpm::{FluidLagrangian, Grid, GridField, LagrangianError};

/// Why the shallow-water Lagrangian could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SweError {
    /// $g$ must be a positive finite number.
    BadGravity { g: f64 },
    /// $\ell$ must be a finite number $\ge 0$.
    BadSmoothing { ell: f64 },
}

impl fmt::Display for SweError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweError::BadGravity { g } => write!(f, "g = {g}: gravity must be a positive finite number"),
            SweError::BadSmoothing { ell } => {
                write!(f, "smoothing = {ell}: the smoothing length must be a finite number >= 0")
            }
        }
    }
}

impl std::error::Error for SweError {}

/// $L(u, \rho) = \tfrac12\sum_k V\rho_k|u_k|^2 - \tfrac g2 V \rho\cdot S\rho$.
#[derive(Debug)]
pub struct ShallowWater<const D: usize> {
    grid: Grid<D>,
    potential: SmoothedPotential<D>,
}

impl<const D: usize> ShallowWater<D> {
    /// Gravity `g > 0` and smoothing length `ell ≥ 0` (0: no smoothing).
    pub fn new(grid: &Grid<D>, g: f64, ell: f64) -> Result<Self, SweError> {
        if !(g.is_finite() && g > 0.0) {
            return Err(SweError::BadGravity { g });
        }
        if !(ell.is_finite() && ell >= 0.0) {
            return Err(SweError::BadSmoothing { ell });
        }
        let potential = SmoothedPotential::new(grid, g, ell).map_err(|_| SweError::BadSmoothing { ell })?;
        Ok(Self { grid: grid.clone(), potential })
    }

    /// Gravity.
    pub fn gravity(&self) -> f64 {
        self.potential.gravity()
    }

    /// The potential energy $\tfrac g2 V \rho\cdot S\rho$.
    pub fn potential(&self, rho: &[f64]) -> f64 {
        self.potential.energy(rho)
    }

    /// The kinetic energy $T = \tfrac12\sum_k V\rho_k|u_k|^2$.
    pub fn kinetic(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        let vol = self.grid.cell_volume();
        rho.iter().enumerate().map(|(k, &r)| 0.5 * vol * r * u.at(k).iter().map(|x| x * x).sum::<f64>()).sum()
    }
}

impl<const D: usize> FluidLagrangian<D> for ShallowWater<D> {
    fn grid(&self) -> &Grid<D> {
        &self.grid
    }
    fn uses_density(&self) -> bool {
        true
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        self.kinetic(u, rho) - self.potential(rho)
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        let vol = self.grid.cell_volume();
        for c in 0..D {
            for ((bk, uk), r) in b.component_mut(c).iter_mut().zip(u.component(c)).zip(rho) {
                *bk = vol * r * uk;
            }
        }
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        if rho.len() != self.grid.nodes() {
            return Err(LagrangianError::NoMass { node: 0 });
        }
        if let Some(node) = rho.iter().position(|&r| r.is_nan() || r <= 0.0) {
            return Err(LagrangianError::NoMass { node });
        }
        let vol = self.grid.cell_volume();
        for c in 0..D {
            for ((uk, bk), r) in u.component_mut(c).iter_mut().zip(b.component(c)).zip(rho) {
                *uk = bk / (vol * r);
            }
        }
        Ok(())
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        // δ(Vρ u) = δb  ⇒  δu = (δb − V δρ u) / (Vρ).
        let vol = self.grid.cell_volume();
        for c in 0..D {
            let (uc, dbc) = (u.component(c), db.component(c));
            for (k, duk) in du.component_mut(c).iter_mut().enumerate() {
                let dr = drho.get(k).copied().unwrap_or(0.0);
                *duk = (dbc[k] - vol * dr * uc[k]) / (vol * rho[k]);
            }
        }
        Ok(())
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        // ∂L/∂ρ_k = ½V|u_k|² − gV(Sρ)_k.
        let vol = self.grid.cell_volume();
        self.potential.gradient(rho, out);
        for (k, o) in out.iter_mut().enumerate() {
            *o = 0.5 * vol * u.at(k).iter().map(|x| x * x).sum::<f64>() - *o;
        }
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        _rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        let vol = self.grid.cell_volume();
        if drho.is_empty() {
            out.iter_mut().for_each(|o| *o = 0.0);
        } else {
            self.potential.gradient(drho, out);
        }
        for (k, o) in out.iter_mut().enumerate() {
            let udu: f64 = u.at(k).iter().zip(&du.at(k)).map(|(a, b)| a * b).sum();
            *o = vol * udu - *o;
        }
    }
}
