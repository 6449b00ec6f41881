//! The inverse Legendre map of a non-quadratic density: Newton–Krylov on the grid.
//!
//! Solve $G(u) = \partial L/\partial u\,(u, \rho) - b = 0$ at fixed $\rho$ by Newton,
//! $$H(u^i)\,\delta = b - \partial L/\partial u\,(u^i), \qquad u^{i+1} = u^i + \delta,\qquad H = \partial^2L/\partial u^2,$$
//! each linear system by GMRES ([`crate::linalg::gmres`]) on the Hessian–vector products of
//! the density (point Hessians computed once per iterate, `hessian`),
//! right-preconditioned by
//! - [`Preconditioner::RestCirculant`]: the circulant $H_0 = \partial^2 L/\partial u^2$ at
//!   $u = 0$, $\rho = 1$ (for the quartic H¹ model $M + \alpha^2K$), solved by FFT, when
//!   that Hessian is a constant-coefficient circulant; the Jacobi diagonal otherwise;
//! - [`Preconditioner::Jacobi`]: the diagonal of $H(u^i)$.
//!
//! The linear tolerance follows the residual, $\eta_i = \min(10^{-2}, \lVert G(u^i)\rVert/\lVert b\rVert)$,
//! so the outer iteration converges quadratically. It stops when
//! $\lVert G\rVert_2 \le$ `tol` $\lVert b\rVert_2$; not reaching that in `max_newton`
//! iterations (or a linear solve that stalls, or iterates that turn non-finite after a
//! finite guess) is [`LagrangianError::NotConvergedAt`] with the residual reached and the
//! grid node of its largest entry; a non-finite gradient at the guess is
//! [`LagrangianError::NonFiniteAt`] with the node and the value.
//! The derivative $\delta u = H^{-1}(\delta b - \partial^2_{u\rho}L\,\delta\rho)$ is one more
//! preconditioned GMRES solve, to `linear_rtol`.

use super::eval::{Evaluator, Part};
use super::hessian::PointHessians;
use super::Density;
use crate::grid::GridField;
use crate::lagrangian::LagrangianError;
use crate::linalg::circulant::CirculantOperator;
use crate::linalg::gmres::{gmres, GmresParams, GmresWorkspace};

/// The right preconditioner of the Newton–Krylov linear solves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Preconditioner {
    /// The circulant Hessian at rest by FFT where there is one, else Jacobi.
    #[default]
    RestCirculant,
    /// The diagonal of the Hessian.
    Jacobi,
}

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
    /// The preconditioner.
    pub preconditioner: Preconditioner,
}

impl Default for NewtonKrylovParams {
    fn default() -> Self {
        Self {
            tol: 1e-13,
            max_newton: 30,
            restart: 40,
            max_matvecs: 400,
            linear_rtol: 1e-13,
            preconditioner: Preconditioner::RestCirculant,
        }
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
#[derive(Clone, Debug)]
pub(crate) struct Workspace<const D: usize> {
    gmres: GmresWorkspace,
    diag: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    ones: Vec<f64>,
    delta: Vec<f64>,
    rhs: Vec<f64>,
    pv: GridField<D>,
    ps: GridField<D>,
}

impl<const D: usize> Workspace<D> {
    pub(crate) fn new(nodes: usize) -> Self {
        let z = || vec![0.0; D * nodes];
        Self {
            gmres: GmresWorkspace::default(),
            diag: z(),
            r: z(),
            y: z(),
            ones: vec![1.0; D * nodes],
            delta: z(),
            rhs: z(),
            pv: GridField::zeros(nodes),
            ps: GridField::zeros(nodes),
        }
    }
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The node of the largest entry of a `D × n` residual, and its magnitude.
fn worst(r: &[f64], n: usize) -> (usize, f64) {
    let i = (0..r.len()).max_by(|&i, &j| r[i].abs().total_cmp(&r[j].abs())).unwrap_or(0);
    (i % n, r.get(i).map_or(0.0, |x| x.abs()))
}

fn non_finite_at((node, value): (usize, f64)) -> LagrangianError {
    LagrangianError::NonFiniteAt { node, value }
}

/// First node of a non-finite entry of a `D × n` field.
fn non_finite(x: &[f64], n: usize) -> Option<LagrangianError> {
    x.iter().position(|v| !v.is_finite()).map(|i| LagrangianError::NonFiniteAt { node: i % n, value: x[i] })
}

/// The density, its evaluator, the point Hessians and the circulant preconditioner.
pub(crate) struct Solver<'a, const D: usize, L> {
    pub ev: &'a Evaluator<D>,
    pub dens: &'a L,
    pub hess: &'a mut PointHessians,
    pub pre: Option<&'a mut CirculantOperator<D>>,
    pub params: &'a NewtonKrylovParams,
}

impl<'a, const D: usize, L: Density<D>> Solver<'a, D, L> {
    /// The Jacobi diagonal at the cached state; fails on a non-positive or non-finite entry.
    fn jacobi(&mut self, ws: &mut Workspace<D>) -> Result<(), LagrangianError> {
        self.hess.velocity_diagonal(self.ev, &mut ws.diag);
        match ws.diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            Some(i) => Err(LagrangianError::NonFiniteAt { node: i % self.ev.nodes, value: ws.diag[i] }),
            None => Ok(()),
        }
    }

    /// `x = H⁻¹ rhs` at the cached state by right-preconditioned GMRES; returns the
    /// Hessian–vector products used.
    fn linear(
        &mut self,
        ws: &mut Workspace<D>,
        rhs: &[f64],
        x: &mut [f64],
        rtol: f64,
    ) -> Result<usize, LagrangianError> {
        if self.pre.is_none() {
            self.jacobi(ws)?;
        }
        let (ev, hess, p) = (self.ev, &*self.hess, self.params);
        let Workspace { gmres: gw, diag, y, ones, pv, ps, .. } = ws;
        let mut pre = self.pre.as_deref_mut();
        let info = gmres(
            |v, out| {
                match pre.as_deref_mut() {
                    Some(op) => {
                        pv.as_mut_slice().copy_from_slice(v);
                        op.solve(pv, ps);
                    }
                    None => ps
                        .as_mut_slice()
                        .iter_mut()
                        .zip(v)
                        .zip(diag.iter())
                        .for_each(|((s, a), d)| *s = a / d),
                }
                hess.product(ev, ps.as_slice(), &[], Part::Velocity, out);
                Ok::<(), LagrangianError>(())
            },
            rhs,
            ones,
            y,
            GmresParams { rtol, restart: p.restart, max_matvecs: p.max_matvecs },
            gw,
        )?;
        if !info.converged {
            return Err(LagrangianError::NotConverged {
                iterations: info.matvecs,
                residual: info.relative_residual,
            });
        }
        match pre {
            Some(op) => {
                pv.as_mut_slice().copy_from_slice(y);
                op.solve(pv, ps);
                x.copy_from_slice(ps.as_slice());
            }
            None => x.iter_mut().zip(y.iter()).zip(diag.iter()).for_each(|((xi, yi), d)| *xi = yi / d),
        }
        Ok(info.matvecs)
    }

    /// Solve $\partial L/\partial u\,(u, \rho) = b$ for `u` (holding a guess).
    pub(crate) fn solve(
        &mut self,
        rho: &[f64],
        b: &[f64],
        u: &mut [f64],
        ws: &mut Workspace<D>,
    ) -> Result<NewtonKrylovInfo, LagrangianError> {
        let n = self.ev.nodes;
        let bnorm = norm(b);
        let mut info = NewtonKrylovInfo::default();
        let mut last = (f64::NAN, (0, f64::NAN));
        loop {
            self.ev.gradient(self.dens, u, rho, Part::Velocity, &mut ws.r);
            if let Some(e) = non_finite(&ws.r, n) {
                return Err(match info.newton {
                    0 => e,
                    // The guess was finite: the Newton iterates left the density's domain.
                    iterations => {
                        let (residual, (node, value)) = last;
                        LagrangianError::NotConvergedAt { iterations, residual, node, value }
                    }
                });
            }
            ws.r.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
            let rel = if bnorm > 0.0 { norm(&ws.r) / bnorm } else { norm(&ws.r) };
            info.residuals.push(rel);
            if rel <= self.params.tol {
                return Ok(info);
            }
            let (node, value) = worst(&ws.r, n);
            let not_converged =
                |iterations| LagrangianError::NotConvergedAt { iterations, residual: rel, node, value };
            if info.newton >= self.params.max_newton {
                return Err(not_converged(info.newton));
            }
            last = (rel, (node, value));
            self.hess.ensure(self.ev, self.dens, u, rho).map_err(non_finite_at)?;
            let (r, mut delta) = (std::mem::take(&mut ws.r), std::mem::take(&mut ws.delta));
            let used = self.linear(ws, &r, &mut delta, rel.min(1e-2));
            if used.is_ok() {
                u.iter_mut().zip(&delta).for_each(|(ui, di)| *ui += di);
            }
            (ws.r, ws.delta) = (r, delta);
            info.matvecs += match used {
                // The linear solve stalled: the Newton iteration stops at this residual.
                Err(LagrangianError::NotConverged { .. }) => return Err(not_converged(info.newton)),
                other => other?,
            };
            info.newton += 1;
        }
    }

    /// `du = H(u)⁻¹ (db − ∂²L/∂u∂ρ · dρ)`.
    pub(crate) fn derivative(
        &mut self,
        u: &[f64],
        rho: &[f64],
        db: &[f64],
        drho: &[f64],
        du: &mut [f64],
        ws: &mut Workspace<D>,
    ) -> Result<usize, LagrangianError> {
        self.hess.ensure(self.ev, self.dens, u, rho).map_err(non_finite_at)?;
        let mut rhs = std::mem::take(&mut ws.rhs);
        rhs.copy_from_slice(db);
        if !drho.is_empty() {
            ws.r.iter_mut().for_each(|x| *x = 0.0);
            let zero = std::mem::take(&mut ws.r);
            self.hess.product(self.ev, &zero, drho, Part::Velocity, &mut ws.delta);
            ws.r = zero;
            rhs.iter_mut().zip(&ws.delta).for_each(|(a, c)| *a -= c);
        }
        let out = self.linear(ws, &rhs, du, self.params.linear_rtol);
        ws.rhs = rhs;
        out
    }
}
