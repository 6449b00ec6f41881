//! The circulant solve $u = H^{-1} b$ (e.g. $H = M + \alpha^2 K$) on a slab-decomposed grid:
//! local real FFTs, one global transpose, FFTs along the decomposed axis, the division by the
//! symbol, and the way back (FFTW-MPI's transposed layout).
//!
//! Rank `r` owns the planes `[s_r, s_{r+1})` of the last axis ([`Slab`]). Each owned plane is
//! transformed in place: the real FFT along axis 0 (`m_0 = n_0/2 + 1` modes) and, in 3D, the
//! complex FFT along axis 1, giving a *plane spectrum* of `M = m_0 \prod_{0<a<D-1} n_a`
//! values with index `j = j_0 + m_0 (j_1 + …)`. The transpose ([`Communicator::all_to_all_v`])
//! then hands rank `r` the indices `j ∈ [J_r, J_{r+1})` (`J_r = ⌊r M / R⌋`) of *every*
//! plane: complete lines along the last axis, which it transforms, multiplies by
//! $1/(\sigma(j, k)\, n_g)$ with the operator's own symbol
//! ([`vpm::linalg::circulant::symbol`]), and transforms back; the reverse transpose and the
//! inverse plane transforms finish the solve.
//!
//! Every line sees the same plans and the same operations in the same order as in the
//! serial [`CirculantOperator`] solve, so the result matches it to round-off (in practice,
//! bit for bit). In 1D the single axis is the decomposed one: the owned parts are gathered
//! on every rank and solved serially (1D grids are small).

use std::fmt;
use std::sync::Arc;

use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use vpm::linalg::circulant::{symbol, CirculantError, CirculantOperator, SeparableTerm};

use crate::comm::{CommError, Communicator};
use crate::slab::{block_start, Slab};

/// Why a distributed solve failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SolveError {
    /// The operator is not SPD or does not fit the grid.
    Operator(CirculantError),
    /// A transpose failed.
    Comm(CommError),
    /// An input or output of the wrong length (this rank's owned nodes).
    BadLength { expected: usize, got: usize },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::Operator(e) => write!(f, "distributed circulant solve: {e}"),
            SolveError::Comm(e) => write!(f, "distributed circulant solve: {e}"),
            SolveError::BadLength { expected, got } => {
                write!(f, "distributed circulant solve: field has {got} values, this rank owns {expected}")
            }
        }
    }
}

impl std::error::Error for SolveError {}

impl From<CommError> for SolveError {
    fn from(e: CommError) -> Self {
        SolveError::Comm(e)
    }
}

/// The plans and this rank's part of the inverse symbol.
pub struct DistributedCirculant<const D: usize> {
    slab: Slab<D>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    /// Forward and inverse complex FFTs along axes 1..D (the last one is the decomposed axis).
    fwd: Vec<Arc<dyn Fft<f64>>>,
    inv: Vec<Arc<dyn Fft<f64>>>,
    /// Plane-spectrum size `M`.
    m: usize,
    /// $1/(\sigma n_g)$ of this rank's lines, line-major (`(j - J_r) n_{D-1} + k`).
    inv_symbol: Vec<f64>,
    /// The serial operator (1D only).
    serial: Option<CirculantOperator<D>>,
    /// Work buffers kept between solves (no allocation of field-sized arrays per solve).
    bufs: Buffers,
}

/// The solve's field-sized work arrays.
#[derive(Default)]
struct Buffers {
    real: Vec<f64>,
    spec: Vec<Complex64>,
    lines: Vec<Complex64>,
    mat: Vec<Complex64>,
}

impl<const D: usize> DistributedCirculant<D> {
    /// The solver of the operator `terms` on `slab`'s grid, for `slab`'s rank.
    pub fn new(slab: Slab<D>, terms: Vec<SeparableTerm<D>>) -> Result<Self, SolveError> {
        let grid = slab.grid().clone();
        let cells = grid.cells();
        let mut rp = RealFftPlanner::<f64>::new();
        let (r2c, c2r) = (rp.plan_fft_forward(cells[0]), rp.plan_fft_inverse(cells[0]));
        let mut cp = FftPlanner::<f64>::new();
        let fwd: Vec<_> = (1..D).map(|a| cp.plan_fft_forward(cells[a])).collect();
        let inv: Vec<_> = (1..D).map(|a| cp.plan_fft_inverse(cells[a])).collect();
        let serial = if D == 1 {
            Some(CirculantOperator::new(grid.clone(), terms.clone()).map_err(SolveError::Operator)?)
        } else {
            // The serial constructor's checks, without its whole-grid buffers.
            check_terms(&terms, cells)?;
            None
        };
        let m0 = cells[0] / 2 + 1;
        let m = if D == 1 { 0 } else { m0 * cells[1..D - 1].iter().product::<usize>() };
        let bufs = Buffers::default();
        let mut me = Self { slab, r2c, c2r, fwd, inv, m, inv_symbol: Vec::new(), serial, bufs };
        if D > 1 {
            me.inv_symbol = me.line_symbols(&terms)?;
        }
        Ok(me)
    }

    /// This rank's range `[J_r, J_{r+1})` of plane-spectrum indices.
    fn my_lines(&self) -> (usize, usize) {
        let (r, ranks) = (self.slab.rank(), self.slab.ranks());
        (block_start(self.m, ranks, r), block_start(self.m, ranks, r + 1))
    }

    fn line_symbols(&self, terms: &[SeparableTerm<D>]) -> Result<Vec<f64>, SolveError> {
        let grid = self.slab.grid();
        let cells = grid.cells();
        let (n_last, total) = (cells[D - 1], grid.nodes() as f64);
        let m0 = cells[0] / 2 + 1;
        let (j_lo, j_hi) = self.my_lines();
        let mut out = Vec::with_capacity((j_hi - j_lo) * n_last);
        for j in j_lo..j_hi {
            let mut mode = [0usize; D];
            let mut rest = j;
            for a in 0..D - 1 {
                let dim = if a == 0 { m0 } else { cells[a] };
                mode[a] = rest % dim;
                rest /= dim;
            }
            for k in 0..n_last {
                mode[D - 1] = k;
                let s = symbol(terms, cells, mode);
                if !(s.is_finite() && s > 0.0) {
                    return Err(SolveError::Operator(CirculantError::NotPositiveDefinite {
                        mode: mode.to_vec(),
                        symbol: s,
                    }));
                }
                out.push(1.0 / (s * total));
            }
        }
        Ok(out)
    }

    /// The slab.
    pub fn slab(&self) -> &Slab<D> {
        &self.slab
    }

    /// Solve `H u = b` for one scalar field: `b` and `u` hold this rank's owned nodes
    /// ([`Slab::owned_nodes`]). Collective: every rank calls it.
    pub fn solve_scalar<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        b: &[f64],
        u: &mut [f64],
    ) -> Result<(), SolveError> {
        self.solve(comm, b, u, 1)
    }

    /// Solve `H u = b` for `comps` fields at once (component-major, [`Slab::owned_nodes`]
    /// values each, e.g. the `D` components of a momentum), with one transpose each way
    /// for all of them. Collective.
    pub fn solve<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        b: &[f64],
        u: &mut [f64],
        comps: usize,
    ) -> Result<(), SolveError> {
        let owned = self.slab.owned_nodes();
        for len in [b.len(), u.len()] {
            if len != comps * owned {
                return Err(SolveError::BadLength { expected: comps * owned, got: len });
            }
        }
        if self.serial.is_some() {
            for (bc, uc) in b.chunks_exact(owned.max(1)).zip(u.chunks_exact_mut(owned.max(1))) {
                self.solve_gathered(comm, bc, uc)?;
            }
            return Ok(());
        }
        let mut bufs = std::mem::take(&mut self.bufs);
        let done = self.solve_in(comm, b, u, comps, &mut bufs);
        self.bufs = bufs;
        done
    }

    /// [`solve`](Self::solve) (2D, 3D) in the work buffers `w`.
    fn solve_in<C: Communicator + ?Sized>(
        &self,
        comm: &C,
        b: &[f64],
        u: &mut [f64],
        comps: usize,
        w: &mut Buffers,
    ) -> Result<(), SolveError> {
        self.forward_planes(b, &mut w.real, &mut w.spec);
        self.transpose_to_lines(comm, &w.spec, comps, (&mut w.lines, &mut w.mat))?;
        self.solve_lines(&mut w.lines);
        self.transpose_from_lines(comm, &w.lines, &mut w.spec, comps, &mut w.mat)?;
        self.inverse_planes(&mut w.spec, u);
        Ok(())
    }

    /// The 1D solve: gather the field on every rank, solve serially, keep the owned part.
    fn solve_gathered<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        b: &[f64],
        u: &mut [f64],
    ) -> Result<(), SolveError> {
        let whole: Vec<f64> = comm.all_gather(b)?.concat();
        let Some(op) = self.serial.as_mut() else { return Ok(()) };
        if whole.len() != op.grid().nodes() {
            return Err(SolveError::BadLength { expected: op.grid().nodes(), got: whole.len() });
        }
        let mut full = vec![0.0; whole.len()];
        op.solve_scalar(&whole, &mut full);
        u.copy_from_slice(&self.slab.owned_of(&full));
        Ok(())
    }

    /// Real FFT along axis 0 and complex FFTs along axes 1..D-1 of every owned plane.
    fn forward_planes(&self, b: &[f64], real: &mut Vec<f64>, spec: &mut Vec<Complex64>) {
        let cells = self.slab.grid().cells();
        let (n0, m0) = (cells[0], cells[0] / 2 + 1);
        let rows = b.len() / n0;
        real.clear();
        real.extend_from_slice(b);
        spec.resize(rows * m0, Complex64::default());
        let mut sc = vec![Complex64::default(); self.r2c.get_scratch_len()];
        for (row, srow) in real.chunks_exact_mut(n0).zip(spec.chunks_exact_mut(m0)) {
            // Lengths are fixed by construction: a failure here is impossible.
            let _ = self.r2c.process_with_scratch(row, srow, &mut sc);
        }
        let mut stride = m0;
        for a in 1..D - 1 {
            plane_lines(spec, stride, cells[a], self.m, &*self.fwd[a - 1]);
            stride *= cells[a];
        }
    }

    /// The inverse of [`forward_planes`](Self::forward_planes) into `u`.
    fn inverse_planes(&self, spec: &mut [Complex64], u: &mut [f64]) {
        let cells = self.slab.grid().cells();
        let (n0, m0) = (cells[0], cells[0] / 2 + 1);
        let mut stride = self.m;
        for a in (1..D - 1).rev() {
            stride /= cells[a];
            plane_lines(spec, stride, cells[a], self.m, &*self.inv[a - 1]);
        }
        let mut sc = vec![Complex64::default(); self.c2r.get_scratch_len()];
        for (row, orow) in spec.chunks_exact_mut(m0).zip(u.chunks_exact_mut(n0)) {
            // The inverse real FFT needs exactly real DC (and Nyquist) terms.
            row[0].im = 0.0;
            if n0 % 2 == 0 {
                row[m0 - 1].im = 0.0;
            }
            let _ = self.c2r.process_with_scratch(row, orow, &mut sc);
        }
    }

    /// Forward FFT, symbol, inverse FFT of each of this rank's lines along the last axis.
    fn solve_lines(&self, lines: &mut [Complex64]) {
        if lines.is_empty() {
            return;
        }
        let (fwd, inv) = (&self.fwd[D - 2], &self.inv[D - 2]);
        let mut sc =
            vec![Complex64::default(); fwd.get_inplace_scratch_len().max(inv.get_inplace_scratch_len())];
        fwd.process_with_scratch(lines, &mut sc);
        // The same symbol for every component's lines.
        for (x, &w) in lines.iter_mut().zip(self.inv_symbol.iter().cycle()) {
            *x *= w;
        }
        inv.process_with_scratch(lines, &mut sc);
    }

    /// Plane spectra of the owned planes (`comps` fields, component-major) → this rank's
    /// complete lines along the last axis (component-major too). The messages of all ranks,
    /// concatenated, are per component the `n_{D-1} × width` matrix of this rank's spectrum
    /// indices over all planes; a cache-blocked transpose turns it into the lines.
    fn transpose_to_lines<C: Communicator + ?Sized>(
        &self,
        comm: &C,
        spec: &[Complex64],
        comps: usize,
        (lines, mat): (&mut Vec<Complex64>, &mut Vec<Complex64>),
    ) -> Result<(), SolveError> {
        let (ranks, m, n_last) = (self.slab.ranks(), self.m, self.slab.planes());
        let send: Vec<Vec<f64>> = (0..ranks)
            .map(|q| {
                let (lo, hi) = (block_start(m, ranks, q), block_start(m, ranks, q + 1));
                let mut buf = Vec::with_capacity(2 * (hi - lo) * (spec.len() / m.max(1)));
                for plane in spec.chunks_exact(m) {
                    for z in &plane[lo..hi] {
                        buf.push(z.re);
                        buf.push(z.im);
                    }
                }
                buf
            })
            .collect();
        let got = comm.all_to_all_v(&send)?;
        let (j_lo, j_hi) = self.my_lines();
        let width = j_hi - j_lo;
        lines.resize(comps * width * n_last, Complex64::default());
        if width == 0 {
            return Ok(());
        }
        mat.resize(width * n_last, Complex64::default());
        for c in 0..comps {
            for (s, buf) in got.iter().enumerate() {
                let p0 = block_start(n_last, ranks, s);
                let planes = block_start(n_last, ranks, s + 1) - p0;
                let expected = 2 * comps * planes * width;
                if buf.len() != expected {
                    return Err(
                        CommError::BadLength { what: "transpose message", expected, got: buf.len() }.into()
                    );
                }
                let part = &buf[2 * c * planes * width..2 * (c + 1) * planes * width];
                for (x, z) in mat[p0 * width..(p0 + planes) * width].iter_mut().zip(part.chunks_exact(2)) {
                    *x = Complex64::new(z[0], z[1]);
                }
            }
            transpose::transpose(
                mat,
                &mut lines[c * width * n_last..(c + 1) * width * n_last],
                width,
                n_last,
            );
        }
        Ok(())
    }

    /// The reverse of [`transpose_to_lines`](Self::transpose_to_lines), into `spec`.
    fn transpose_from_lines<C: Communicator + ?Sized>(
        &self,
        comm: &C,
        lines: &[Complex64],
        spec: &mut [Complex64],
        comps: usize,
        mats: &mut Vec<Complex64>,
    ) -> Result<(), SolveError> {
        let (ranks, m, n_last) = (self.slab.ranks(), self.m, self.slab.planes());
        let (j_lo, j_hi) = self.my_lines();
        let width = j_hi - j_lo;
        // Per component, the `n_{D-1} × width` matrix: row p holds plane p's values.
        mats.resize(comps * width * n_last, Complex64::default());
        if width > 0 {
            for (cl, mat) in lines.chunks_exact(width * n_last).zip(mats.chunks_exact_mut(width * n_last)) {
                transpose::transpose(cl, mat, n_last, width);
            }
        }
        let send: Vec<Vec<f64>> = (0..ranks)
            .map(|q| {
                let (p0, p1) = (block_start(n_last, ranks, q), block_start(n_last, ranks, q + 1));
                let mut buf = Vec::with_capacity(2 * comps * (p1 - p0) * width);
                for c in 0..comps {
                    let rows = &mats[c * width * n_last + p0 * width..c * width * n_last + p1 * width];
                    for z in rows {
                        buf.push(z.re);
                        buf.push(z.im);
                    }
                }
                buf
            })
            .collect();
        let got = comm.all_to_all_v(&send)?;
        for (s, buf) in got.iter().enumerate() {
            let (lo, hi) = (block_start(m, ranks, s), block_start(m, ranks, s + 1));
            let expected = 2 * (hi - lo) * (spec.len() / m.max(1));
            if buf.len() != expected {
                return Err(
                    CommError::BadLength { what: "transpose message", expected, got: buf.len() }.into()
                );
            }
            if hi == lo {
                continue;
            }
            for (plane, chunk) in spec.chunks_exact_mut(m).zip(buf.chunks_exact(2 * (hi - lo))) {
                for (x, z) in plane[lo..hi].iter_mut().zip(chunk.chunks_exact(2)) {
                    *x = Complex64::new(z[0], z[1]);
                }
            }
        }
        Ok(())
    }
}

/// The serial constructor's checks: a non-empty operator whose stencils do not alias.
fn check_terms<const D: usize>(terms: &[SeparableTerm<D>], cells: [usize; D]) -> Result<(), SolveError> {
    if terms.is_empty() {
        return Err(SolveError::Operator(CirculantError::Empty));
    }
    for t in terms {
        for a in 0..D {
            let radius = t.stencils[a].len().saturating_sub(1);
            if 2 * radius >= cells[a] && radius > 0 {
                return Err(SolveError::Operator(CirculantError::StencilTooWide {
                    axis: a,
                    radius,
                    cells: cells[a],
                }));
            }
        }
    }
    Ok(())
}

/// Transform the lines of length `n` and stride `stride` inside every plane spectrum (`m`
/// values) of `spec` with `fft`: each block of `n × stride` values is transposed so that its
/// `stride` lines are contiguous, transformed in one batched call (line by line the same
/// arithmetic as one call per line), and transposed back.
fn plane_lines(spec: &mut [Complex64], stride: usize, n: usize, m: usize, fft: &dyn Fft<f64>) {
    let block = stride * n;
    let mut lines = vec![Complex64::default(); block];
    let mut sc = vec![Complex64::default(); fft.get_inplace_scratch_len()];
    for plane in spec.chunks_exact_mut(m) {
        for chunk in plane.chunks_exact_mut(block) {
            // `chunk` is n rows of `stride` values: its columns are the lines.
            transpose::transpose(chunk, &mut lines, stride, n);
            fft.process_with_scratch(&mut lines, &mut sc);
            transpose::transpose(&lines, chunk, n, stride);
        }
    }
}
