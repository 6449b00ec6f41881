//! What the integrator reports about a state without stepping it: the grid momentum
//! $b = \[P\]^G$, the velocity $u$, the density $\rho = \[m\]^G / V$ and the Hamiltonian
//! $H = \langle b, u \rangle - L(u, \rho)$ (eq 11).

use super::Integrator;
use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::lagrangian::{FluidLagrangian, LagrangianError};
use crate::state::ParticleState;

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Integrator<D, L, X> {
    /// Grid momentum $b = \[P\]^G$ and velocity $u$ of a state (into internal buffers).
    pub fn grid_fields(
        &mut self,
        state: &ParticleState<D>,
    ) -> Result<(&GridField<D>, &GridField<D>), LagrangianError> {
        let (b, u, _) = self.grid_state(state)?;
        Ok((b, u))
    }

    /// $b$, $u$ and the grid density $\rho$ of a state (into internal buffers; $\rho$ is
    /// empty when the Lagrangian does not use it or the state has no masses).
    pub fn grid_state(
        &mut self,
        state: &ParticleState<D>,
    ) -> Result<(&GridField<D>, &GridField<D>, &[f64]), LagrangianError> {
        if self.lagrangian.uses_density() && state.has_mass() {
            self.distribution.locate(&state.q);
            self.locate_density(state);
            self.distribution.spread(&state.p, &mut self.b);
        } else {
            // Zero-momentum particles add nothing to b: spread the others only (a tracer
            // scene then stores the stencils of its carriers alone, as its steps do).
            let (cq, cp) = &mut self.carriers;
            cq.clear();
            cp.clear();
            for (qb, pb) in state.q.chunks_exact(D).zip(state.p.chunks_exact(D)) {
                if pb.iter().any(|&x| x != 0.0) {
                    cq.extend_from_slice(qb);
                    cp.extend_from_slice(pb);
                }
            }
            self.distribution.locate(cq);
            self.rho.clear();
            self.distribution.spread(cp, &mut self.b);
        }
        self.lagrangian.velocity(&self.b, &self.rho, &mut self.u)?;
        Ok((&self.b, &self.u, &self.rho))
    }

    /// $b$, $u$ and $\rho$ as the last [`grid_state`](Self::grid_state),
    /// [`grid_fields`](Self::grid_fields) or [`energy`](Self::energy) left them, without
    /// recomputing: for a caller that writes several outputs of the state it just asked
    /// about (and so needs no copy of its own). A step may overwrite them.
    pub fn last_grid_state(&self) -> (&GridField<D>, &GridField<D>, &[f64]) {
        (&self.b, &self.u, &self.rho)
    }

    /// The grid density $\rho = \[m\]^G/V$ of a state (empty when the Lagrangian does not use
    /// it or the state has no masses).
    pub fn grid_density(&mut self, state: &ParticleState<D>) -> &[f64] {
        self.distribution.locate(&state.q);
        self.locate_density(state);
        &self.rho
    }

    /// $\rho$ at the located positions of `state`, into `self.rho`.
    fn locate_density(&mut self, state: &ParticleState<D>) {
        self.rho.clear();
        if self.lagrangian.uses_density() && state.has_mass() {
            let m = state.m.as_deref().unwrap_or(&[]);
            self.rho.resize(self.lagrangian.grid().nodes(), 0.0);
            self.distribution.spread_scalar(m, &mut self.rho);
            let vol = self.lagrangian.grid().cell_volume();
            self.rho.iter_mut().for_each(|r| *r /= vol);
        }
    }

    /// The Hamiltonian $H(Q, P) = \langle b, u \rangle - L(u, \rho)$ (eq 11), plus the near
    /// field's $\tfrac12\sum_{a,b} P_a\cdot P_b\,\delta K(Q_a, Q_b)$ when one is set.
    pub fn energy(&mut self, state: &ParticleState<D>) -> Result<f64, LagrangianError> {
        self.grid_fields(state)?;
        let mesh = self.lagrangian.energy(&self.b, &self.u, &self.rho);
        Ok(mesh + self.near_energy(state))
    }

    /// The near field's part of the Hamiltonian, $\tfrac12\sum_{a,b} P_a\cdot P_b\,\delta K(Q_a,
    /// Q_b)$ (0 without one): what a caller that forms the mesh part from
    /// [`grid_state`](Self::grid_state) adds to get [`energy`](Self::energy).
    pub fn near_energy(&mut self, state: &ParticleState<D>) -> f64 {
        match self.near.as_mut() {
            Some(near) => {
                near.prepare(&state.q);
                near.energy(&state.p)
            }
            None => 0.0,
        }
    }
}
