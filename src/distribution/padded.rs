//! The padded periodic grid: $n_a + W - 1$ nodes per axis, so that every particle's stencil
//! is a contiguous box and the inner loops run without modulo. Filling it from a periodic
//! field and folding scatter buffers back onto one are row copies and row sums.

use rayon::prelude::*;

use crate::grid::{Grid, GridField};

/// Geometry of the padded grid: `n_a + W - 1` nodes per axis.
#[derive(Clone, Debug)]
pub(super) struct Padded<const D: usize> {
    /// Flat-index strides per axis.
    pub strides: [usize; D],
    /// Nodes of the padded grid.
    pub len: usize,
    /// Nodes per padded row (axis 0) and per periodic row.
    row_len: usize,
    n0: usize,
    /// Periodic flat node of the start of each padded row: padded row `r` holds periodic
    /// row `row_start[r]`, its first `n0` nodes and then the first `row_len - n0` again.
    row_start: Vec<u32>,
}

impl<const D: usize> Padded<D> {
    /// The padding of `grid` for a basis of width `width`.
    pub fn new(grid: &Grid<D>, width: usize) -> Self {
        let cells = grid.cells();
        let mut dims = [0usize; D];
        let mut strides = [0usize; D];
        let mut len = 1;
        for a in 0..D {
            dims[a] = cells[a] + width - 1;
            strides[a] = len;
            len *= dims[a];
        }
        let row_len = dims[0];
        let row_start = (0..len / row_len)
            .map(|r| {
                let mut rest = r;
                let mut idx = [0usize; D];
                for a in 1..D {
                    idx[a] = (rest % dims[a]) % cells[a];
                    rest /= dims[a];
                }
                grid.flat(idx) as u32
            })
            .collect();
        Self { strides, len, row_len, n0: cells[0], row_start }
    }

    /// Nodes per padded row (axis 0).
    pub fn row_len(&self) -> usize {
        self.row_len
    }

    /// Copy the periodic field `u` onto the padded layout `out` (component-major, `len` per
    /// component), row by row.
    pub fn fill(&self, u: &GridField<D>, out: &mut [f64]) {
        // The components in parallel (as `fold`).
        out[..D * self.len].par_chunks_mut(self.len).enumerate().for_each(|(c, dst)| {
            self.fill_scalar(u.component(c), dst);
        });
    }

    /// Copy one periodic scalar field `src` onto one padded component `dst` (`len` nodes).
    pub fn fill_scalar(&self, src: &[f64], dst: &mut [f64]) {
        let Padded { row_len, n0, ref row_start, .. } = *self;
        for (row, &start) in dst.chunks_exact_mut(row_len).zip(row_start) {
            let from = &src[start as usize..start as usize + n0];
            row[..n0].copy_from_slice(from);
            row[n0..].copy_from_slice(&from[..row_len - n0]);
        }
    }

    /// Fold padded scatter buffers onto the periodic grid `b`, buffer after buffer in a fixed
    /// order (so the sums do not depend on the thread count), each over its band `[lo, hi)`
    /// of whole rows only; the components run in parallel. A row adds its first `n0` nodes
    /// to its periodic row and its last `row_len - n0` to the start of that row (the same
    /// order as node by node).
    pub fn fold(&self, bufs: &[Vec<f64>], bands: &[(usize, usize)], b: &mut GridField<D>) {
        b.components_mut()
            .into_par_iter()
            .enumerate()
            .for_each(|(c, dst)| self.fold_component(bufs, bands, c, dst));
    }

    /// [`fold`](Self::fold) of component `c` of the buffers onto the periodic field `dst`.
    pub fn fold_component(&self, bufs: &[Vec<f64>], bands: &[(usize, usize)], c: usize, dst: &mut [f64]) {
        let Padded { len, row_len, n0, ref row_start, .. } = *self;
        dst.fill(0.0);
        for (buf, &(lo, hi)) in bufs.iter().zip(bands) {
            let src = &buf[c * len + lo..c * len + hi];
            let starts = &row_start[lo / row_len..hi / row_len];
            for (row, &start) in src.chunks_exact(row_len).zip(starts) {
                let to = &mut dst[start as usize..start as usize + n0];
                for (t, x) in to.iter_mut().zip(&row[..n0]) {
                    *t += x;
                }
                for (t, x) in to.iter_mut().zip(&row[n0..]) {
                    *t += x;
                }
            }
        }
    }

    /// Zero the band `[lo, hi)` of the first `comps` components of a scatter buffer.
    pub fn zero_band(&self, buf: &mut [f64], band: (usize, usize), comps: usize) {
        for c in 0..comps {
            buf[c * self.len + band.0..c * self.len + band.1].fill(0.0);
        }
    }
}
