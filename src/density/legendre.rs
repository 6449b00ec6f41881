//! The inverse Legendre map of a non-quadratic density: Newton–Krylov on the grid.
//!
//! Solve $G(u) = \partial L/\partial u\,(u, \rho) - b = 0$ at fixed $\rho$ by Newton,
//! $$H(u^i)\,\delta = b - \partial L/\partial u\,(u^i), \qquad u^{i+1} = u^i + \delta,\qquad H = \partial^2L/\partial u^2,$$
//! each linear system by GMRES ([`crate::linalg::gmres`]) on the Hessian–vector products of
//! the density, right-preconditioned by the diagonal of $H$ (computed by AD; exact for a
//! lumped density such as shallow water, where GMRES then takes one iteration). The linear
//! tolerance follows the residual, $\eta_i = \min(10^{-2}, \lVert G(u^i)\rVert/\lVert b\rVert)$,
//! so the outer iteration converges quadratically. It stops when
//! $\lVert G\rVert_2 \le$ `tol` $\lVert b\rVert_2$; not reaching that in `max_newton`
//! iterations is [`LagrangianError::NotConverged`] with the residual reached.
//! The derivative $\delta u = H^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)$ is one more
//! preconditioned GMRES solve, to `linear_rtol`.

use super::eval::{Evaluator, Part};
use super::Density;
use crate::lagrangian::LagrangianError;
use crate::linalg::gmres::{gmres, GmresParams, GmresWorkspace};

/// Stopping parameters of the Newton–Krylov inverse Legendre map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonKrylovParams {
    /// Relative residual $\lVert G\rVert/\lVert b\rVert$ to reach.
    pub tol: f64,
    /// Most Newton iterations.
    pub max_newton: usize,
    /// GMRES Krylov dimension before restart.
    pub restart: usize,
    /// Most Hessian–vector products per linear solve.
    pub max_matvecs: usize,
    /// Relative residual of the linear solves of the derivative.
    pub linear_rtol: f64,
}

impl Default for NewtonKrylovParams {
    fn default() -> Self {
        Self { tol: 1e-13, max_newton: 30, restart: 40, max_matvecs: 400, linear_rtol: 1e-13 }
    }
}

/// What the last Newton–Krylov solve did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NewtonKrylovInfo {
    /// Newton iterations.
    pub newton: usize,
    /// Hessian–vector products over all its GMRES solves.
    pub matvecs: usize,
    /// $\lVert G(u^i)\rVert/\lVert b\rVert$ before each iteration, and at the end.
    pub residuals: Vec<f64>,
}

/// Buffers reused across solves.
#[derive(Clone, Debug, Default)]
pub(crate) struct Workspace {
    gmres: GmresWorkspace,
    diag: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    ones: Vec<f64>,
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// First node of a non-finite entry of a `D × n` field.
fn non_finite(x: &[f64], n: usize) -> Option<LagrangianError> {
    x.iter().position(|v| !v.is_finite()).map(|i| LagrangianError::NonFiniteAt { node: i % n, value: x[i] })
}

impl Workspace {
    fn resize(&mut self, len: usize) {
        for v in [&mut self.diag, &mut self.r, &mut self.y] {
            v.resize(len, 0.0);
        }
        self.ones.resize(len, 1.0);
    }

    /// The Jacobi diagonal at `u`; fails on a non-positive or non-finite entry.
    fn jacobi<const D: usize, L: Density<D>>(
        &mut self,
        ev: &Evaluator<D>,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        n: usize,
    ) -> Result<(), LagrangianError> {
        ev.velocity_diagonal(dens, u, rho, &mut self.diag);
        match self.diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            Some(i) => Err(LagrangianError::NonFiniteAt { node: i % n, value: self.diag[i] }),
            None => Ok(()),
        }
    }

    /// `x = H(u)⁻¹ rhs` (in `self.y` then `x`) by right-preconditioned GMRES; returns the
    /// Hessian–vector products used.
    #[allow(clippy::too_many_arguments)]
    fn linear<const D: usize, L: Density<D>>(
        &mut self,
        ev: &Evaluator<D>,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        rhs: &[f64],
        x: &mut [f64],
        rtol: f64,
        params: &NewtonKrylovParams,
    ) -> Result<usize, LagrangianError> {
        let diag = &self.diag;
        let mut scaled = vec![0.0; rhs.len()];
        let info = gmres(
            |v, out| {
                scaled.iter_mut().zip(v).zip(diag).for_each(|((s, a), d)| *s = a / d);
                ev.hessian_vector(dens, u, rho, &scaled, &[], Part::Velocity, out);
                Ok::<(), LagrangianError>(())
            },
            rhs,
            &self.ones,
            &mut self.y,
            GmresParams { rtol, restart: params.restart, max_matvecs: params.max_matvecs },
            &mut self.gmres,
        )?;
        if !info.converged {
            return Err(LagrangianError::NotConverged {
                iterations: info.matvecs,
                residual: info.relative_residual,
            });
        }
        x.iter_mut().zip(&self.y).zip(diag).for_each(|((xi, yi), d)| *xi = yi / d);
        Ok(info.matvecs)
    }
}

/// Solve $\partial L/\partial u\,(u, \rho) = b$ for `u` (holding a guess).
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    rho: &[f64],
    b: &[f64],
    u: &mut [f64],
    n: usize,
    params: &NewtonKrylovParams,
    ws: &mut Workspace,
) -> Result<NewtonKrylovInfo, LagrangianError> {
    ws.resize(b.len());
    let bnorm = norm(b);
    let mut info = NewtonKrylovInfo::default();
    let mut delta = vec![0.0; b.len()];
    loop {
        ev.gradient(dens, u, rho, Part::Velocity, &mut ws.r);
        if let Some(e) = non_finite(&ws.r, n) {
            return Err(e);
        }
        ws.r.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
        let rel = if bnorm > 0.0 { norm(&ws.r) / bnorm } else { norm(&ws.r) };
        info.residuals.push(rel);
        if rel <= params.tol {
            return Ok(info);
        }
        if info.newton >= params.max_newton {
            return Err(LagrangianError::NotConverged { iterations: info.newton, residual: rel });
        }
        ws.jacobi(ev, dens, u, rho, n)?;
        let r = std::mem::take(&mut ws.r);
        let used = ws.linear(ev, dens, u, rho, &r, &mut delta, rel.min(1e-2), params);
        ws.r = r;
        info.matvecs += used?;
        u.iter_mut().zip(&delta).for_each(|(ui, di)| *ui += di);
        info.newton += 1;
    }
}

/// `du = H(u)⁻¹ (db − ∂²L/∂u∂ρ · dρ)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn derivative<const D: usize, L: Density<D>>(
    ev: &Evaluator<D>,
    dens: &L,
    u: &[f64],
    rho: &[f64],
    db: &[f64],
    drho: &[f64],
    du: &mut [f64],
    n: usize,
    params: &NewtonKrylovParams,
    ws: &mut Workspace,
) -> Result<usize, LagrangianError> {
    ws.resize(db.len());
    let mut rhs = db.to_vec();
    if !drho.is_empty() {
        let zero = vec![0.0; db.len()];
        ev.hessian_vector(dens, u, rho, &zero, drho, Part::Velocity, &mut ws.r);
        rhs.iter_mut().zip(&ws.r).for_each(|(a, c)| *a -= c);
    }
    ws.jacobi(ev, dens, u, rho, n)?;
    ws.linear(ev, dens, u, rho, &rhs, du, params.linear_rtol, params)
}
