//! The hand-derived stages (`Left`, `Right`, `Midpoint` of a Lagrangian without density,
//! `src/stage/`). Where some particles carry no momentum they are split off as passive
//! tracers ([`TracerSplit`]): the implicit solve runs on the carriers only, and the tracers
//! then move in the carriers' grid velocity (explicitly for `Left`, by their own small
//! implicit position update for `Right` and `Midpoint`).

use super::{solve_predicted, Integrator};
use crate::distribution::VpmDistribution;
use crate::lagrangian::FluidLagrangian;
use crate::scheme::ConstraintSample;
use crate::solver::{MapError, SolveError, SolveInfo};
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
        if !matches!(sample, ConstraintSample::Custom(_)) && self.tracers.select(&state.p) {
            // Zero-momentum particles are passive tracers: solve for the others only.
            return match sample {
                ConstraintSample::Left => self.left_with_tracers(index, tau, state),
                _ => self.implicit_with_tracers(
                    index,
                    matches!(sample, ConstraintSample::Midpoint),
                    tau,
                    state,
                ),
            };
        }
        let ParticleState { q, p, j, .. } = state;
        let n = q.len();
        let kind = self.solver.kind;
        let map_err = |error: MapError| SolveError::Map { solver: kind, iterations: 0, error };
        let (lag, dist, buf, ws) =
            (&mut self.lagrangian, &mut self.distribution, &mut self.buf, &mut self.ws);
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        let (params, history, own) = (&self.solver, &mut self.history, &mut self.own_guess);
        match sample {
            ConstraintSample::Left => {
                ws.x.resize(n, 0.0);
                let mut st = LeftStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut());
                Ok(info)
            }
            ConstraintSample::Right => {
                ws.x.resize(n, 0.0);
                let mut st = RightStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut()).map_err(map_err)?;
                Ok(info)
            }
            ConstraintSample::Midpoint => {
                ws.x.resize(2 * n, 0.0);
                let mut st = MidpointStage { lag, dist, q0: q, p0: p, tau, buf };
                st.prepare(&mut ws.x);
                let info = solve_predicted(&mut st, params, ws, history, own, index, tau)?;
                st.finish(&ws.gx, qn, pn, j.as_deref_mut()).map_err(map_err)?;
                Ok(info)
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
        let (lag, dist, buf, ws) =
            (&mut self.lagrangian, &mut self.distribution, &mut self.buf, &mut self.ws);
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        let (params, history, own) = (&self.solver, &mut self.history, &mut self.own_guess);
        let tr = &mut self.tracers;
        tr.compact(q, p, j.as_deref());
        ws.x.resize(tr.q.len(), 0.0);
        let tracked = j.is_some();
        let TracerSplit { active, q: qa, p: pa, q_next: qa_next, p_next: pa_next, j: ja, .. } = &mut *tr;
        let mut st = LeftStage { lag, dist, q0: qa, p0: pa, tau, buf };
        st.prepare(&mut ws.x);
        let info = solve_predicted(&mut st, params, ws, history, own, index, tau)
            .map_err(|e| original_indices(active, e))?;
        st.finish(&ws.gx, qa_next, pa_next, tracked.then_some(ja.as_mut_slice()));
        tr.expand(qn, pn, j.as_deref_mut());
        tr.advect(dist, &buf.u, tau, q, p, qn, pn, j.as_deref_mut());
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
        let kind = self.solver.kind;
        let map_err = |error: MapError| SolveError::Map { solver: kind, iterations: 0, error };
        let (lag, dist, buf, ws) =
            (&mut self.lagrangian, &mut self.distribution, &mut self.buf, &mut self.ws);
        let (qn, pn) = (&mut self.q_next, &mut self.p_next);
        let (params, history, own) = (&self.solver, &mut self.history, &mut self.own_guess);
        let tr = &mut self.tracers;
        tr.compact(q, p, j.as_deref());
        let na = tr.q.len();
        ws.x.resize(if midpoint { 2 * na } else { na }, 0.0);
        let tracked = j.is_some();
        let TracerSplit { active, q: qa, p: pa, q_next: qa_next, p_next: pa_next, j: ja, .. } = &mut *tr;
        let ja = tracked.then_some(ja.as_mut_slice());
        let info = if midpoint {
            let mut st = MidpointStage { lag, dist, q0: qa, p0: pa, tau, buf };
            st.prepare(&mut ws.x);
            let info = solve_predicted(&mut st, params, ws, history, own, index, tau)
                .map_err(|e| original_indices(active, e))?;
            st.finish(&ws.gx, qa_next, pa_next, ja).map_err(map_err)?;
            info
        } else {
            let mut st = RightStage { lag, dist, q0: qa, p0: pa, tau, buf };
            st.prepare(&mut ws.x);
            let info = solve_predicted(&mut st, params, ws, history, own, index, tau)
                .map_err(|e| original_indices(active, e))?;
            st.finish(&ws.gx, qa_next, pa_next, ja).map_err(map_err)?;
            info
        };
        if self.records.is_some() {
            self.last_pi.clear();
            self.last_pi.resize(n, 0.0);
            let pi_a = if midpoint { &ws.gx[na..] } else { &pa[..] };
            for (i, &beta) in active.iter().enumerate() {
                self.last_pi[beta * D..beta * D + D].copy_from_slice(&pi_a[i * D..i * D + D]);
            }
        }
        // The tracers first: their update may fail, and must then leave the state (J
        // included) untouched; writing the solved active particles cannot fail.
        let theta = if midpoint { 0.5 } else { 1.0 };
        let h = dist.grid().min_spacing();
        tr.advect_implicit(
            dist,
            &buf.u,
            tau,
            theta,
            (params.tol, params.max_iter, h),
            q,
            p,
            qn,
            pn,
            j.as_deref_mut(),
        )
        .map_err(|(iterations, residual)| SolveError::NotConverged {
            solver: kind,
            iterations,
            residual,
        })?;
        tr.expand(qn, pn, j.as_deref_mut());
        Ok(info)
    }
}
