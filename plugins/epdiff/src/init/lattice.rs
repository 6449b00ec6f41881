//! Particle lattices: $k$ particles per cell per axis at $(i + (j + \tfrac12)/k)\,h$.

use vpm::Grid;

use super::{InitError, SplitMix64};

/// Volume represented by one lattice particle, $V = \prod_a h_a / k^D$.
pub fn particle_volume<const D: usize>(grid: &Grid<D>, per_cell: usize) -> f64 {
    grid.cell_volume() / (per_cell as f64).powi(D as i32)
}

/// Positions (flat, `n_p * D`, axis 0 fastest) of the regular lattice with `per_cell`
/// particles per cell per axis: along axis $a$, $x = (i + (j + \tfrac12)/k)\,h_a$ for cell
/// $i$ and sub-index $j < k$.
pub fn lattice<const D: usize>(grid: &Grid<D>, per_cell: usize) -> Result<Vec<f64>, InitError> {
    jittered_lattice(grid, per_cell, 0.0, 0)
}

/// The lattice of [`lattice`] with each coordinate moved by
/// $\text{amplitude} \cdot (\xi - \tfrac12)\,h_a/k$, $\xi$ uniform in $[0,1)$ from a
/// SplitMix64 stream seeded by `seed`. `amplitude ∈ [0, 1)` keeps every particle inside its
/// own sub-cell.
pub fn jittered_lattice<const D: usize>(
    grid: &Grid<D>,
    per_cell: usize,
    amplitude: f64,
    seed: u64,
) -> Result<Vec<f64>, InitError> {
    if per_cell == 0 {
        return Err(InitError::NoParticles);
    }
    if !(0.0..1.0).contains(&amplitude) {
        return Err(InitError::BadJitter { amplitude });
    }
    let cells = grid.cells();
    let h = grid.spacing();
    let per_axis: [usize; D] = std::array::from_fn(|a| cells[a] * per_cell);
    let total: usize = per_axis.iter().product();
    let mut rng = SplitMix64::new(seed);
    let mut q = Vec::with_capacity(total * D);
    let k = per_cell as f64;
    for idx in 0..total {
        let mut rest = idx;
        for a in 0..D {
            let s = rest % per_axis[a];
            rest /= per_axis[a];
            let (i, j) = (s / per_cell, s % per_cell);
            let mut x = (i as f64 + (j as f64 + 0.5) / k) * h[a];
            if amplitude > 0.0 {
                x += amplitude * (rng.next_f64() - 0.5) * h[a] / k;
            }
            q.push(x);
        }
    }
    Ok(q)
}
