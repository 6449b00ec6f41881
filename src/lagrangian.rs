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
#[non_exhaustive]
pub enum LagrangianError {
    /// The Lagrangian's own nonlinear solve did not converge.
    NotConverged { iterations: usize, residual: f64 },
    /// The input or output contained NaN or infinity.
    NonFinite,
    /// A grid node carries no mass where the Lagrangian needs one (e.g. shallow water,
    /// whose inverse Legendre map divides by the grid mass).
    NoMass { node: usize },
    /// A Lagrangian density evaluated to NaN or infinity (or its inverse Legendre map met
    /// one): the first grid node (cell) where it did, and the value there.
    NonFiniteAt { node: usize, value: f64 },
    /// A density's inverse Legendre map did not converge: its iterations, the relative
    /// residual $\lVert b - \partial L/\partial u\rVert/\lVert b\rVert$ reached, and the grid
    /// node of the largest residual with the residual $|b_k - \partial L/\partial u_k|$ there.
    NotConvergedAt { iterations: usize, residual: f64, node: usize, value: f64 },
}

impl fmt::Display for LagrangianError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LagrangianError::NotConverged { iterations, residual } => write!(
                f,
                "inverse Legendre map did not converge after {iterations} iterations \
                 (residual {residual:e})"
            ),
            LagrangianError::NotConvergedAt { iterations, residual, node, value } => write!(
                f,
                "inverse Legendre map did not converge after {iterations} iterations \
                 (relative residual {residual:e}; largest at grid node {node}: {value:e})"
            ),
            LagrangianError::NonFinite => write!(f, "inverse Legendre map produced NaN or Inf"),
            LagrangianError::NonFiniteAt { node, value } => {
                write!(f, "the Lagrangian density is {value} at grid node {node}")
            }
            LagrangianError::NoMass { node } => write!(
                f,
                "grid node {node} carries no mass; every node must be covered by particles with mass"
            ),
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

/// A Lagrangian $L(u, \rho)$ of the grid velocity and the grid density of the particles'
/// advected masses: the setting of fluids with an advected density (shallow water, EPDiff
/// with potential energy).
///
/// The density is $\rho_k = \[m\]^G_k / V$ ($V$ the cell volume), one value per node. The
/// constrained action $\int L(u, \rho(Q)) + \sum_\beta P_\beta \cdot (\dot Q_\beta - \[u\]^P_\beta)\,dt$
/// gives the inverse Legendre map $\partial L/\partial u\,(u, \rho) = \[P\]^G$, $\dot Q = \[u\]^P$
/// and $\dot P_\beta = F_\beta - P_\beta A_\beta$ with the force
/// $F_\beta = m_\beta \sum_k (\partial L/\partial \rho_k / V)\, \nabla\psi_k(Q_\beta)$.
///
/// Every [`GridLagrangian`] is a `FluidLagrangian` that ignores $\rho$
/// ([`uses_density`](Self::uses_density) is false, and the integrator never forms $\rho$ for
/// it). A Lagrangian that uses $\rho$ implements this trait directly; the integrator then
/// runs the generic discrete-action stage (`crate::stage::generic`) with the force.
/// Write [`crate::action::check_discrete_action`] as its first test.
///
/// Slices `rho`, `drho` and `out` of the density methods hold one value per grid node; when
/// `uses_density` is false the integrator passes empty slices.
pub trait FluidLagrangian<const D: usize>: Send {
    /// The grid.
    fn grid(&self) -> &Grid<D>;
    /// Whether $L$ depends on $\rho$. When false, $\partial L/\partial\rho = 0$ and the
    /// density methods below are never called.
    fn uses_density(&self) -> bool;
    /// $L(u, \rho)$.
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64;
    /// $b = \partial L / \partial u\,(u, \rho)$.
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>);
    /// Inverse Legendre map at fixed $\rho$: solve $\partial L/\partial u\,(u, \rho) = b$ for
    /// `u` (`u` holds a guess).
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError>;
    /// Its derivative at the solution `u`: $\delta u = (\partial^2_{uu} L)^{-1}
    /// (\delta b - \partial^2_{u\rho} L\, \delta\rho)$. `drho` is empty when $L$ does not use
    /// $\rho$ or the density does not change.
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError>;
    /// $\partial L / \partial \rho_k$ at $(u, \rho)$, into `out` (one per node).
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]);
    /// Its derivative: $\partial^2_{\rho u} L\,\delta u + \partial^2_{\rho\rho} L\,\delta\rho$.
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    );
    /// The Hamiltonian $\langle b, u \rangle - L(u, \rho)$ for a velocity `u` with momentum `b`.
    fn energy(&self, b: &GridField<D>, u: &GridField<D>, rho: &[f64]) -> f64 {
        b.dot(u) - self.value(u, rho)
    }
}

impl<const D: usize, T: GridLagrangian<D>> FluidLagrangian<D> for T {
    fn grid(&self) -> &Grid<D> {
        GridLagrangian::grid(self)
    }
    fn uses_density(&self) -> bool {
        false
    }
    fn value(&self, u: &GridField<D>, _rho: &[f64]) -> f64 {
        GridLagrangian::value(self, u)
    }
    fn momentum(&self, u: &GridField<D>, _rho: &[f64], b: &mut GridField<D>) {
        GridLagrangian::momentum(self, u, b)
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        _rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        GridLagrangian::velocity(self, b, u)
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        _rho: &[f64],
        db: &GridField<D>,
        _drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        GridLagrangian::velocity_derivative(self, u, db, du)
    }
    fn density_derivative(&self, _u: &GridField<D>, _rho: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
    }
    fn density_derivative_derivative(
        &self,
        _u: &GridField<D>,
        _rho: &[f64],
        _du: &GridField<D>,
        _drho: &[f64],
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|o| *o = 0.0);
    }
    fn energy(&self, b: &GridField<D>, u: &GridField<D>, _rho: &[f64]) -> f64 {
        GridLagrangian::energy(self, b, u)
    }
}

/// A Lagrangian chosen at run time (the `vpm` program's models): every call is forwarded,
/// so the integrator takes the same paths (fast stages without density) as for the boxed
/// type itself.
impl<const D: usize> FluidLagrangian<D> for Box<dyn FluidLagrangian<D>> {
    fn grid(&self) -> &Grid<D> {
        (**self).grid()
    }
    fn uses_density(&self) -> bool {
        (**self).uses_density()
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        (**self).value(u, rho)
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        (**self).momentum(u, rho, b)
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        (**self).velocity(b, rho, u)
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        (**self).velocity_derivative(u, rho, db, drho, du)
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        (**self).density_derivative(u, rho, out)
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        (**self).density_derivative_derivative(u, rho, du, drho, out)
    }
    fn energy(&self, b: &GridField<D>, u: &GridField<D>, rho: &[f64]) -> f64 {
        (**self).energy(b, u, rho)
    }
}
