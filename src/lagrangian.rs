//! Lagrangians on the grid: $L(u)$, its momentum $\partial L/\partial u$, and the inverse
//! Legendre map.
//!
//! VPM puts the whole Lagrangian on the Eulerian grid (eq 4). The particle momenta enter only
//! through the grid momentum $b = \[P\]^G$ (eq 9), and the grid velocity solves
//! $\partial L / \partial u\,(u) = b$. The Hamiltonian is the Legendre transform
//! $H = \langle b, u \rangle - L(u)$ (eq 11).

use std::fmt;

use crate::grid::{Grid, GridField};

/// Why the inverse Legendre map failed.
#[derive(Clone, Debug, PartialEq)]
pub enum LagrangianError {
    /// The Lagrangian's own nonlinear solve did not converge.
    NotConverged { iterations: usize, residual: f64 },
    /// The input or output contained NaN or infinity.
    NonFinite,
}

impl fmt::Display for LagrangianError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LagrangianError::NotConverged { iterations, residual } => write!(
                f,
                "inverse Legendre map did not converge after {iterations} iterations \
                 (residual {residual:e})"
            ),
            LagrangianError::NonFinite => write!(f, "inverse Legendre map produced NaN or Inf"),
        }
    }
}

impl std::error::Error for LagrangianError {}

/// A Lagrangian $L(u)$ of the grid velocity alone (the Euler–Poincaré setting).
///
/// The in-place methods are required; [`energy`](Self::energy) is derived.
pub trait GridLagrangian<const D: usize>: Send {
    /// The grid the velocity lives on.
    fn grid(&self) -> &Grid<D>;
    /// $L(u)$.
    fn value(&self, u: &GridField<D>) -> f64;
    /// $b = \partial L / \partial u\,(u)$.
    fn momentum(&self, u: &GridField<D>, b: &mut GridField<D>);
    /// Inverse Legendre map: solve $\partial L/\partial u\,(u) = b$ for `u` (`u` holds a guess).
    fn velocity(&mut self, b: &GridField<D>, u: &mut GridField<D>) -> Result<(), LagrangianError>;
    /// Its derivative: $\delta u = (\partial^2 L / \partial u^2\,(u))^{-1} \delta b$.
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        db: &GridField<D>,
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError>;
    /// The Hamiltonian $\langle b, u \rangle - L(u)$ for a velocity `u` with momentum `b`.
    fn energy(&self, b: &GridField<D>, u: &GridField<D>) -> f64 {
        b.dot(u) - self.value(u)
    }
}

/// A quadratic Lagrangian $L(u) = \tfrac12 u \cdot H u$ with $H$ symmetric positive definite,
/// applied to each velocity component. $H$ brings its own linear solver.
///
/// Every `QuadraticLagrangian` is a [`GridLagrangian`] with $\partial L/\partial u = Hu$ and
/// inverse Legendre map $u = H^{-1} b$.
pub trait QuadraticLagrangian<const D: usize>: Send {
    /// The grid.
    fn grid(&self) -> &Grid<D>;
    /// `out = H u`.
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>);
    /// `u = H⁻¹ b`.
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>);
}

impl<const D: usize, T: QuadraticLagrangian<D>> GridLagrangian<D> for T {
    fn grid(&self) -> &Grid<D> {
        QuadraticLagrangian::grid(self)
    }
    fn value(&self, u: &GridField<D>) -> f64 {
        let mut hu = GridField::zeros(u.nodes());
        self.apply_h(u, &mut hu);
        0.5 * u.dot(&hu)
    }
    fn momentum(&self, u: &GridField<D>, b: &mut GridField<D>) {
        self.apply_h(u, b);
    }
    fn velocity(&mut self, b: &GridField<D>, u: &mut GridField<D>) -> Result<(), LagrangianError> {
        self.solve_h(b, u);
        Ok(())
    }
    fn velocity_derivative(
        &mut self,
        _u: &GridField<D>,
        db: &GridField<D>,
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        self.solve_h(db, du);
        Ok(())
    }
    fn energy(&self, b: &GridField<D>, u: &GridField<D>) -> f64 {
        // For a quadratic L with H u = b: <b,u> - ½ u·Hu = ½ <b,u>.
        0.5 * b.dot(u)
    }
}
