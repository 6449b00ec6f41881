//! Locating a particle: its wrapped cell, the padded index of its stencil's first node and the
//! 1D weights and derivatives per axis; one particle at a time or [`LANES`] at once (the
//! weights in SIMD, bit for bit the same).

use super::kernels::Stencil;
use crate::basis::{Basis1d, LANES, MAX_WIDTH};
use crate::grid::Grid;
use wide::f64x4;

/// What a particle needs to find its stencil: cells, inverse spacings, padded strides.
#[derive(Clone, Debug)]
pub(super) struct Locator<const D: usize> {
    cells: [usize; D],
    inv_h: [f64; D],
    inv_cells: [f64; D],
    strides: [usize; D],
}

/// The stencils of up to [`LANES`] particles, lane by lane in the layout of [`Stencil`]:
/// `w[l][a * W + j]`.
/// A block's unused lanes (past its particle count) hold copies of its first particle.
pub(super) struct Block {
    first: [usize; LANES],
    w: [[f64; 3 * MAX_WIDTH]; LANES],
    dw: [[f64; 3 * MAX_WIDTH]; LANES],
}

impl Block {
    pub fn new() -> Self {
        Self { first: [0; LANES], w: [[0.0; 3 * MAX_WIDTH]; LANES], dw: [[0.0; 3 * MAX_WIDTH]; LANES] }
    }

    /// Lane `l`'s stencil of `len = D * W` weights per kind.
    #[inline(always)]
    pub fn stencil(&self, l: usize, len: usize) -> Stencil<'_> {
        Stencil { first: self.first[l], w: &self.w[l][..len], dw: &self.dw[l][..len] }
    }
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

    /// Coordinate `x` (grid units) of axis `a` wrapped into $[0, n)$ up to round-off.
    #[inline(always)]
    fn wrap(&self, x: f64, a: usize) -> f64 {
        // Wrap in floating point (cheaper than an integer modulo); the base index is
        // corrected in `base_index` should round-off put it one cell outside.
        let n = self.cells[a] as f64;
        let xw = x - n * (x * self.inv_cells[a]).floor();
        // A huge position (an iterate of a diverging solve) cancels catastrophically:
        // reduce it exactly, so the index stays in the grid whatever the value. NaN
        // stays NaN (its base index is 0) and reaches the solver's residual.
        if (-1.0..n + 1.0).contains(&xw) || xw.is_nan() {
            xw
        } else {
            x.rem_euclid(n)
        }
    }

    /// [`wrap`](Self::wrap) of positions `q` (physical units) in SIMD; `None` when a lane
    /// is NaN or needs the exact reduction (left to the scalar path).
    #[inline(always)]
    fn wrap_lanes(&self, q: [f64; LANES], a: usize) -> Option<f64x4> {
        let n = self.cells[a] as f64;
        let x = f64x4::from(q) * f64x4::splat(self.inv_h[a]);
        let xw = x - f64x4::splat(n) * (x * f64x4::splat(self.inv_cells[a])).floor();
        let ok = xw.simd_ge(f64x4::splat(-1.0)) & xw.simd_lt(f64x4::splat(n + 1.0));
        ok.all().then_some(xw)
    }

    /// [`base_offset`](Self::base_offset) of finite base nodes in SIMD.
    #[inline(always)]
    fn base_offset_lanes(&self, base: f64x4, a: usize) -> f64x4 {
        let n = f64x4::splat(self.cells[a] as f64);
        let base = base.simd_lt(f64x4::splat(0.0)).bitselect(base + n, base);
        let base = base.simd_ge(n).bitselect(base - n, base);
        base * f64x4::splat(self.strides[a] as f64)
    }

    /// The padded offset along axis `a` of a stencil with unwrapped base node `base`.
    #[inline(always)]
    fn base_offset(&self, base: i64, a: usize) -> usize {
        let n = self.cells[a];
        let base = if base < 0 { base + n as i64 } else { base } as usize;
        let base = if base >= n { base - n } else { base };
        base * self.strides[a]
    }

    /// The stencils of the `q.len() / D` (1 to [`LANES`]) particles at `q`, weights
    /// evaluated in SIMD across the particles (a block with a NaN or huge coordinate goes
    /// through [`block_by_lane`](Self::block_by_lane), with the same results). Without `DW`
    /// only the first nodes and the weights are written (positions that are only
    /// interpolated at); the block's derivatives are then not those of these particles.
    #[inline(always)]
    pub fn block<K: Basis1d, const DW: bool>(&self, q: &[f64], out: &mut Block) {
        let k = q.len() / D;
        let mut first = f64x4::splat(0.0);
        for a in 0..D {
            // Short blocks repeat their first particle in the unused lanes.
            let x: [f64; LANES] = std::array::from_fn(|l| q[if l < k { l } else { 0 } * D + a]);
            let Some(xw) = self.wrap_lanes(x, a) else {
                return self.block_by_lane::<K>(q, out);
            };
            let (bases, wa, dwa) = if DW {
                K::weights_and_derivative_lanes(xw.to_array())
            } else {
                let (bases, wa) = K::weights_lanes(xw.to_array());
                (bases, wa, [[0.0; LANES]; MAX_WIDTH])
            };
            first += self.base_offset_lanes(f64x4::from(bases), a);
            let (o, inv_h) = (a * K::WIDTH, f64x4::splat(self.inv_h[a]));
            if K::WIDTH == LANES {
                // One 4 x 4 transpose per kind: lane l's weights land in one register.
                let w = f64x4::transpose(std::array::from_fn(|j| f64x4::from(wa[j])));
                for l in 0..LANES {
                    out.w[l][o..o + LANES].copy_from_slice(w[l].as_array());
                }
                if DW {
                    let dw = f64x4::transpose(std::array::from_fn(|j| f64x4::from(dwa[j]) * inv_h));
                    for l in 0..LANES {
                        out.dw[l][o..o + LANES].copy_from_slice(dw[l].as_array());
                    }
                }
            } else {
                for j in 0..K::WIDTH {
                    let dwj = (f64x4::from(dwa[j]) * inv_h).to_array();
                    for l in 0..LANES {
                        out.w[l][o + j] = wa[j][l];
                        if DW {
                            out.dw[l][o + j] = dwj[l];
                        }
                    }
                }
            }
        }
        // An integer below 2^52 plus 2^52 has its value in the low mantissa bits (an exact
        // conversion without the saturation checks of `as`; padded grids have < 2^32 nodes).
        const MAGIC: f64 = 4503599627370496.0;
        for (fl, &fv) in out.first.iter_mut().zip((first + f64x4::splat(MAGIC)).as_array()) {
            *fl = (fv.to_bits() & 0xffff_ffff) as usize;
        }
    }

    /// [`block`](Self::block) one particle at a time, in scalar arithmetic.
    fn block_by_lane<K: Basis1d>(&self, q: &[f64], out: &mut Block) {
        for (l, qb) in q.chunks_exact(D).enumerate() {
            out.first[l] = 0;
            for a in 0..D {
                let (base, wa, dwa) = K::weights_and_derivative(self.wrap(qb[a] * self.inv_h[a], a));
                out.first[l] += self.base_offset(base, a);
                for j in 0..K::WIDTH {
                    out.w[l][a * K::WIDTH + j] = wa[j];
                    out.dw[l][a * K::WIDTH + j] = dwa[j] * self.inv_h[a];
                }
            }
        }
    }
}

/// Visit the stencils of the particles at `q` (`n D`; particle `offset + i` is the `i`-th),
/// computed [`LANES`] at a time: `f(β, stencil)` in particle order. Without `DW` the
/// stencils carry weights only (their `dw` is not these particles'): for interpolating
/// values, not gradients.
#[inline(always)]
pub(super) fn for_stencils<const D: usize, K: Basis1d, const DW: bool>(
    geo: &Locator<D>,
    q: &[f64],
    offset: usize,
    mut f: impl FnMut(usize, &Stencil<'_>),
) {
    let mut blk = Block::new();
    let len = D * K::WIDTH;
    for (i, quad) in q.chunks(LANES * D).enumerate() {
        geo.block::<K, DW>(quad, &mut blk);
        for l in 0..quad.len() / D {
            f(offset + i * LANES + l, &blk.stencil(l, len));
        }
    }
}
