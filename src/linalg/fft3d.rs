//! The 3D circulant solve $u = H^{-1} b$ of one scalar field, parallel inside the field.
//!
//! Layout: the real field is `r[i0 + n0 (i1 + n1 i2)]`, its spectrum after the real FFT
//! along axis 0 `s[j0 + m0 (i1 + n1 i2)]` with $m_0 = n_0/2 + 1$. The transforms run in
//! stages, each over independent lines in parallel:
//! 1. the real FFT of every row along axis 0;
//! 2. per slab $i_2$ (an $n_1 \times m_0$ matrix), a transpose to $m_0$ contiguous lines along
//!    axis 1, their complex FFTs and the transpose back;
//! 3. the whole spectrum as an $n_2 \times m_0 n_1$ matrix transposed to $m_0 n_1$ lines along
//!    axis 2; per line the forward FFT, the product with the inverse symbol (stored in the
//!    same line order, [`line_order`]) and the inverse FFT, in one pass; the transpose back;
//! 4. step 2 with the inverse FFTs; 5. the inverse real FFT of every row.
//!
//! Every line is transformed by the same plan whatever thread takes it, so the result does
//! not depend on the thread count; each line sees the same operations in the same order as
//! a line-by-line serial solve.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealToComplex};
use rustfft::Fft;

/// Lines of axis 2 per parallel task of stage 3.
const LINES_TASK: usize = 64;
/// Rows of axis 0 per parallel task of stages 1 and 5.
const ROWS_TASK: usize = 32;

/// The plans of one 3D operator: the real FFT along axis 0 and the complex FFTs along axes
/// 1 and 2, with the largest scratch any of them needs.
pub(super) struct Plans<'a> {
    pub r2c: &'a Arc<dyn RealToComplex<f64>>,
    pub c2r: &'a Arc<dyn ComplexToReal<f64>>,
    pub fwd: [&'a Arc<dyn Fft<f64>>; 2],
    pub inv: [&'a Arc<dyn Fft<f64>>; 2],
    pub scratch_len: usize,
}

/// `x` (spectrum order, `m0 n1 × n2` values) in the order of the axis-2 lines:
/// `t[(j0 + m0 i1) n2 + i2] = x[j0 + m0 (i1 + n1 i2)]`.
pub(super) fn line_order(x: &[f64], m0n1: usize, n2: usize) -> Vec<f64> {
    let mut t = vec![0.0; x.len()];
    transpose::transpose(x, &mut t, m0n1, n2);
    t
}

/// Solve one field: `real` holds $b$ on entry (and is overwritten), `out` receives $u$;
/// `spec` and `lines` are spectrum-sized buffers; `inv_symbol_t` is $1/(\sigma\,n_g)$ in
/// line order. `dims = [n0, n1, n2]`.
pub(super) fn solve(
    p: &Plans<'_>,
    inv_symbol_t: &[f64],
    dims: [usize; 3],
    real: &mut [f64],
    (spec, lines): (&mut [Complex64], &mut [Complex64]),
    out: &mut [f64],
) {
    let [n0, n1, n2] = dims;
    let m0 = n0 / 2 + 1;
    let scratch = || vec![Complex64::default(); p.scratch_len];
    real.par_chunks_mut(n0 * ROWS_TASK).zip(spec.par_chunks_mut(m0 * ROWS_TASK)).for_each_init(
        scratch,
        |sc, (r, s)| {
            for (row, srow) in r.chunks_exact_mut(n0).zip(s.chunks_exact_mut(m0)) {
                p.r2c
                    .process_with_scratch(row, srow, sc)
                    .expect("FFT buffer sizes are fixed at construction");
            }
        },
    );
    axis1(p.fwd[0], spec, lines, (m0, n1), p.scratch_len);
    let w = m0 * n1;
    transpose_to_lines(spec, lines, w, n2);
    lines.par_chunks_mut(n2 * LINES_TASK).zip(inv_symbol_t.par_chunks(n2 * LINES_TASK)).for_each_init(
        scratch,
        |sc, (l, sym)| {
            p.fwd[1].process_with_scratch(l, sc);
            for (x, &s) in l.iter_mut().zip(sym) {
                *x *= s;
            }
            p.inv[1].process_with_scratch(l, sc);
        },
    );
    transpose_from_lines(lines, spec, w, n2);
    axis1(p.inv[0], spec, lines, (m0, n1), p.scratch_len);
    spec.par_chunks_mut(m0 * ROWS_TASK).zip(out.par_chunks_mut(n0 * ROWS_TASK)).for_each_init(
        scratch,
        |sc, (s, o)| {
            for (row, orow) in s.chunks_exact_mut(m0).zip(o.chunks_exact_mut(n0)) {
                // The inverse real FFT needs exactly real DC (and Nyquist) terms; round-off in
                // the other axes' transforms leaves ~1e-17 imaginary parts there.
                row[0].im = 0.0;
                if n0 % 2 == 0 {
                    row[m0 - 1].im = 0.0;
                }
                p.c2r
                    .process_with_scratch(row, orow, sc)
                    .expect("FFT buffer sizes are fixed at construction");
            }
        },
    );
}

/// Stage 2 (or 4 with the inverse plan): the FFTs along axis 1, slab by slab in parallel.
fn axis1(
    fft: &Arc<dyn Fft<f64>>,
    spec: &mut [Complex64],
    tmp: &mut [Complex64],
    (m0, n1): (usize, usize),
    len: usize,
) {
    let slab = m0 * n1;
    spec.par_chunks_mut(slab).zip(tmp.par_chunks_mut(slab)).for_each_init(
        || vec![Complex64::default(); len],
        |sc, (s, t)| {
            transpose::transpose(s, t, m0, n1);
            fft.process_with_scratch(t, sc);
            transpose::transpose(t, s, n1, m0);
        },
    );
}

/// The `n2 × w` matrix `spec` as `w` contiguous lines of length `n2`, in parallel over blocks
/// of lines.
fn transpose_to_lines(spec: &[Complex64], lines: &mut [Complex64], w: usize, n2: usize) {
    lines.par_chunks_mut(n2 * LINES_TASK).enumerate().for_each(|(b, out)| {
        let (w0, bw) = (b * LINES_TASK, out.len() / n2);
        for i2 in 0..n2 {
            for (k, x) in spec[i2 * w + w0..i2 * w + w0 + bw].iter().enumerate() {
                out[k * n2 + i2] = *x;
            }
        }
    });
}

/// The inverse of [`transpose_to_lines`], in parallel over rows of `spec`.
fn transpose_from_lines(lines: &[Complex64], spec: &mut [Complex64], w: usize, n2: usize) {
    spec.par_chunks_mut(w).enumerate().for_each(|(i2, row)| {
        for (k, x) in row.iter_mut().enumerate() {
            *x = lines[k * n2 + i2];
        }
    });
}
