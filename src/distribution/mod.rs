//! Nonholonomic distributions of VPM type: how grid velocities move particles.
//!
//! A VPM distribution restricts particle velocities to $\dot Q_\beta = \[u\]^P_\beta =
//! \sum_k u_k \psi_k(Q_\beta)$ (eq 3). Its adjoint spreads particle vectors onto the grid,
//! $\[c\]^G_k = \sum_\beta c_\beta \psi_k(Q_\beta)$ (eq 9, the left momentum map). The schemes
//! also need the velocity gradient at particles $A_\beta = \sum_k u_k \otimes \nabla\psi_k(Q_\beta)$,
//! $A_{ij} = \partial u_i / \partial x_j$, and, for Newton, the derivatives of these maps with
//! respect to particle positions.
//!
//! Particle arrays are flat: vectors are `n_p * D` (`q[β*D + a]`), matrices are
//! `n_p * D * D`, row-major per particle (`a[β*D*D + i*D + j]` = $A_{ij}$).

mod bspline;
mod kernels;
mod kernels2d;
mod locate;
mod padded;

pub use bspline::BSplineDistribution;

use crate::grid::{Grid, GridField};

/// The operations a time integrator needs from a particle–grid distribution.
///
/// `locate` fixes the particle positions; every other method uses the positions of the last
/// `locate`. Spreading methods overwrite their output grid field.
pub trait VpmDistribution<const D: usize>: Send + Sync {
    /// The grid the distribution maps to.
    fn grid(&self) -> &Grid<D>;
    /// Number of particles of the last `locate`.
    fn particles(&self) -> usize;
    /// Compute the stencils of particles at positions `q` (`n_p * D`).
    fn locate(&mut self, q: &[f64]);
    /// $b_k = \sum_\beta c_\beta \psi_k(Q_\beta)$.
    fn spread(&mut self, c: &[f64], b: &mut GridField<D>);
    /// $b_k = \sum_\beta c_\beta\, (\nabla\psi_k(Q_\beta) \cdot \delta q_\beta)$: the derivative of
    /// [`spread`](Self::spread) with respect to the positions, in direction `dq`.
    fn spread_position_derivative(&mut self, c: &[f64], dq: &[f64], b: &mut GridField<D>);
    /// $v_\beta = \[u\]^P_\beta$ (optional) and $A_\beta$ (optional) at every particle.
    fn gather(&mut self, u: &GridField<D>, v: Option<&mut [f64]>, a: Option<&mut [f64]>);
    /// $v = \[u\]^P$ and optionally $A$ at the positions `q` (`n D`), without changing the
    /// located particles of the last [`locate`](Self::locate) (passive tracers, probes).
    /// The default locates `q` and gathers, which *does* replace them; distributions
    /// override it with a pass that stores nothing.
    fn interpolate(&mut self, u: &GridField<D>, q: &[f64], v: &mut [f64], a: Option<&mut [f64]>) {
        self.locate(q);
        self.gather(u, Some(v), a);
    }
    /// $\delta A_\beta = \sum_k u_k \otimes (\nabla\nabla\psi_k(Q_\beta)\, \delta q_\beta)$: the
    /// derivative of the velocity gradient with respect to the positions.
    fn gradient_position_derivative(&mut self, u: &GridField<D>, dq: &[f64], da: &mut [f64]);
    /// Fused pass: at each particle compute $v_\beta = \[u\]^P_\beta$ and $A_\beta$, let
    /// `f(β, v_β, A_β, c_β, e_β)` write a new particle vector $c_\beta$ (a `D`-slice of `c`)
    /// and per-particle extras $e_\beta$ (an `extra_stride`-slice of `extra`; stride 0 with an
    /// empty `extra` for none), then spread the new `c` into `b`. One sweep over the stencils
    /// instead of three.
    fn gradient_map_spread<F>(
        &mut self,
        u: &GridField<D>,
        f: F,
        c: &mut [f64],
        extra: &mut [f64],
        extra_stride: usize,
        b: &mut GridField<D>,
    ) where
        F: Fn(usize, &[f64], &[f64], &mut [f64], &mut [f64]) + Sync;
}
