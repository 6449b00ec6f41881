//! The grid covector of the discrete Euler–Poincaré equation (paper Theorem 4.1 (iv)).
//!
//! With $b = M m = \sum_\beta P_\beta\psi(Q_\beta)$, $v_\beta = [u]^P_\beta$ and
//! $A_\beta = \sum_k u_k\otimes\nabla\psi_k(Q_\beta)$, the theorem's
//! $$\big(M\,\mathrm{ad}^*_u m\big)_n = \sum_\beta (P_\beta A_\beta)\,\psi_n(Q_\beta) - \sum_\beta P_\beta\,\big(\nabla\psi_n(Q_\beta)\cdot v_\beta\big),$$
//! so $\dot m + \mathrm{ad}^*_u m = 0$ reads $\dot b + M\,\mathrm{ad}^*_u m = 0$ on the grid.
//! Both sums are spreads the distribution already has: `spread(P·A)` and
//! `spread_position_derivative(P, v)`.

use crate::{GridField, GridLagrangian, Integrator, ParticleState, VpmDistribution};

use super::DiagnosticsError;

/// $M\,\mathrm{ad}^*_u m$ on the grid for `state` (component-major field).
pub fn coadjoint_covector<const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>>(
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
) -> Result<GridField<D>, DiagnosticsError> {
    let u = integ.grid_fields(state)?.1.clone();
    let n = state.len();
    let mut v = vec![0.0; n * D];
    let mut a = vec![0.0; n * D * D];
    let dist = integ.parts_mut().1;
    // `grid_fields` locates only the momentum carriers.
    dist.locate(&state.q);
    dist.gather(&u, Some(&mut v), Some(&mut a));
    let mut pa = vec![0.0; n * D];
    for b in 0..n {
        for j in 0..D {
            let mut s = 0.0;
            for i in 0..D {
                s += state.p[b * D + i] * a[b * D * D + i * D + j];
            }
            pa[b * D + j] = s;
        }
    }
    let nodes = u.nodes();
    let mut first = GridField::zeros(nodes);
    let mut second = GridField::zeros(nodes);
    dist.spread(&pa, &mut first);
    dist.spread_position_derivative(&state.p, &v, &mut second);
    for (x, y) in first.as_mut_slice().iter_mut().zip(second.as_slice()) {
        *x -= y;
    }
    Ok(first)
}
