//! Locating a particle: its wrapped cell, the padded index of its stencil's first node and the
//! 1D weights and derivatives per axis.

use crate::basis::Basis1d;
use crate::grid::Grid;

/// What a particle needs to find its stencil: cells, inverse spacings, padded strides.
pub(super) struct Locator<const D: usize> {
    cells: [usize; D],
    inv_h: [f64; D],
    inv_cells: [f64; D],
    strides: [usize; D],
}

impl<const D: usize> Locator<D> {
    /// For `grid` with padded strides `strides`.
    pub fn new(grid: &Grid<D>, strides: [usize; D]) -> Self {
        let (cells, h) = (grid.cells(), grid.spacing());
        Self {
            cells,
            inv_h: std::array::from_fn(|a| 1.0 / h[a]),
            inv_cells: std::array::from_fn(|a| 1.0 / cells[a] as f64),
            strides,
        }
    }

    /// The stencil of a particle at `qb`: writes the 1D weights and derivatives (physical
    /// units) per axis into `w`, `dw` (`a * W + j`) and returns the padded flat index of its
    /// first node.
    #[inline(always)]
    pub fn stencil<K: Basis1d>(&self, qb: &[f64], w: &mut [f64], dw: &mut [f64]) -> usize {
        let mut first = 0usize;
        for a in 0..D {
            // Wrap into [0, n) in floating point (cheaper than an integer modulo); the base
            // index is corrected below should round-off put it one cell outside.
            let n = self.cells[a] as f64;
            let x = qb[a] * self.inv_h[a];
            let xw = x - n * (x * self.inv_cells[a]).floor();
            // A huge position (an iterate of a diverging solve) cancels catastrophically:
            // reduce it exactly, so the index stays in the grid whatever the value. NaN
            // stays NaN (its base index is 0) and reaches the solver's residual.
            let xw = if (-1.0..n + 1.0).contains(&xw) || xw.is_nan() { xw } else { x.rem_euclid(n) };
            let (base, wa, dwa) = K::weights_and_derivative(xw);
            let base = if base < 0 { base + self.cells[a] as i64 } else { base } as usize;
            let base = if base >= self.cells[a] { base - self.cells[a] } else { base };
            first += base * self.strides[a];
            for j in 0..K::WIDTH {
                w[a * K::WIDTH + j] = wa[j];
                dw[a * K::WIDTH + j] = dwa[j] * self.inv_h[a];
            }
        }
        first
    }
}
