//! Symplecticity measured directly: the Jacobian $M$ of a one-step map
//! $z = (Q, P) \mapsto z'$ by central finite differences, and the defect
//! $\max_{ab} |(M^\top \Omega M - \Omega)_{ab}|$ with $\Omega = \begin{pmatrix} 0 & I \\ -I & 0 \end{pmatrix}$.
//! A symplectic map has defect zero up to the finite-difference and solver errors (≈ 1e-9 for
//! a step solved to 1e-15 with $\varepsilon = 10^{-6}$). Masses and $J$ are not phase-space
//! variables: they are carried along unchanged. Cost: $4 n_p D$ steps.

use crate::distribution::VpmDistribution;
use crate::integrator::{Integrator, StepError};
use crate::lagrangian::FluidLagrangian;
use crate::state::ParticleState;

/// The defect $\|M^\top\Omega M - \Omega\|_{\max}$ of a map `step` on $\mathbb{R}^{2n}$
/// (`z = (Q, P)` flat, `n` = length of Q) at `z0`, by central differences of size `eps`.
pub fn map_defect<E>(
    z0: &[f64],
    eps: f64,
    mut step: impl FnMut(&[f64]) -> Result<Vec<f64>, E>,
) -> Result<f64, E> {
    let dim = z0.len();
    let n = dim / 2;
    let mut m = vec![vec![0.0; dim]; dim]; // m[row][col]
    for col in 0..dim {
        let mut z = z0.to_vec();
        z[col] = z0[col] + eps;
        let plus = step(&z)?;
        z[col] = z0[col] - eps;
        let minus = step(&z)?;
        for row in 0..dim {
            m[row][col] = (plus[row] - minus[row]) / (2.0 * eps);
        }
    }
    // (MᵀΩM)_{ab} = Σ_i M_{i a} M_{n+i, b} − M_{n+i, a} M_{i b}
    let mut defect: f64 = 0.0;
    for a in 0..dim {
        for b in 0..dim {
            let s: f64 = (0..n).map(|i| m[i][a] * m[n + i][b] - m[n + i][a] * m[i][b]).sum();
            let omega = if a < n && b == a + n {
                1.0
            } else if a >= n && b + n == a {
                -1.0
            } else {
                0.0
            };
            defect = defect.max((s - omega).abs());
        }
    }
    Ok(defect)
}

/// The symplecticity defect of one step of `integ` of size `dt` at `state` (see the module
/// docs); `state` is not changed.
pub fn symplecticity_defect<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
    dt: f64,
    eps: f64,
) -> Result<f64, StepError> {
    let n = state.q.len();
    let z0: Vec<f64> = state.q.iter().chain(&state.p).copied().collect();
    let mut base = state.clone();
    base.j = None;
    map_defect(&z0, eps, |z| {
        let mut s = base.clone();
        s.q.copy_from_slice(&z[..n]);
        s.p.copy_from_slice(&z[n..]);
        integ.set_guess_history(Default::default());
        integ.step(&mut s, dt)?;
        Ok(s.q.iter().chain(&s.p).copied().collect())
    })
}
