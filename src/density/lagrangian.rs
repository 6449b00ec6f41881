//! [`DensityLagrangian`]: a [`Density`] as a [`FluidLagrangian`].
//!
//! | method | how |
//! |---|---|
//! | `value` | $V\sum w_q\,\ell(p_q)$ in `f64` |
//! | `momentum`, `density_derivative` | one dual pass per point, tangents on the $u$ (or $\rho$) variables |
//! | `density_derivative_derivative` | the cached point Hessians (`hessian`); a pointwise node part from its per-node cache (`pointwise`) |
//! | `velocity`, `velocity_derivative` | FFT solve with the circulant $H$ ([`LegendreMap::Circulant`]); per-node Newton for a lumped density (`lumped`); or Newton–Krylov ([`super::legendre`]) |
//!
//! On the circulant path `momentum` is $Hu$ by its stencil, so a constant-coefficient
//! quadratic density costs what [`crate::CirculantLagrangian`] costs for everything but
//! $\partial L/\partial \rho$ and its derivative. The point Hessians are kept for the
//! last state $(u, \rho)$ they were asked at (the stage's Newton solver asks many products
//! at one state). A pointwise node part (`pointwise`) is evaluated once per state, by
//! `velocity`, which the stage calls first at each state: the force, the derivative of the
//! map and that of the force then read it, and a non-finite value there fails `velocity`
//! with [`LagrangianError::NonFiniteAt`] (its node and value) before any NaN reaches the
//! particles.

use std::cell::RefCell;
use std::fmt;

use super::eval::{Evaluator, Kind, Part};
use super::hessian::PointHessians;
use super::legendre::{NewtonKrylovInfo, NewtonKrylovParams, Preconditioner, Solver, Workspace};
use super::lumped;
use super::quadratic::{self, NotCirculant};
use super::Density;
use crate::grid::{Grid, GridField};
use crate::lagrangian::{FluidLagrangian, LagrangianError};
use crate::linalg::circulant::{CirculantError, CirculantOperator};

/// How the inverse Legendre map is solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LegendreMap {
    /// Circulant when the density passes the check of [`Circulant`](Self::Circulant),
    /// Newton–Krylov otherwise.
    #[default]
    Auto,
    /// The density is declared quadratic in $u$ with constant coefficients: FFT solve; the
    /// constructor fails if the check ($\partial L/\partial u = Hu$ at a random point) does.
    Circulant,
    /// Newton–Krylov on the Hessian–vector products.
    NewtonKrylov,
}

/// Parameters of [`DensityLagrangian::new`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DensityParams {
    /// The inverse Legendre map.
    pub legendre: LegendreMap,
    /// Its Newton–Krylov parameters.
    pub newton: NewtonKrylovParams,
}

/// Why a [`DensityLagrangian`] could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum DensityError {
    /// Only $D \le 3$ is supported.
    Dimension { d: usize },
    /// Every axis needs at least 3 nodes (the cell stencil would alias).
    GridTooSmall { axis: usize, cells: usize },
    /// [`LegendreMap::Circulant`] was asked for but the density's Hessian is not a
    /// constant-coefficient separable circulant (`defect` relative).
    NotCirculant { reason: &'static str, defect: f64 },
    /// The circulant Hessian is not positive definite.
    Circulant(CirculantError),
    /// A parameter is out of range.
    BadParameter { name: &'static str, value: f64 },
}

impl fmt::Display for DensityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DensityError::Dimension { d } => write!(f, "densities support D <= 3, not D = {d}"),
            DensityError::GridTooSmall { axis, cells } => {
                write!(f, "axis {axis} has {cells} nodes; a density needs at least 3")
            }
            DensityError::NotCirculant { reason, defect } => {
                write!(f, "the density is not quadratic with constant coefficients in u: {reason} (defect {defect:e})")
            }
            DensityError::Circulant(e) => write!(f, "the density's Hessian: {e}"),
            DensityError::BadParameter { name, value } => write!(f, "{name} = {value} is out of range"),
        }
    }
}

impl std::error::Error for DensityError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DensityError::Circulant(e) => Some(e),
            _ => None,
        }
    }
}

/// The grid Lagrangian of a [`Density`] (module docs of [`super`]).
pub struct DensityLagrangian<const D: usize, L> {
    grid: Grid<D>,
    density: L,
    ev: Evaluator<D>,
    circulant: Option<CirculantOperator<D>>,
    /// The Newton–Krylov preconditioner (the circulant Hessian at rest).
    precond: Option<CirculantOperator<D>>,
    lumped: bool,
    hess: RefCell<PointHessians>,
    params: NewtonKrylovParams,
    ws: Workspace<D>,
    last: NewtonKrylovInfo,
}

impl<const D: usize, L> fmt::Debug for DensityLagrangian<D, L> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DensityLagrangian")
            .field("grid", &self.grid)
            .field("circulant", &self.circulant.is_some())
            .field("lumped", &self.lumped)
            .field("rest_preconditioner", &self.precond.is_some())
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

impl<const D: usize, L: Density<D>> DensityLagrangian<D, L> {
    /// The Lagrangian of `density` on `grid`.
    pub fn new(grid: &Grid<D>, density: L, params: DensityParams) -> Result<Self, DensityError> {
        if D == 0 || D > 3 {
            return Err(DensityError::Dimension { d: D });
        }
        if let Some((axis, &cells)) = grid.cells().iter().enumerate().find(|(_, &c)| c < 3) {
            return Err(DensityError::GridTooSmall { axis, cells });
        }
        let p = params.newton;
        for (name, value) in [("tol", p.tol), ("linear_rtol", p.linear_rtol)] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(DensityError::BadParameter { name, value });
            }
        }
        if p.restart == 0 || p.max_matvecs == 0 {
            return Err(DensityError::BadParameter { name: "restart/max_matvecs", value: 0.0 });
        }
        let ev = Evaluator::new(grid, &density);
        let circulant = match params.legendre {
            LegendreMap::NewtonKrylov => None,
            mode => match Self::circulant(grid, &ev, &density) {
                Ok(op) => Some(op),
                Err(_) if mode == LegendreMap::Auto => None,
                Err(NotCirculant::Defect { what, defect }) => {
                    return Err(DensityError::NotCirculant { reason: what, defect })
                }
                Err(NotCirculant::Operator(e)) => return Err(DensityError::Circulant(e)),
            },
        };
        let lumped = circulant.is_none() && lumped::is_lumped(&ev);
        let precond = match (&circulant, lumped, p.preconditioner) {
            (None, false, Preconditioner::RestCirculant) => quadratic::detect(grid, &ev, &density).ok(),
            _ => None,
        };
        // The circulant path asks only ∂²L/∂ρ∂(u, ρ): only points that touch ρ.
        let kinds = match circulant {
            Some(_) => [Kind::Cell, Kind::Node].map(|k| ev.touches(k, Part::Density)),
            None => [true, true],
        };
        let hess = RefCell::new(PointHessians::new(&ev, kinds));
        Ok(Self {
            grid: grid.clone(),
            density,
            circulant,
            precond,
            lumped,
            hess,
            params: p,
            ws: Workspace::new(ev.nodes),
            ev,
            last: Default::default(),
        })
    }

    fn circulant(
        grid: &Grid<D>,
        ev: &Evaluator<D>,
        density: &L,
    ) -> Result<CirculantOperator<D>, NotCirculant> {
        let op = quadratic::detect(grid, ev, density)?;
        let defect = quadratic::verify(ev, density, &op, grid.nodes());
        if defect > 1e-12 {
            return Err(NotCirculant::Defect { what: "dL/du differs from Hu at a random (u, rho)", defect });
        }
        Ok(op)
    }

    /// The density.
    pub fn density(&self) -> &L {
        &self.density
    }

    /// The circulant $H$ when the FFT path is used.
    pub fn circulant_operator(&self) -> Option<&CirculantOperator<D>> {
        self.circulant.as_ref()
    }

    /// Whether the inverse Legendre map is solved node by node (`lumped`).
    pub fn is_lumped(&self) -> bool {
        self.lumped
    }

    /// The circulant Hessian at rest that preconditions Newton–Krylov, if any.
    pub fn rest_preconditioner(&self) -> Option<&CirculantOperator<D>> {
        self.precond.as_ref()
    }

    /// What the last Newton–Krylov inverse Legendre map did (empty on the circulant path).
    pub fn last_solve(&self) -> &NewtonKrylovInfo {
        &self.last
    }

    /// $L(u, \rho)$, or the first node where the density is not finite.
    pub fn try_value(&self, u: &GridField<D>, rho: &[f64]) -> Result<f64, LagrangianError> {
        self.ev
            .value(&self.density, u.as_slice(), rho)
            .map_err(|(node, value)| LagrangianError::NonFiniteAt { node, value })
    }
}

impl<const D: usize, L: Density<D>> DensityLagrangian<D, L> {
    /// `out = ∂L/∂(part)`, a pointwise node part from the held [`NodeCache`] when it holds
    /// $(u, \rho)$ (`pointwise`).
    fn gradient(&self, u: &[f64], rho: &[f64], part: Part, out: &mut [f64]) {
        let mut hess = self.hess.borrow_mut();
        match hess.node_cache().filter(|c| c.holds(u, rho)) {
            Some(c) => {
                self.ev.gradient_assembled(&self.density, u, rho, part, out);
                c.add_gradient::<D>(part, out);
            }
            None => self.ev.gradient(&self.density, u, rho, part, out),
        }
    }

    /// The lumped $\delta u_k = H_k^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)_k$.
    fn lumped_derivative(
        &mut self,
        u: &[f64],
        rho: &[f64],
        db: &[f64],
        drho: &[f64],
        du: &mut [f64],
    ) -> Result<(), LagrangianError> {
        let (ev, dens) = (&self.ev, &self.density);
        let hess = self.hess.get_mut();
        let at = |(node, value)| LagrangianError::NonFiniteAt { node, value };
        if let Some(cache) = hess.node_cache() {
            cache.ensure(ev, dens, u, rho).map_err(at)?;
            return lumped::derivative(ev, dens, Some(cache), (u, rho, drho), db, du);
        }
        let mut rhs = db.to_vec();
        if !drho.is_empty() {
            hess.ensure(ev, dens, u, rho).map_err(at)?;
            hess.product(ev, &vec![0.0; db.len()], drho, Part::Velocity, du);
            rhs.iter_mut().zip(&*du).for_each(|(a, c)| *a -= c);
        }
        lumped::derivative(ev, dens, None, (u, rho, &[]), &rhs, du)
    }
}

impl<const D: usize, L: Density<D>> FluidLagrangian<D> for DensityLagrangian<D, L> {
    fn grid(&self) -> &Grid<D> {
        &self.grid
    }
    fn uses_density(&self) -> bool {
        self.density.uses_density()
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        self.try_value(u, rho).unwrap_or(f64::NAN)
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        match &self.circulant {
            Some(op) => op.apply(u, b),
            None => self.gradient(u.as_slice(), rho, Part::Velocity, b.as_mut_slice()),
        }
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        if let Some(op) = &mut self.circulant {
            op.solve(b, u);
        } else if self.lumped {
            let cache = self.hess.get_mut().node_cache();
            self.last = lumped::solve(
                &self.ev,
                &self.density,
                cache,
                rho,
                b.as_slice(),
                u.as_mut_slice(),
                &self.params,
            )?;
        } else {
            let mut solver = Solver {
                ev: &self.ev,
                dens: &self.density,
                hess: self.hess.get_mut(),
                pre: self.precond.as_mut(),
                params: &self.params,
            };
            self.last = solver.solve(rho, b.as_slice(), u.as_mut_slice(), &mut self.ws)?;
        }
        // The force and its derivative come next at this state: evaluate a pointwise node
        // part now, where a non-finite value can still fail with its node.
        match self.hess.get_mut().node_cache() {
            Some(c) if !rho.is_empty() => c
                .ensure(&self.ev, &self.density, u.as_slice(), rho)
                .map_err(|(node, value)| LagrangianError::NonFiniteAt { node, value }),
            _ => Ok(()),
        }
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        if let Some(op) = &mut self.circulant {
            // Verified: ∂L/∂u = Hu does not depend on ρ, so ∂²L/∂u∂ρ = 0.
            op.solve(db, du);
            return Ok(());
        }
        let hess = self.hess.get_mut();
        if self.lumped {
            return self.lumped_derivative(u.as_slice(), rho, db.as_slice(), drho, du.as_mut_slice());
        }
        let mut solver = Solver {
            ev: &self.ev,
            dens: &self.density,
            hess,
            pre: self.precond.as_mut(),
            params: &self.params,
        };
        solver.derivative(u.as_slice(), rho, db.as_slice(), drho, du.as_mut_slice(), &mut self.ws)?;
        Ok(())
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        self.gradient(u.as_slice(), rho, Part::Density, out);
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        let mut hess = self.hess.borrow_mut();
        match hess.ensure(&self.ev, &self.density, u.as_slice(), rho) {
            Ok(()) => hess.product(&self.ev, du.as_slice(), drho, Part::Density, out),
            Err(_) => out.iter_mut().for_each(|x| *x = f64::NAN),
        }
    }
}
