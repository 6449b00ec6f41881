//! Discrete φ maps: the discrete velocity $\phi(Q^n, Q^{n+1})$ of one stage and the point
//! $\bar Q$ where the VPM constraint and the density are sampled.
//!
//! One stage of size $\tau$ from $(Q^n, P^n)$ is the discrete action
//! $$A_d = \tau\Big\[L\big(u, \rho(\bar Q)\big) + \Pi\cdot\big(\phi(Q^n, Q^{n+1}) - [u\]^P(\bar Q)\big)\Big],
//! \qquad \bar Q = \bar Q(Q^n, Q^{n+1}),$$
//! summed over the stages of all steps. With $G = F - \Pi A$ (force minus $\Pi A$, both at
//! $\bar Q$; a row vector per particle), $C_0 = \partial\bar Q/\partial Q^n$,
//! $C_1 = \partial\bar Q/\partial Q^{n+1}$, $\Phi_0 = \partial\phi/\partial Q^n$,
//! $\Phi_1 = \partial\phi/\partial Q^{n+1}$ (all $D\times D$ per particle), its discrete
//! Euler–Lagrange equations and discrete Legendre transforms are
//! $$\partial_u L(u, \rho(\bar Q)) = \[\Pi\]^G(\bar Q),\qquad \phi(Q^n, Q^{n+1}) = \[u\]^P(\bar Q),$$
//! $$P^n = -\tau\,(\Pi\,\Phi_0 + G\,C_0),\qquad P^{n+1} = \tau\,(\Pi\,\Phi_1 + G\,C_1),$$
//! so $\Pi = (P^n + \tau F C_0)\,M^{-1}$ with $M = \tau(A C_0 - \Phi_0)$, and the deformation
//! gradient (the linearised flow map) is $J' = (\Phi_1 - A C_1)^{-1}(A C_0 - \Phi_0)\,J$,
//! which conserves $P \cdot J$ whenever $F = 0$.
//!
//! [`ThetaPhi`] is the difference quotient $\phi = (Q^{n+1} - Q^n)/\tau$ sampled at
//! $\bar Q = (1-\theta) Q^n + \theta Q^{n+1}$: $\theta = 0$ is `Left` (symplectic Euler A,
//! the paper's eqs 12–14), $\theta = 1$ is `Right` (Euler B), $\theta = \tfrac12$ is
//! `Midpoint`. A user's φ implements [`DiscretePhi`] in one file (see
//! `examples/theta_phi.rs`) and becomes a stage with [`crate::ConstraintSample::Custom`].

use std::fmt;

/// A discrete φ map, per particle. Slices have the dimension `d` of the positions;
/// matrices are `d × d`, row-major.
///
/// The generic stage evaluates the maps exactly in its residual; its Jacobian (for Newton)
/// holds $C_0, C_1, \Phi_0, \Phi_1$ fixed over one linearisation, which is exact for affine
/// maps (difference quotients sampled at affine points, as every built-in one) and an
/// inexact Newton for nonlinear ones.
pub trait DiscretePhi: Send + Sync + fmt::Debug {
    /// A short name (shown in scheme descriptions).
    fn name(&self) -> String;
    /// $\bar Q(Q^n, Q^{n+1})$.
    fn sample(&self, q0: &[f64], q1: &[f64], qbar: &mut [f64]);
    /// $C_0 = \partial\bar Q/\partial Q^n$ and $C_1 = \partial\bar Q/\partial Q^{n+1}$.
    fn sample_jacobians(&self, q0: &[f64], q1: &[f64], c0: &mut [f64], c1: &mut [f64]);
    /// $\phi(Q^n, Q^{n+1}; \tau)$; the default is the difference quotient $(Q^{n+1} - Q^n)/\tau$.
    fn velocity(&self, q0: &[f64], q1: &[f64], tau: f64, out: &mut [f64]) {
        for ((o, a), b) in out.iter_mut().zip(q0).zip(q1) {
            *o = (b - a) / tau;
        }
    }
    /// $\Phi_0$ and $\Phi_1$; the default is that of the difference quotient, $\mp I/\tau$.
    fn velocity_jacobians(&self, q0: &[f64], _q1: &[f64], tau: f64, d0: &mut [f64], d1: &mut [f64]) {
        let d = q0.len();
        d0.iter_mut().for_each(|x| *x = 0.0);
        d1.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..d {
            d0[i * d + i] = -1.0 / tau;
            d1[i * d + i] = 1.0 / tau;
        }
    }
    /// Solve $\phi(Q^n, Q^{n+1}; \tau) = v$ for $Q^{n+1}$; the default inverts the
    /// difference quotient, $Q^n + \tau v$. Must be overridden together with
    /// [`velocity`](Self::velocity).
    fn position(&self, q0: &[f64], v: &[f64], tau: f64, q1: &mut [f64]) {
        for ((o, a), b) in q1.iter_mut().zip(q0).zip(v) {
            *o = a + tau * b;
        }
    }
    /// This map as a [`ThetaPhi`], if it is one: the generic stage then calls its methods
    /// directly (inlined), computes its constant Jacobians once per stage, and at θ = 0
    /// (where $\bar Q = Q^n$) locates the particles once per stage.
    fn as_theta(&self) -> Option<&ThetaPhi> {
        None
    }
}

/// The difference quotient sampled at $\bar Q = (1 - \theta) Q^n + \theta Q^{n+1}$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThetaPhi {
    /// Where in the step the constraint is sampled: 0 start, 1 end.
    pub theta: f64,
}

impl DiscretePhi for ThetaPhi {
    fn name(&self) -> String {
        format!("theta({})", self.theta)
    }
    fn sample(&self, q0: &[f64], q1: &[f64], qbar: &mut [f64]) {
        let t = self.theta;
        for ((o, a), b) in qbar.iter_mut().zip(q0).zip(q1) {
            // Exactly q0 at θ = 0 and q1 at θ = 1.
            *o = if t == 0.0 {
                *a
            } else if t == 1.0 {
                *b
            } else {
                (1.0 - t) * a + t * b
            };
        }
    }
    fn sample_jacobians(&self, q0: &[f64], _q1: &[f64], c0: &mut [f64], c1: &mut [f64]) {
        let d = q0.len();
        c0.iter_mut().for_each(|x| *x = 0.0);
        c1.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..d {
            c0[i * d + i] = 1.0 - self.theta;
            c1[i * d + i] = self.theta;
        }
    }
    fn as_theta(&self) -> Option<&ThetaPhi> {
        Some(self)
    }
}

/// `Left` (θ = 0), `Right` (θ = 1), `Midpoint` (θ = ½) as φ maps.
pub const LEFT: ThetaPhi = ThetaPhi { theta: 0.0 };
/// See [`LEFT`].
pub const RIGHT: ThetaPhi = ThetaPhi { theta: 1.0 };
/// See [`LEFT`].
pub const MIDPOINT: ThetaPhi = ThetaPhi { theta: 0.5 };

#[cfg(test)]
mod tests {
    use super::*;

    /// The Jacobians of the θ map and of the default φ against central differences.
    #[test]
    fn jacobians_match_finite_differences() {
        let phi = ThetaPhi { theta: 0.3 };
        let (q0, q1, tau) = ([0.2, -0.7], [0.5, 0.1], 0.25);
        let (mut c0, mut c1, mut d0, mut d1) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        phi.sample_jacobians(&q0, &q1, &mut c0, &mut c1);
        phi.velocity_jacobians(&q0, &q1, tau, &mut d0, &mut d1);
        let e = 1e-6;
        for j in 0..2 {
            for (which, jac_s, jac_v) in [(0, &c0, &d0), (1, &c1, &d1)] {
                let (mut a, mut b) = ((q0, q1), (q0, q1));
                if which == 0 {
                    a.0[j] += e;
                    b.0[j] -= e;
                } else {
                    a.1[j] += e;
                    b.1[j] -= e;
                }
                let (mut sa, mut sb, mut va, mut vb) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
                phi.sample(&a.0, &a.1, &mut sa);
                phi.sample(&b.0, &b.1, &mut sb);
                phi.velocity(&a.0, &a.1, tau, &mut va);
                phi.velocity(&b.0, &b.1, tau, &mut vb);
                for i in 0..2 {
                    approx::assert_abs_diff_eq!(
                        (sa[i] - sb[i]) / (2.0 * e),
                        jac_s[i * 2 + j],
                        epsilon = 1e-9
                    );
                    approx::assert_abs_diff_eq!(
                        (va[i] - vb[i]) / (2.0 * e),
                        jac_v[i * 2 + j],
                        epsilon = 1e-8
                    );
                }
            }
        }
        // `position` inverts `velocity`.
        let mut v = [0.0; 2];
        phi.velocity(&q0, &q1, tau, &mut v);
        let mut back = [0.0; 2];
        phi.position(&q0, &v, tau, &mut back);
        approx::assert_abs_diff_eq!(back[0], q1[0], epsilon = 1e-15);
        approx::assert_abs_diff_eq!(back[1], q1[1], epsilon = 1e-15);
    }
}
