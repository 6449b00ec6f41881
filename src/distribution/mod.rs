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
mod kernels3d;
mod locate;
mod padded;
mod passive;

pub use bspline::{BSplineDistribution, GridTooSmall};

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
    /// Passive points moved by the frozen velocity `u`: $Q'_\beta = Q_\beta + \tau\,\[u\]^P(Q_\beta)$
    /// for the particles `idx` (ascending; `u32` so that a tracer list costs 4 bytes per
    /// tracer) of `q` into `q_next` (both `n D`; the other
    /// entries of `q_next` are not touched), without changing the located particles. The
    /// default copies the points and [`interpolate`](Self::interpolate)s them; distributions
    /// override it with one pass that reads `q` and writes `q_next` (bit for bit the same).
    fn advect_points(&mut self, u: &GridField<D>, tau: f64, idx: &[u32], q: &[f64], q_next: &mut [f64]) {
        // In chunks, so that the copies stay bounded.
        for chunk in idx.chunks(1 << 16) {
            let mut pts = Vec::with_capacity(chunk.len() * D);
            for b in chunk.iter().map(|&b| b as usize) {
                pts.extend_from_slice(&q[b * D..b * D + D]);
            }
            let mut v = vec![0.0; pts.len()];
            self.interpolate(u, &pts, &mut v, None);
            for (vb, b) in v.chunks_exact(D).zip(chunk.iter().map(|&b| b as usize)) {
                for a in 0..D {
                    q_next[b * D + a] = q[b * D + a] + tau * vb[a];
                }
            }
        }
    }
    /// $\delta A_\beta = \sum_k u_k \otimes (\nabla\nabla\psi_k(Q_\beta)\, \delta q_\beta)$: the
    /// derivative of the velocity gradient with respect to the positions.
    fn gradient_position_derivative(&mut self, u: &GridField<D>, dq: &[f64], da: &mut [f64]);
    /// Scalar spread $\rho_k = \sum_\beta c_\beta \psi_k(Q_\beta)$ (`c`: one per particle;
    /// `out`: one per node), e.g. the grid mass $\[m\]^G$. The default spreads the vector
    /// $(c_\beta, 0, \dots)$ with [`spread`](Self::spread).
    fn spread_scalar(&mut self, c: &[f64], out: &mut [f64]) {
        let field = scalar_as_vectors::<D>(c);
        let mut b_field = GridField::<D>::zeros(out.len());
        self.spread(&field, &mut b_field);
        out.copy_from_slice(b_field.component(0));
    }
    /// Its derivative with respect to the positions in direction `dq`:
    /// $\sum_\beta c_\beta (\nabla\psi_k(Q_\beta)\cdot\delta q_\beta)$.
    fn spread_scalar_position_derivative(&mut self, c: &[f64], dq: &[f64], out: &mut [f64]) {
        let field = scalar_as_vectors::<D>(c);
        let mut b_field = GridField::<D>::zeros(out.len());
        self.spread_position_derivative(&field, dq, &mut b_field);
        out.copy_from_slice(b_field.component(0));
    }
    /// Gradient of a scalar grid field at the particles, $g_\beta = \sum_k f_k
    /// \nabla\psi_k(Q_\beta)$ (`f`: one per node; `g`: `n_p * D`). The default gathers the
    /// velocity gradient of the field $(f, 0, \dots)$ and keeps its first row.
    fn gather_scalar_gradient(&mut self, f: &[f64], g: &mut [f64]) {
        let u = scalar_field::<D>(f);
        let mut a = vec![0.0; self.particles() * D * D];
        self.gather(&u, None, Some(&mut a));
        for (gb, ab) in g.chunks_exact_mut(D).zip(a.chunks_exact(D * D)) {
            gb.copy_from_slice(&ab[..D]);
        }
    }
    /// Its derivative with respect to the positions, $\sum_k f_k
    /// (\nabla\nabla\psi_k(Q_\beta)\,\delta q_\beta)$.
    fn gather_scalar_gradient_position_derivative(&mut self, f: &[f64], dq: &[f64], dg: &mut [f64]) {
        let u = scalar_field::<D>(f);
        let mut da = vec![0.0; self.particles() * D * D];
        self.gradient_position_derivative(&u, dq, &mut da);
        for (gb, ab) in dg.chunks_exact_mut(D).zip(da.chunks_exact(D * D)) {
            gb.copy_from_slice(&ab[..D]);
        }
    }
    /// $b = [c]^G$ and the scalar spread `out` $= [s]^G$ (`s`: one per particle) in one sweep
    /// over the stencils, bit for bit [`spread`](Self::spread) and
    /// [`spread_scalar`](Self::spread_scalar) (the default calls both).
    fn spread_with_scalar(&mut self, c: &[f64], s: &[f64], b: &mut GridField<D>, out: &mut [f64]) {
        self.spread(c, b);
        self.spread_scalar(s, out);
    }
    /// Fused pass with a scalar field: at each particle $v_\beta = [u]^P_\beta$, $A_\beta$ and
    /// $g_\beta = \nabla[f]^P_\beta$ (`f` one per node; empty: $g = 0$), then
    /// `map(β, v_β, A_β, g_β, c_β, e_β)` writes the vector $c_\beta$ (a `D`-slice of `out.0`)
    /// and the extras $e_\beta$ (an `out.2`-slice of `out.1`); with `b`, the new `c` is spread
    /// into it as by [`gradient_map_spread`](Self::gradient_map_spread). The same bits as
    /// [`gather`](Self::gather), [`gather_scalar_gradient`](Self::gather_scalar_gradient) and
    /// [`spread`](Self::spread) (the default calls them).
    fn gather_map<F>(
        &mut self,
        u: &GridField<D>,
        f: &[f64],
        map: F,
        (c, extra, es): (&mut [f64], &mut [f64], usize),
        b: Option<&mut GridField<D>>,
    ) where
        F: Fn(usize, &[f64], &[f64], &[f64], &mut [f64], &mut [f64]) + Sync,
    {
        let n = self.particles();
        let (mut v, mut a, mut g) = (vec![0.0; n * D], vec![0.0; n * D * D], vec![0.0; n * D]);
        self.gather(u, Some(&mut v), Some(&mut a));
        if !f.is_empty() {
            self.gather_scalar_gradient(f, &mut g);
        }
        for beta in 0..n {
            let (r, rr) = (beta * D..beta * D + D, beta * D * D..(beta + 1) * D * D);
            map(
                beta,
                &v[r.clone()],
                &a[rr],
                &g[r.clone()],
                &mut c[r],
                &mut extra[beta * es..(beta + 1) * es],
            );
        }
        if let Some(b) = b {
            self.spread(c, b);
        }
    }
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

/// The particle vectors $(c_\beta, 0, \dots)$ of a scalar per particle.
fn scalar_as_vectors<const D: usize>(c: &[f64]) -> Vec<f64> {
    let mut v = vec![0.0; c.len() * D];
    for (vb, &cb) in v.chunks_exact_mut(D).zip(c) {
        vb[0] = cb;
    }
    v
}

/// The vector field $(f, 0, \dots)$ of a scalar grid field.
fn scalar_field<const D: usize>(f: &[f64]) -> GridField<D> {
    let mut u = GridField::<D>::zeros(f.len());
    u.component_mut(0).copy_from_slice(f);
    u
}
