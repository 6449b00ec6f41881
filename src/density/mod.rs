//! Fluid Lagrangians from one function: a density $\ell$ written once, generic over its
//! scalar, with every derivative by forward-mode automatic differentiation.
//!
//! A [`Density`] defines the grid Lagrangian
//! $$L(u, \rho) = V \sum_{\text{cells } c} \Big[\, 2^{-D}\sum_{q=1}^{2^D} \ell_{\rm cell}\big(p(x_{c,q})\big)
//!   \;+\; \ell_{\rm node}\big(p^{+}_c\big) \Big], \qquad p = (u, \nabla u, \rho, \nabla\rho),$$
//! where $V$ is the cell volume and
//! - the **cell part** $\ell_{\rm cell}$ is integrated exactly-for-Q1 by the $2^D$-point Gauss
//!   rule of each cell (points $\tfrac12 \pm \tfrac1{2\sqrt3}$ per axis), with $u$, $\rho$ the
//!   P1/Q1 interpolants of the nodal values: $\ell_{\rm cell} = \tfrac12(|u|^2 + \alpha^2|\nabla u|^2)$
//!   gives exactly $\tfrac12 u\cdot(M + \alpha^2 K)u$ of EPDiff-H¹;
//! - the **node part** $\ell_{\rm node}$ is evaluated at node $c$ with forward differences,
//!   $p^{+}_c = (u_c, (u_{c+e_a} - u_c)/h_a, \rho_c, (\rho_{c+e_a}-\rho_c)/h_a)$ (a lumped
//!   mass): $\ell_{\rm node} = \tfrac12\rho|u|^2 - \tfrac g2\rho^2$ is shallow water.
//!
//! The user writes both parts as functions generic over `T: `[`Real`] (plain arithmetic and
//! elementary functions). The framework derives by AD ([`dual`]) the momentum
//! $\partial L/\partial u$, the force term $\partial L/\partial\rho$ and the Hessian–vector
//! products $\partial^2 L\cdot(\delta u, \delta\rho)$, and [`DensityLagrangian`] is a
//! [`crate::FluidLagrangian`], so every scheme, solver and
//! [`crate::check_discrete_action`] accept it.
//!
//! **Inverse Legendre map.** For $\ell$ quadratic in $u$ with constant coefficients the
//! operator $H = \partial^2L/\partial u^2$ is circulant: [`LegendreMap::Circulant`] reads its
//! stencil off one Hessian–vector product, verifies $\partial L/\partial u = Hu$ at a random
//! $(u, \rho)$, and solves $Hu = b$ by FFT (the cost of [`crate::CirculantLagrangian`]).
//! A density with only a node part that does not depend on $\nabla u$ (shallow water) is
//! *lumped*: $H$ is block diagonal and the map is one $D$-dimensional Newton solve per node
//! (`lumped`). Otherwise [`LegendreMap::NewtonKrylov`] solves $\partial L/\partial u(u,\rho) = b$
//! by Newton with GMRES on the Hessian–vector products ([`legendre`]), preconditioned by the
//! circulant Hessian at rest ($u = 0$, $\rho = 1$) by FFT where there is one
//! ([`Preconditioner`]).
//!
//! **Bad input fails typed, with the grid node and the value.** A density that is not
//! finite where the step evaluates it (its value or a derivative) makes
//! [`crate::FluidLagrangian::velocity`] fail with [`crate::LagrangianError::NonFiniteAt`]
//! (for a pointwise node part also where only the force reads it), and so the step, before
//! a NaN reaches the particles; an inverse Legendre map that does not converge (its budget
//! spent, a singular Hessian, or iterates that leave the density's domain) is
//! [`crate::LagrangianError::NotConvergedAt`] with the node of the largest residual and that
//! residual; [`DensityLagrangian::try_value`] names the first node where $\ell$ is not finite.
//!
//! **Cost.** Second derivatives are assembled once per state $(u, \rho)$ into element
//! matrices (`hessian`, on [`hyper::Hyper`] numbers) and reused by every product at that
//! state. A node part that reads only nodal values ($u_k$, $\rho_k$: shallow water, the
//! potentials) couples no nodes: its value, gradient and Hessian are one evaluation per
//! node and state (`pointwise`), made by the inverse Legendre map and read by the force,
//! the map's derivative and the force's derivative that follow at that state, so the AD
//! shallow water costs 1.0–1.1× the hand-written one per step (`swe`'s example
//! `density_cost`). The grid passes run in parallel (rayon) with a fixed summation order, so results
//! do not depend on the thread count (`eval`).
//!
//! ```
//! use vpm::density::{Density, DensityLagrangian, DensityParams, Parts, Point, Real};
//! /// Shallow water: ℓ = ½ρ|u|² − (g/2)ρ² at the nodes.
//! struct Swe { g: f64 }
//! impl<const D: usize> Density<D> for Swe {
//!     fn parts(&self) -> Parts { Parts::NODE }
//!     fn node<T: Real>(&self, p: &Point<T, D>) -> T {
//!         let u2 = p.u.iter().fold(T::zero(), |s, &x| s + x * x);
//!         (p.rho * u2 - p.rho * p.rho.scale(self.g)).scale(0.5)
//!     }
//! }
//! let grid = vpm::Grid::new([16, 16], [1.0, 1.0]).unwrap();
//! let lag = DensityLagrangian::new(&grid, Swe { g: 9.81 }, DensityParams::default()).unwrap();
//! # let _ = lag;
//! ```

pub mod dual;
mod eval;
mod hessian;
pub mod hyper;
pub mod lagrangian;
pub mod legendre;
mod lumped;
pub mod models;
mod pointwise;
mod quadratic;

pub use dual::{Dual, Real};
pub use lagrangian::{DensityError, DensityLagrangian, DensityParams, LegendreMap};
pub use legendre::{NewtonKrylovInfo, NewtonKrylovParams, Preconditioner};

/// The point variables a density is evaluated at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point<T, const D: usize> {
    /// The velocity $u$.
    pub u: [T; D],
    /// $\nabla u$: `grad_u[i][j]` $= \partial u_i/\partial x_j$.
    pub grad_u: [[T; D]; D],
    /// The density $\rho$ (zero for a density that does not use it).
    pub rho: T,
    /// $\nabla\rho$.
    pub grad_rho: [T; D],
}

/// Which parts a [`Density`] defines.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parts {
    /// $\ell_{\rm cell}$ (Gauss points of the Q1 interpolant).
    pub cell: bool,
    /// $\ell_{\rm node}$ (nodes, forward differences).
    pub node: bool,
}

impl Parts {
    /// Only the cell part.
    pub const CELL: Parts = Parts { cell: true, node: false };
    /// Only the node part.
    pub const NODE: Parts = Parts { cell: false, node: true };
    /// Both.
    pub const BOTH: Parts = Parts { cell: true, node: true };
}

/// A Lagrangian density: the integrand of $L(u, \rho)$ (module docs), written once for any
/// scalar `T: Real`.
pub trait Density<const D: usize>: Send + Sync {
    /// Which of [`cell`](Self::cell) and [`node`](Self::node) are defined (the others are
    /// never evaluated).
    fn parts(&self) -> Parts;
    /// Whether $\ell$ depends on $\rho$ (false: the integrator never forms $\rho$ and the
    /// point's `rho` is zero).
    fn uses_density(&self) -> bool {
        true
    }
    /// $\ell_{\rm cell}$ at a Gauss point.
    fn cell<T: Real>(&self, _p: &Point<T, D>) -> T {
        T::zero()
    }
    /// $\ell_{\rm node}$ at a node.
    fn node<T: Real>(&self, _p: &Point<T, D>) -> T {
        T::zero()
    }
}
