//! Particle lattices: $k$ particles per cell per axis at $(i + (j + \tfrac12)/k)\,h$.

use crate::Grid;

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
    let per_axis: [usize; D] = std::array::from_fn(|a| grid.cells()[a] * per_cell);
    box_lattice(grid.length(), per_axis, 0.5, amplitude, seed)
}

/// Positions (flat, `n_p * D`, axis 0 fastest) of the lattice with `per_axis[a]` particles
/// along axis $a$ of the box of side `length`, independent of any grid: with spacing
/// $s_a = L_a / n_a$, particle $i$ of axis $a$ sits at
/// $x = (i + \text{offset} + \text{jitter}\cdot(\xi - \tfrac12))\,s_a$, $\xi$ uniform in
/// $[0,1)$ from a SplitMix64 stream seeded by `seed` (one draw per coordinate, in output
/// order; none when `jitter = 0`). `offset ∈ [0, 1)`, `jitter ∈ [0, 1]`. This is the `vpm`
/// scene lattice (`particles.per_axis`, `.offset`, `.jitter`, `.seed`); [`lattice`] and
/// [`jittered_lattice`] are the cases $n_a = k \cdot \text{cells}_a$, offset ½.
pub fn box_lattice<const D: usize>(
    length: [f64; D],
    per_axis: [usize; D],
    offset: f64,
    jitter: f64,
    seed: u64,
) -> Result<Vec<f64>, InitError> {
    if per_axis.contains(&0) {
        return Err(InitError::NoParticles);
    }
    if !(0.0..1.0).contains(&offset) {
        return Err(InitError::BadOffset { offset });
    }
    if !(0.0..=1.0).contains(&jitter) {
        return Err(InitError::BadJitter { amplitude: jitter });
    }
    if let Some(a) = length.iter().position(|l| !(l.is_finite() && *l > 0.0)) {
        return Err(InitError::NonFinite { what: "box length", index: a });
    }
    let total: usize = per_axis.iter().product();
    let spacing: [f64; D] = std::array::from_fn(|a| length[a] / per_axis[a] as f64);
    let mut rng = SplitMix64::new(seed);
    let mut q = Vec::with_capacity(total * D);
    for idx in 0..total {
        let mut rest = idx;
        for a in 0..D {
            let i = rest % per_axis[a];
            rest /= per_axis[a];
            let j = if jitter > 0.0 { jitter * (rng.next_f64() - 0.5) } else { 0.0 };
            q.push((i as f64 + offset + j) * spacing[a]);
        }
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_lattice_offsets_jitter_and_errors() {
        let q = box_lattice([1.0, 2.0], [4, 2], 0.25, 0.0, 0).unwrap();
        assert_eq!(q.len(), 16);
        assert_eq!(&q[..4], &[0.0625, 0.25, 0.3125, 0.25], "axis 0 fastest, x = (i + offset) L/n");
        assert_eq!(&q[14..], &[0.8125, 1.25]);
        let j = box_lattice([1.0], [10], 0.5, 1.0, 3).unwrap();
        assert_eq!(j, box_lattice([1.0], [10], 0.5, 1.0, 3).unwrap(), "seeded");
        for (i, x) in j.iter().enumerate() {
            assert!(*x >= i as f64 * 0.1 && *x <= (i + 1) as f64 * 0.1, "jitter 1 stays in its spacing");
        }
        assert_eq!(box_lattice([1.0], [0], 0.5, 0.0, 0), Err(InitError::NoParticles));
        assert!(matches!(box_lattice([1.0], [2], 1.0, 0.0, 0), Err(InitError::BadOffset { .. })));
        assert!(matches!(box_lattice([1.0], [2], 0.5, 1.5, 0), Err(InitError::BadJitter { .. })));
        // The cell lattice is the case n = k cells, offset 1/2.
        let grid = Grid::new([3], [1.5]).unwrap();
        let l = lattice(&grid, 2).unwrap();
        assert!(l.iter().enumerate().all(|(s, x)| (x - (s as f64 + 0.5) * 0.25).abs() < 1e-15), "{l:?}");
    }
}
