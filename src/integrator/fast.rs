//! The hand-derived stages (`Left`, `Right`, `Midpoint` of a Lagrangian without density,
//! `src/stage/`). Where some particles carry no momentum they are split off as passive
//! tracers ([`TracerSplit`]): the implicit solve runs on the carriers only, and the tracers
//! then move in the carriers' grid velocity (explicitly for `Left`, by their own small
//! implicit position update for `Right` and `Midpoint`).

use super::{Integrator, StageSolver};
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::scheme::ConstraintSample;
use crate::solver::{SolveError, SolveInfo};
use crate::stage::{original_indices, LeftStage, MidpointStage, RightStage, TracerSplit};
use crate::state::ParticleState;

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Integrator<D, L, X> {
    /// A hand-derived stage into `q_next`, `p_next` (and J in place).
    pub(super) fn fast_stage(
        &mut self,
        index: usize,
        sample: &ConstraintSample,
        tau: f64,
        state: &mut ParticleState<D>,
    ) -> Result<SolveInfo, SolveError> {
        let midpoint = matches!(sample, ConstraintSample::Midpoint);
        // With the near field every particle feels the carriers' exact kernel: no split.
        let plain = self.near.is_none() && !matches!(sample, ConstraintSample::Custom(_));
        if plain && self.tracers.select(&state.p, &mut self.p_next) {
            // Zero-momentum particles are passive tracers: solve for the others only.
            return match sample {
                ConstraintSample::Left => self.left_with_tracers(index, tau, state),
                _ => self.implicit_with_tracers(index, midpoint, tau, state),
            };
        }
        let ParticleState { q, p, j, .. } = state;
        let (lag, dist, buf) = (&mut self.lagrangian, &mut self.distribution, &mut self.buf);
        let (qn, pn, j) = (&mut self.q_next, &mut self.p_next, j.as_deref_mut());
        let mut solver = StageSolver {
            params: &self.solver,
            ws: &mut self.ws,
            history: &mut self.history,
            own: &mut self.own_guess,
        };
        let at = (index, tau);
        match sample {
            ConstraintSample::Left => {
                let near = self.near.as_mut();
                solver.run(&mut LeftStage { lag, dist, q0: q, p0: p, tau, buf, near }, at, qn, pn, j)
            }
            ConstraintSample::Right => {
                solver.run(&mut RightStage { lag, dist, q0: q, p0: p, tau, buf }, at, qn, pn, j)
            }
            ConstraintSample::Midpoint => {
                solver.run(&mut MidpointStage { lag, dist, q0: q, p0: p, tau, buf }, at, qn, pn, j)
            }
            ConstraintSample::Custom(_) => unreachable!("custom φ maps run the generic stage"),
        }
    }

    /// `Left` with the tracers split off: the carriers' implicit solve, then every tracer
    /// moved by the carriers' grid velocity, $Q' = Q + \tau [u]^P(Q)$.
    fn left_with_tracers(
        &mut self,
        index: usize,
        tau: f64,
        state: &mut ParticleState<D>,
    ) -> Result<SolveInfo, SolveError> {
        let ParticleState { q, p, j, .. } = state;
        let (lag, dist, buf) = (&mut self.lagrangian, &mut self.distribution, &mut self.buf);
        let mut solver = StageSolver {
            params: &self.solver,
            ws: &mut self.ws,
            history: &mut self.history,
            own: &mut self.own_guess,
        };
        let tr = &mut self.tracers;
        tr.compact(q, p, j.as_deref());
        let tracked = j.is_some();
        let TracerSplit { active, q: qa, p: pa, q_next: qa_next, p_next: pa_next, j: ja, .. } = &mut *tr;
        let mut st = LeftStage { lag, dist, q0: qa, p0: pa, tau, buf, near: None };
        let info = solver
            .run(&mut st, (index, tau), qa_next, pa_next, tracked.then_some(ja.as_mut_slice()))
            .map_err(|e| original_indices(active, e))?;
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        tr.expand(qn, pn, j.as_deref_mut());
        tr.advect(dist, &buf.u, tau, q, qn, j.as_deref_mut());
        Ok(info)
    }

    /// `Right` or `Midpoint` with the tracers split off: the carriers' implicit solve, then
    /// each tracer's own implicit position update in the carriers' grid velocity.
    fn implicit_with_tracers(
        &mut self,
        index: usize,
        midpoint: bool,
        tau: f64,
        state: &mut ParticleState<D>,
    ) -> Result<SolveInfo, SolveError> {
        let ParticleState { q, p, j, .. } = state;
        let n = q.len();
        let (lag, dist, buf) = (&mut self.lagrangian, &mut self.distribution, &mut self.buf);
        let (params, ws) = (&self.solver, &mut self.ws);
        let mut solver = StageSolver { params, ws, history: &mut self.history, own: &mut self.own_guess };
        let tr = &mut self.tracers;
        tr.compact(q, p, j.as_deref());
        let na = tr.q.len();
        let tracked = j.is_some();
        let TracerSplit { active, q: qa, p: pa, q_next: qa_next, p_next: pa_next, j: ja, .. } = &mut *tr;
        let (at, ja) = ((index, tau), tracked.then_some(ja.as_mut_slice()));
        let info = if midpoint {
            solver.run(&mut MidpointStage { lag, dist, q0: qa, p0: pa, tau, buf }, at, qa_next, pa_next, ja)
        } else {
            solver.run(&mut RightStage { lag, dist, q0: qa, p0: pa, tau, buf }, at, qa_next, pa_next, ja)
        }
        .map_err(|e| original_indices(active, e))?;
        if self.records.is_some() {
            self.last_pi.clear();
            self.last_pi.resize(n, 0.0);
            let pi_a = if midpoint { &self.ws.gx[na..] } else { &pa[..] };
            for (i, beta) in active.iter().map(|&b| b as usize).enumerate() {
                self.last_pi[beta * D..beta * D + D].copy_from_slice(&pi_a[i * D..i * D + D]);
            }
        }
        // The tracers first: their update may fail, and must then leave the state (J
        // included) untouched; writing the solved active particles cannot fail.
        let theta = if midpoint { 0.5 } else { 1.0 };
        let h = dist.grid().min_spacing();
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        let (tol, max_iter, kind) = (self.solver.tol, self.solver.max_iter, self.solver.kind);
        tr.advect_implicit(dist, &buf.u, tau, theta, (tol, max_iter, h), q, qn, j.as_deref_mut()).map_err(
            |(iterations, residual)| SolveError::NotConverged { solver: kind, iterations, residual },
        )?;
        tr.expand(qn, pn, j.as_deref_mut());
        Ok(info)
    }
}
