//! Diagnostics of a VPM state: energy (eq 11), total and grid momentum (the left momentum
//! map $b = \sum_\beta P_\beta\psi(Q_\beta)$), per-particle $P\cdot J$ (the right momentum map,
//! Corollary 6.2), Kelvin circulation around material loops (Prop 7.1), and the grid
//! covector of the discrete Euler–Poincaré equation (Theorem 4.1 (iv)).

mod circulation;
mod coadjoint;

use std::fmt;

use crate::{GridField, GridLagrangian, Integrator, LagrangianError, ParticleState, VpmDistribution};

pub use circulation::{
    append_particles, circle_points, circle_points_normal, nearest_particles, MaterialLoop,
};
pub use coadjoint::coadjoint_covector;

/// Why a diagnostic could not be computed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum DiagnosticsError {
    /// The state does not track the deformation gradient $J$.
    NoDeformation,
    /// A particle index is out of range.
    BadIndex { index: usize, particles: usize },
    /// A loop needs at least three points.
    LoopTooShort { points: usize },
    /// A geometric helper needs more dimensions (a circle needs $D \ge 2$).
    Dimension { needed: usize, got: usize },
    /// A parameter is invalid.
    BadParameter { reason: String },
    /// The inverse Legendre map failed.
    Lagrangian(LagrangianError),
}

impl fmt::Display for DiagnosticsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DiagnosticsError::NoDeformation => {
                write!(f, "the state does not track J; build it with .with_deformation()")
            }
            DiagnosticsError::BadIndex { index, particles } => {
                write!(f, "particle index {index} out of range ({particles} particles)")
            }
            DiagnosticsError::LoopTooShort { points } => {
                write!(f, "a material loop needs at least 3 points, got {points}")
            }
            DiagnosticsError::Dimension { needed, got } => {
                write!(f, "needs at least {needed} dimensions, state has {got}")
            }
            DiagnosticsError::BadParameter { reason } => write!(f, "{reason}"),
            DiagnosticsError::Lagrangian(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DiagnosticsError {}

impl From<LagrangianError> for DiagnosticsError {
    fn from(e: LagrangianError) -> Self {
        DiagnosticsError::Lagrangian(e)
    }
}

/// The scalar diagnostics of one state.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot<const D: usize> {
    /// Time.
    pub t: f64,
    /// $H = \tfrac12 b\cdot u$ (eq 11).
    pub energy: f64,
    /// $\sum_\beta P_\beta$ (equals $\sum_k b_k$ by the partition of unity).
    pub total_momentum: [f64; D],
    /// $\max_k |u_k|$.
    pub max_velocity: f64,
}

/// Energy, total momentum and peak velocity of `state`.
pub fn snapshot<const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>>(
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
) -> Result<Snapshot<D>, DiagnosticsError> {
    let (_, u) = integ.grid_fields(state)?;
    let max_velocity = speed_max(u);
    let energy = integ.energy(state)?;
    Ok(Snapshot { t: state.t, energy, total_momentum: state.total_momentum(), max_velocity })
}

/// The grid momentum (left momentum map) $b_k = \sum_\beta P_\beta\psi_k(Q_\beta)$ and the grid
/// velocity $u = H^{-1}b$, copied out.
pub fn grid_momentum<const D: usize, L: GridLagrangian<D>, X: VpmDistribution<D>>(
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
) -> Result<(GridField<D>, GridField<D>), DiagnosticsError> {
    let (b, u) = integ.grid_fields(state)?;
    Ok((b.clone(), u.clone()))
}

/// Per-particle right momentum map $P_\beta\cdot J_\beta$ (`n_p * D`).
pub fn p_dot_j<const D: usize>(state: &ParticleState<D>) -> Result<Vec<f64>, DiagnosticsError> {
    state.p_dot_j().ok_or(DiagnosticsError::NoDeformation)
}

/// $(P\cdot J)_\beta$ of the single particle `b`, without allocating.
pub fn p_dot_j_of<const D: usize>(state: &ParticleState<D>, b: usize) -> Result<[f64; D], DiagnosticsError> {
    let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
    if b >= state.len() {
        return Err(DiagnosticsError::BadIndex { index: b, particles: state.len() });
    }
    Ok(std::array::from_fn(|c| (0..D).map(|i| state.p[b * D + i] * j[b * D * D + i * D + c]).sum()))
}

/// Drift of the right momentum map since $t = 0$,
/// $\max_{\beta,c} |(P\cdot J)_{\beta c} - (P\cdot J)^0_{\beta c}| \,/\, \max |(P\cdot J)^0|$, where
/// $(P\cdot J)^0 = P^0$ (`p0`, the initial momenta: $J^0 = I$). The absolute drift when every
/// $P^0$ is zero. Does not allocate (it is evaluated at output cadence).
pub fn p_dot_j_drift<const D: usize>(state: &ParticleState<D>, p0: &[f64]) -> Result<f64, DiagnosticsError> {
    let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
    if p0.len() != state.p.len() {
        return Err(DiagnosticsError::BadParameter {
            reason: format!("{} initial momenta for {} momentum entries", p0.len(), state.p.len()),
        });
    }
    let p = &state.p;
    let mut worst: f64 = 0.0;
    for b in 0..state.len() {
        for c in 0..D {
            let mut s = 0.0;
            for i in 0..D {
                s += p[b * D + i] * j[b * D * D + i * D + c];
            }
            worst = worst.max((s - p0[b * D + c]).abs());
        }
    }
    let scale = p0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Ok(if scale > 0.0 { worst / scale } else { worst })
}

/// $\max_k |u_k|$ (Euclidean norm per node).
pub fn speed_max<const D: usize>(u: &GridField<D>) -> f64 {
    (0..u.nodes()).map(|k| u.at(k).iter().map(|x| x * x).sum::<f64>().sqrt()).fold(0.0, f64::max)
}

/// $\max_k |\nabla u|_F$ by centred differences on the periodic grid (a filament
/// sharpness measure: it grows like $1/\text{width}$ as momentum concentrates on lines).
pub fn max_velocity_gradient<const D: usize>(grid: &crate::Grid<D>, u: &GridField<D>) -> f64 {
    let cells = grid.cells();
    let h = grid.spacing();
    let mut best: f64 = 0.0;
    for k in 0..grid.nodes() {
        let idx = grid.unflat(k);
        let mut s = 0.0;
        for a in 0..D {
            let mut ip = idx;
            let mut im = idx;
            ip[a] = (idx[a] + 1) % cells[a];
            im[a] = (idx[a] + cells[a] - 1) % cells[a];
            let (kp, km) = (grid.flat(ip), grid.flat(im));
            for c in 0..D {
                let d = (u.component(c)[kp] - u.component(c)[km]) / (2.0 * h[a]);
                s += d * d;
            }
        }
        best = best.max(s.sqrt());
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_dot_j_drift_and_single_particle() {
        let mut s = ParticleState::<2>::new(vec![0.0, 0.0, 1.0, 1.0], vec![1.0, 2.0, -4.0, 0.5]);
        assert_eq!(p_dot_j_drift(&s, &s.p.clone()), Err(DiagnosticsError::NoDeformation));
        s = s.with_deformation();
        let p0 = s.p.clone();
        assert_eq!(p_dot_j_drift(&s, &p0), Ok(0.0));
        assert!(p_dot_j_drift(&s, &p0[..2]).is_err());
        // J of particle 1 = [[1, 0.5], [0, 1]]: (P J)_1 = (-4, -2 + 0.5) = (-4, -1.5).
        s.j.as_mut().unwrap()[4 + 1] = 0.5;
        assert_eq!(p_dot_j_of(&s, 1), Ok([-4.0, -1.5]));
        assert_eq!(p_dot_j_of(&s, 0), Ok([1.0, 2.0]));
        assert!(p_dot_j_of(&s, 2).is_err());
        let full = p_dot_j(&s).unwrap();
        assert_eq!(&full[2..], &[-4.0, -1.5]);
        // Worst change 2 (component 1 of particle 1) over max |P0| = 4.
        assert_eq!(p_dot_j_drift(&s, &p0), Ok(0.5));
        assert_eq!(p_dot_j_drift(&s, &[0.0; 4]), Ok(4.0), "absolute when P0 = 0");
    }
}
