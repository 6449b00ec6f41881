//! Inexact landmark matching ($\sigma > 0$) by Levenberg–Marquardt on the Gauss–Newton model.
//!
//! With $r(P_0) = Q(T; P_0) - Y$, $A = \partial Q(T)/\partial P_0$ and the kernel matrix $K$
//! of the template ($E(P_0) = \tfrac12\,b\cdot u = \tfrac12 P_0^\top K P_0$ is quadratic in
//! $P_0$ for fixed $Q_0$, $K d = \[u(d)\]^P(Q_0)$ from [`Landmarks::energy`]):
//! $$J = \tfrac12 P_0^\top K P_0 + \frac{\lvert r\rvert^2}{2\sigma^2},\qquad
//!   g = \nabla J = K P_0 + \frac{A^\top r}{\sigma^2},\qquad H = K + \frac{A^\top A}{\sigma^2},$$
//! $H$ the Gauss–Newton Hessian (it drops $\sum_i r_i\nabla^2 Q_i/\sigma^2$); $g$ comes from the
//! adjoint sweep ([`Landmarks::evaluate`]), the quantity the convergence test reads.
//!
//! A step solves $(H + \lambda I)\,\delta = -g$; its predicted reduction is
//! $\mathrm{pred} = -g^\top\delta - \tfrac12\delta^\top H\delta = \tfrac12(\lambda\lvert\delta\rvert^2 - g^\top\delta)$
//! and $\rho = (J(P_0) - J(P_0 + \delta))/\mathrm{pred}$. The step is taken when
//! $\rho > \eta$, then $\lambda \leftarrow \lambda\max(\tfrac13, 1 - (2\rho - 1)^3)$, $\nu = 2$;
//! otherwise $\lambda \leftarrow \nu\lambda$, $\nu \leftarrow 2\nu$ (Nielsen's update).
//! $\lambda_0 = \tau\, g^\top H g / g^\top g$. Where $\mathrm{pred}$ is below the objective's
//! round-off ($\mathrm{pred} \le$ `noise` $\lvert J\rvert$) the reduction cannot be measured:
//! the step is then taken when it lowers $\lvert g\rvert_2$ without raising $J$ beyond that
//! round-off. It stops converged when $\lvert g\rvert_2 \le$ `gtol`, or not converged after
//! `max_iter` steps or `max_rejections` rejected trials in a row.
//!
//! **Dense or matrix-free.** Up to [`GaussNewtonParams::matrix_free_above`] unknowns
//! ($m = nD$) $A$ is assembled by one tangent sweep with $m$ directions per step, $K$ once by
//! $m$ energy evaluations, and the step solved by Cholesky of $H + \lambda I$: $O(m^2)$
//! memory, $m$ tangent directions per step. Above it the step is solved by conjugate
//! gradients on the products $Hv = Kv + A^\top(Av)/\sigma^2$ (one tangent sweep of one
//! direction, one reverse sweep with the cotangent $Av/\sigma^2$, one energy evaluation),
//! relative residual $\min(10^{-1}, \max(\lvert g\rvert/\lvert g_0\rvert,$ `cg_rtol`$))$,
//! at most `max_cg` products: $O(m)$ memory.

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use vpm::{FluidLagrangian, VpmDistribution};

use crate::history::{norm, CsvLog, IterHook, IterRow, MatchResult, Optimizer};
use crate::landmarks::{Evaluation, Landmarks, MatchError};

/// Parameters of [`Landmarks::gauss_newton`].
#[derive(Clone, Debug, PartialEq)]
pub struct GaussNewtonParams {
    /// Most accepted steps.
    pub max_iter: u64,
    /// Stop when $\lvert\nabla J\rvert_2 \le$ `gtol`.
    pub gtol: f64,
    /// Where to write the per-iteration CSV (none: rows are only returned).
    pub csv: Option<PathBuf>,
    /// Above this many unknowns the step is solved matrix-free by CG.
    pub matrix_free_above: usize,
    /// Smallest CG relative residual of a matrix-free step.
    pub cg_rtol: f64,
    /// Most Hessian products per matrix-free step.
    pub max_cg: usize,
    /// Smallest accepted ratio of actual to predicted reduction.
    pub eta: f64,
    /// $\tau$ of the initial damping.
    pub tau: f64,
    /// Relative round-off of $J$: predicted reductions below `noise` $\lvert J\rvert$ are
    /// judged by the gradient norm instead.
    pub noise: f64,
    /// Most rejected trial steps in a row.
    pub max_rejections: usize,
}

impl Default for GaussNewtonParams {
    fn default() -> Self {
        Self {
            max_iter: 200,
            gtol: 1e-6,
            csv: None,
            matrix_free_above: 256,
            cg_rtol: 1e-12,
            max_cg: 500,
            eta: 1e-4,
            tau: 1e-3,
            noise: 1e-12,
            max_rejections: 40,
        }
    }
}

impl GaussNewtonParams {
    fn validate(&self) -> Result<(), MatchError> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(self.gtol) && ok(self.cg_rtol) && ok(self.tau) && ok(self.noise)) || self.max_cg == 0 {
            return Err(MatchError::BadInput {
                reason: "gauss-newton: gtol, cg_rtol, tau and noise must be > 0 and max_cg >= 1".into(),
            });
        }
        if !(self.eta.is_finite() && (0.0..1.0).contains(&self.eta)) {
            return Err(MatchError::BadInput {
                reason: format!("gauss-newton: eta = {}: must be in [0, 1)", self.eta),
            });
        }
        Ok(())
    }
}

/// The current iterate: its evaluation and the Gauss–Newton model there.
struct Iterate {
    p: Vec<f64>,
    e: Evaluation,
    /// $H$ (dense mode).
    hess: Option<DMatrix<f64>>,
}

/// Rows, CSV and hook.
struct Log {
    csv: Option<CsvLog>,
    hook: Option<IterHook>,
    history: Vec<IterRow>,
    start: Instant,
}

impl Log {
    /// Log the row of `e`; `false`: the hook asks to stop.
    fn row(&mut self, iteration: u64, e: &Evaluation) -> Result<bool, MatchError> {
        let row = IterRow::of(iteration, e, self.start.elapsed().as_secs_f64());
        if let Some(w) = self.csv.as_mut() {
            w.write(&row)?;
        }
        let go_on = self.hook.as_mut().map_or(true, |h| h(&row));
        self.history.push(row);
        Ok(go_on)
    }
}

/// Counters of a run.
#[derive(Default)]
struct Counts {
    evaluations: usize,
    rejected: usize,
    directions: usize,
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Landmarks<D, L, X> {
    /// Minimise $J(P_0)$ from `p_init` by Levenberg–Marquardt (see the module docs), with
    /// `hook` called on every logged row.
    pub fn gauss_newton(
        &mut self,
        p_init: &[f64],
        params: &GaussNewtonParams,
        hook: Option<IterHook>,
    ) -> Result<MatchResult, MatchError> {
        self.check(p_init)?;
        params.validate()?;
        if self.sigma == 0.0 {
            return Err(MatchError::BadInput { reason: "sigma = 0: use Landmarks::shoot_exact".into() });
        }
        let csv = params.csv.as_deref().map(CsvLog::create).transpose()?;
        let mut log = Log { csv, hook, history: Vec::new(), start: Instant::now() };
        let dense = self.dim() <= params.matrix_free_above;
        let kernel = if dense { Some(self.kernel_matrix()?) } else { None };
        let mut n = Counts::default();
        let mut it = self.iterate(p_init.to_vec(), kernel.as_ref(), &mut n)?;
        let g0 = norm(&it.e.gradient);
        let mut go_on = log.row(0, &it.e)?;
        let mut lambda = params.tau * self.rayleigh(&it, &mut n)?;
        let (mut nu, mut iterations, mut in_a_row) = (2.0, 0u64, 0usize);
        let reason = loop {
            let gn = norm(&it.e.gradient);
            if !go_on {
                break format!("interrupted by the caller after iteration {iterations}");
            }
            if gn <= params.gtol {
                break format!("|grad J| = {gn:e} <= gtol = {:e}", params.gtol);
            }
            if iterations >= params.max_iter {
                break format!("max_iter = {} steps reached at |grad J| = {gn:e}", params.max_iter);
            }
            if in_a_row > params.max_rejections {
                break format!(
                    "{} trial steps in a row rejected (lambda = {lambda:e}): no step of the Gauss-Newton model lowers J at |grad J| = {gn:e}",
                    in_a_row - 1
                );
            }
            let rtol = (gn / g0).clamp(params.cg_rtol, 1e-1);
            match self.trial(&it, lambda, rtol, params, kernel.as_ref(), &mut n)? {
                Some((next, rho)) => {
                    it = next;
                    iterations += 1;
                    in_a_row = 0;
                    lambda *= rho.map_or(1.0 / 3.0, |r| (1.0 - (2.0 * r - 1.0).powi(3)).max(1.0 / 3.0));
                    nu = 2.0;
                    go_on = log.row(iterations, &it.e)?;
                }
                None => {
                    n.rejected += 1;
                    in_a_row += 1;
                    lambda *= nu;
                    nu *= 2.0;
                }
            }
        };
        let converged = norm(&it.e.gradient) <= params.gtol;
        let mode = if dense { "dense" } else { "matrix-free CG" };
        Ok(MatchResult {
            optimizer: Optimizer::GaussNewton,
            reason: format!("{reason} ({mode} steps, {} rejected)", n.rejected),
            p0: it.p,
            best: it.e,
            iterations,
            evaluations: n.evaluations,
            converged,
            grad_norm_initial: g0,
            restarts: n.rejected,
            tangent_directions: n.directions,
            wall_s: log.start.elapsed().as_secs_f64(),
            interrupted: !go_on,
            history: log.history,
        })
    }

    /// One trial step from `it` with damping `lambda`: the next iterate and $\rho$ (none in the
    /// round-off regime) when the step is taken, none when it is rejected.
    fn trial(
        &mut self,
        it: &Iterate,
        lambda: f64,
        rtol: f64,
        params: &GaussNewtonParams,
        kernel: Option<&DMatrix<f64>>,
        n: &mut Counts,
    ) -> Result<Option<(Iterate, Option<f64>)>, MatchError> {
        let g = &it.e.gradient;
        let delta = match &it.hess {
            Some(h) => {
                let m = g.len();
                let damped = h + DMatrix::<f64>::identity(m, m) * lambda;
                match damped.cholesky() {
                    Some(c) => c.solve(&DVector::from_iterator(m, g.iter().map(|v| -v))).as_slice().to_vec(),
                    None => return Ok(None),
                }
            }
            None => self.cg_step(it, lambda, rtol, params.max_cg, n)?,
        };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let pred = 0.5 * (lambda * dot(&delta, &delta) - dot(g, &delta));
        let p: Vec<f64> = it.p.iter().zip(&delta).map(|(a, d)| a + d).collect();
        let j = it.e.objective;
        let floor = params.noise * j.abs();
        // A trial whose shot fails (a step far too long) is rejected like one that raises J.
        let Ok(jt) = self.objective(&p) else { return Ok(None) };
        if pred > floor {
            let rho = (j - jt) / pred;
            if rho.is_nan() || rho <= params.eta {
                return Ok(None);
            }
            return Ok(Some((self.iterate(p, kernel, n)?, Some(rho))));
        }
        if jt > j + floor {
            return Ok(None);
        }
        let next = self.iterate(p, kernel, n)?;
        Ok((norm(&next.e.gradient) < norm(g)).then_some((next, None)))
    }

    /// The evaluation at `p` and, in dense mode, $H = K + A^\top A/\sigma^2$ there.
    fn iterate(
        &mut self,
        p: Vec<f64>,
        kernel: Option<&DMatrix<f64>>,
        n: &mut Counts,
    ) -> Result<Iterate, MatchError> {
        let e = self.evaluate(&p)?;
        n.evaluations += 1;
        let hess = match kernel {
            Some(k) => {
                let m = p.len();
                let dirs: Vec<Vec<f64>> = (0..m)
                    .map(|c| {
                        let mut d = vec![0.0; 2 * m];
                        d[m + c] = 1.0;
                        d
                    })
                    .collect();
                let t = self.shooting.tangent(&self.template, &p, self.dt, self.steps, &dirs)?;
                n.directions += m;
                // A[i][c] = ∂Q(T)_i / ∂P0_c: column c is the Q part of direction c.
                let a = DMatrix::from_fn(m, m, |i, c| t.dz[c][i]);
                Some(k + a.tr_mul(&a) / (self.sigma * self.sigma))
            }
            None => None,
        };
        Ok(Iterate { p, e, hess })
    }

    /// $K$, symmetrised (its columns $K e_c$ by energy evaluations).
    fn kernel_matrix(&mut self) -> Result<DMatrix<f64>, MatchError> {
        let m = self.dim();
        let mut k = DMatrix::zeros(m, m);
        for c in 0..m {
            let mut e = vec![0.0; m];
            e[c] = 1.0;
            let (_, kc) = self.energy(&e)?;
            k.set_column(c, &DVector::from_vec(kc));
        }
        Ok((&k + k.transpose()) * 0.5)
    }

    /// $g^\top H g / g^\top g$ at `it` (1 for a zero gradient).
    fn rayleigh(&mut self, it: &Iterate, n: &mut Counts) -> Result<f64, MatchError> {
        let g = &it.e.gradient;
        let gg: f64 = g.iter().map(|v| v * v).sum();
        if gg.is_nan() || gg <= 0.0 {
            return Ok(1.0);
        }
        let hg = match &it.hess {
            Some(h) => (h * DVector::from_column_slice(g)).as_slice().to_vec(),
            None => self.hess_vec(&it.p, g, n)?,
        };
        Ok(g.iter().zip(&hg).map(|(a, b)| a * b).sum::<f64>() / gg)
    }

    /// $Hv = Kv + A^\top(Av)/\sigma^2$ at `p`: one energy evaluation, one tangent sweep, one
    /// reverse sweep.
    fn hess_vec(&mut self, p: &[f64], v: &[f64], n: &mut Counts) -> Result<Vec<f64>, MatchError> {
        let m = p.len();
        let (_, mut out) = self.energy(v)?;
        let mut d = vec![0.0; 2 * m];
        d[m..].copy_from_slice(v);
        let t = self.shooting.tangent(&self.template, p, self.dt, self.steps, &[d])?;
        n.directions += 1;
        let w = 1.0 / (self.sigma * self.sigma);
        let av = &t.dz[0][..m];
        let cotangent = |_: &[f64], _: &[f64], dq: &mut [f64], _: &mut [f64]| {
            dq.iter_mut().zip(av).for_each(|(a, b)| *a = w * b);
            0.0
        };
        let at = self.shooting.gradient(&self.template, p, self.dt, self.steps, cotangent)?;
        out.iter_mut().zip(&at.dp0).for_each(|(a, b)| *a += b);
        Ok(out)
    }

    /// $(H + \lambda I)\delta = -g$ by CG from $\delta = 0$ to relative residual `rtol`.
    fn cg_step(
        &mut self,
        it: &Iterate,
        lambda: f64,
        rtol: f64,
        max_cg: usize,
        n: &mut Counts,
    ) -> Result<Vec<f64>, MatchError> {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut r: Vec<f64> = it.e.gradient.iter().map(|v| -v).collect();
        let mut x = vec![0.0; r.len()];
        let mut d = r.clone();
        let (b2, mut rr) = (dot(&r, &r), dot(&r, &r));
        for _ in 0..max_cg {
            if rr <= rtol * rtol * b2 {
                break;
            }
            let mut hd = self.hess_vec(&it.p, &d, n)?;
            hd.iter_mut().zip(&d).for_each(|(a, b)| *a += lambda * b);
            let alpha = rr / dot(&d, &hd);
            x.iter_mut().zip(&d).for_each(|(a, b)| *a += alpha * b);
            r.iter_mut().zip(&hd).for_each(|(a, b)| *a -= alpha * b);
            let rr_new = dot(&r, &r);
            let beta = rr_new / rr;
            rr = rr_new;
            d.iter_mut().zip(&r).for_each(|(a, b)| *a = b + beta * *a);
        }
        Ok(x)
    }
}
