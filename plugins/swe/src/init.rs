//! Particle lattices with masses from a depth (density) profile, at rest.

use vpm::{Grid, ParticleState, StateError};

/// The lattice of `per_cell` particles per cell per axis at $(i + (j + \tfrac12)/k)\,h$,
/// with masses $m_\beta = \rho(Q_\beta)\cdot(\text{volume per particle})$ and momenta $P$
/// from `momentum(x, m)` (zero for a fluid at rest).
pub fn lattice_state<const D: usize>(
    grid: &Grid<D>,
    per_cell: usize,
    density: impl Fn([f64; D]) -> f64,
    momentum: impl Fn([f64; D], f64) -> [f64; D],
) -> Result<ParticleState<D>, StateError> {
    let per_axis: [usize; D] = std::array::from_fn(|a| grid.cells()[a] * per_cell.max(1));
    let total: usize = per_axis.iter().product();
    let h = grid.spacing();
    let vol = grid.cell_volume() / (per_cell.max(1) as f64).powi(D as i32);
    let (mut q, mut p, mut m) = (Vec::with_capacity(total * D), Vec::with_capacity(total * D), Vec::new());
    for idx in 0..total {
        let mut rest = idx;
        let x: [f64; D] = std::array::from_fn(|a| {
            let i = rest % per_axis[a];
            rest /= per_axis[a];
            (i as f64 + 0.5) * h[a] / per_cell.max(1) as f64
        });
        let mb = density(x) * vol;
        q.extend_from_slice(&x);
        p.extend_from_slice(&momentum(x, mb));
        m.push(mb);
    }
    ParticleState::new(q, p).with_masses(m)
}
