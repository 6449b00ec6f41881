//! Circulant operators on periodic uniform grids, solved by real FFTs.
//!
//! A translation-invariant operator on a periodic grid is diagonal in Fourier space. Each
//! operator here is a sum of *separable* terms, `coef · s_0 ⊗ s_1 ⊗ … ⊗ s_{D-1}`, with `s_a`
//! a symmetric 1D stencil `[c_0, c_1, …, c_r]` acting as
//! $(s\,u)_i = c_0 u_i + \sum_{r \ge 1} c_r (u_{i-r} + u_{i+r})$. Its symbol is
//! $\sigma(\theta) = c_0 + 2\sum_r c_r \cos(r\theta)$, $\theta = 2\pi j / n$, and the
//! operator's symbol is $\sum_{\text{terms}} \text{coef} \prod_a \sigma_a(\theta_a)$.
//!
//! `solve` is a real FFT along axis 0, complex FFTs along the other axes, a division by the
//! symbol, and the inverse transforms: $O(n_g \log n_g)$ and exact to round-off.

use std::fmt;
use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::fft3d;
use crate::grid::{Grid, GridField};

/// One separable term `coef · s_0 ⊗ … ⊗ s_{D-1}`.
#[derive(Clone, Debug, PartialEq)]
pub struct SeparableTerm<const D: usize> {
    /// Scalar coefficient.
    pub coef: f64,
    /// Symmetric stencil per axis: centre first, then the weights at distance 1, 2, ….
    pub stencils: [Vec<f64>; D],
}

/// Why a circulant operator cannot be built or inverted.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum CirculantError {
    /// The symbol vanishes or is negative at a Fourier mode: the operator is not SPD.
    NotPositiveDefinite { mode: Vec<usize>, symbol: f64 },
    /// A stencil is longer than half the grid along its axis (it would alias).
    StencilTooWide { axis: usize, radius: usize, cells: usize },
    /// The operator has no terms.
    Empty,
    /// A parameter of an operator built from stencils is out of range.
    BadParameter { name: &'static str, value: f64 },
}

impl fmt::Display for CirculantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CirculantError::NotPositiveDefinite { mode, symbol } => {
                write!(f, "operator is not positive definite: symbol {symbol:e} at Fourier mode {mode:?}")
            }
            CirculantError::StencilTooWide { axis, radius, cells } => {
                write!(f, "stencil of radius {radius} is too wide for axis {axis} with {cells} cells")
            }
            CirculantError::Empty => write!(f, "operator has no terms"),
            CirculantError::BadParameter { name, value } => {
                write!(f, "{name} = {value}: must be a finite number >= 0")
            }
        }
    }
}

impl std::error::Error for CirculantError {}

/// Per-component FFT work buffers.
struct Scratch {
    real: Vec<f64>,
    spec: Vec<Complex64>,
    lines: Vec<Complex64>,
    fft_scratch: Vec<Complex64>,
}

/// A symmetric positive definite circulant operator with an FFT solver.
pub struct CirculantOperator<const D: usize> {
    grid: Grid<D>,
    terms: Vec<SeparableTerm<D>>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    /// Forward and inverse complex FFTs along axes 1..D.
    fwd: Vec<Arc<dyn Fft<f64>>>,
    inv: Vec<Arc<dyn Fft<f64>>>,
    /// $1 / (N \sigma)$ on the half spectrum, natural order (axis 0 fastest, length n_0/2+1).
    inv_symbol: Vec<f64>,
    /// In 2D, `inv_symbol` transposed (axis 1 fastest): the symbol is applied between the
    /// axis-1 transforms, in their line layout, which saves two transposes per solve. In 3D,
    /// in the order of the axis-2 lines ([`fft3d::line_order`]).
    inv_symbol_t: Vec<f64>,
    spec_dims: [usize; D],
    scratch: Vec<Scratch>,
}

impl<const D: usize> Clone for CirculantOperator<D> {
    fn clone(&self) -> Self {
        Self::new(self.grid.clone(), self.terms.clone()).expect("operator was valid")
    }
}

impl<const D: usize> fmt::Debug for CirculantOperator<D> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CirculantOperator")
            .field("grid", &self.grid)
            .field("terms", &self.terms)
            .finish_non_exhaustive()
    }
}

/// Symbol of a symmetric 1D stencil at angle `theta`.
fn symbol_1d(stencil: &[f64], theta: f64) -> f64 {
    let mut s = stencil.first().copied().unwrap_or(0.0);
    for (r, c) in stencil.iter().enumerate().skip(1) {
        s += 2.0 * c * (r as f64 * theta).cos();
    }
    s
}

/// The symbol (eigenvalue) $\sum_{\text{terms}} \text{coef} \prod_a \sigma_a(\theta_a)$,
/// $\theta_a = 2\pi\,\text{mode}_a / n_a$, of the operator `terms` on a grid with `cells`
/// nodes per axis at Fourier mode `mode` (each entry in `0..n_a`): the value
/// [`CirculantOperator::solve`] divides by, computed in the same order of operations, so
/// a distributed solve (the `vpm-distributed` crate) that divides by it gets the same bits.
pub fn symbol<const D: usize>(terms: &[SeparableTerm<D>], cells: [usize; D], mode: [usize; D]) -> f64 {
    let mut s = 0.0;
    for t in terms {
        let mut prod = t.coef;
        for a in 0..D {
            let theta = 2.0 * std::f64::consts::PI * mode[a] as f64 / cells[a] as f64;
            prod *= symbol_1d(&t.stencils[a], theta);
        }
        s += prod;
    }
    s
}

impl<const D: usize> CirculantOperator<D> {
    /// Build the operator and its FFT plans; fails if it is not SPD.
    pub fn new(grid: Grid<D>, terms: Vec<SeparableTerm<D>>) -> Result<Self, CirculantError> {
        if terms.is_empty() {
            return Err(CirculantError::Empty);
        }
        let cells = grid.cells();
        for t in &terms {
            for a in 0..D {
                let radius = t.stencils[a].len().saturating_sub(1);
                if 2 * radius >= cells[a] && radius > 0 {
                    return Err(CirculantError::StencilTooWide { axis: a, radius, cells: cells[a] });
                }
            }
        }
        let mut spec_dims = cells;
        spec_dims[0] = cells[0] / 2 + 1;
        let spec_len: usize = spec_dims.iter().product();
        let total = grid.nodes() as f64;
        let mut inv_symbol = vec![0.0; spec_len];
        // Per-axis 1D symbols of every term.
        let sym1: Vec<[Vec<f64>; D]> = terms
            .iter()
            .map(|t| {
                std::array::from_fn(|a| {
                    (0..spec_dims[a])
                        .map(|j| {
                            let theta = 2.0 * std::f64::consts::PI * j as f64 / cells[a] as f64;
                            symbol_1d(&t.stencils[a], theta)
                        })
                        .collect()
                })
            })
            .collect();
        for (idx, slot) in inv_symbol.iter_mut().enumerate() {
            let mut rest = idx;
            let mut mode = [0usize; D];
            for a in 0..D {
                mode[a] = rest % spec_dims[a];
                rest /= spec_dims[a];
            }
            let mut s = 0.0;
            for (t, sy) in terms.iter().zip(&sym1) {
                let mut prod = t.coef;
                for a in 0..D {
                    prod *= sy[a][mode[a]];
                }
                s += prod;
            }
            if !(s.is_finite() && s > 0.0) {
                return Err(CirculantError::NotPositiveDefinite { mode: mode.to_vec(), symbol: s });
            }
            *slot = 1.0 / (s * total);
        }
        let mut rplanner = RealFftPlanner::<f64>::new();
        let r2c = rplanner.plan_fft_forward(cells[0]);
        let c2r = rplanner.plan_fft_inverse(cells[0]);
        let mut cplanner = FftPlanner::<f64>::new();
        let fwd: Vec<_> = (1..D).map(|a| cplanner.plan_fft_forward(cells[a])).collect();
        let inv: Vec<_> = (1..D).map(|a| cplanner.plan_fft_inverse(cells[a])).collect();
        let fft_scratch_len = fwd
            .iter()
            .chain(&inv)
            .map(|p| p.get_inplace_scratch_len())
            .chain([r2c.get_scratch_len(), c2r.get_scratch_len()])
            .max()
            .unwrap_or(0);
        // One scratch per component solved at once (3D: one, each solve parallel inside).
        let slots = if D == 3 { 1 } else { D };
        let scratch = (0..slots)
            .map(|_| Scratch {
                real: vec![0.0; grid.nodes()],
                spec: vec![Complex64::default(); spec_len],
                lines: vec![Complex64::default(); spec_len],
                fft_scratch: vec![Complex64::default(); fft_scratch_len],
            })
            .collect();
        let inv_symbol_t = match D {
            2 => {
                let (m0, n1) = (spec_dims[0], spec_dims[1]);
                let mut t = vec![0.0; spec_len];
                transpose::transpose(&inv_symbol, &mut t, m0, n1);
                t
            }
            3 => fft3d::line_order(&inv_symbol, spec_dims[0] * spec_dims[1], spec_dims[2]),
            _ => Vec::new(),
        };
        Ok(Self { grid, terms, r2c, c2r, fwd, inv, inv_symbol, inv_symbol_t, spec_dims, scratch })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid<D> {
        &self.grid
    }

    /// The separable terms.
    pub fn terms(&self) -> &[SeparableTerm<D>] {
        &self.terms
    }

    /// Apply the operator to one scalar field: `out = H u` (real-space stencils).
    pub fn apply_scalar(&self, u: &[f64], out: &mut [f64]) {
        let n = self.grid.nodes();
        assert_eq!(u.len(), n);
        assert_eq!(out.len(), n);
        let cells = self.grid.cells();
        out.iter_mut().for_each(|x| *x = 0.0);
        for t in &self.terms {
            let radii: [usize; D] = std::array::from_fn(|a| t.stencils[a].len().saturating_sub(1));
            for (k, o) in out.iter_mut().enumerate() {
                let idx = self.grid.unflat(k);
                // Odometer over offsets in [-r_a, r_a].
                let mut off = [0i64; D];
                for a in 0..D {
                    off[a] = -(radii[a] as i64);
                }
                let mut acc = 0.0;
                'offsets: loop {
                    let mut w = 1.0;
                    let mut nb = [0usize; D];
                    for a in 0..D {
                        w *= t.stencils[a][off[a].unsigned_abs() as usize];
                        nb[a] = (idx[a] as i64 + off[a]).rem_euclid(cells[a] as i64) as usize;
                    }
                    acc += w * u[self.grid.flat(nb)];
                    for a in 0..D {
                        off[a] += 1;
                        if off[a] <= radii[a] as i64 {
                            continue 'offsets;
                        }
                        off[a] = -(radii[a] as i64);
                    }
                    break;
                }
                *o += t.coef * acc;
            }
        }
    }

    /// Apply the operator to every component of a field.
    pub fn apply(&self, u: &GridField<D>, out: &mut GridField<D>) {
        for c in 0..D {
            self.apply_scalar(u.component(c), out.component_mut(c));
        }
    }

    /// Solve `H u = b` for every component (components in parallel; in 3D each component
    /// is parallel inside too, [`fft3d`]).
    pub fn solve(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        if D == 3 {
            for (c, out) in u.components_mut().into_iter().enumerate() {
                self.solve_3d(0, b.component(c), out);
            }
            return;
        }
        let inv_symbol = if D == 2 { &self.inv_symbol_t } else { &self.inv_symbol };
        let spec_dims = self.spec_dims;
        let r2c = &self.r2c;
        let c2r = &self.c2r;
        let fwd = &self.fwd;
        let inv = &self.inv;
        let outs = u.components_mut();
        self.scratch.par_iter_mut().zip(outs.into_par_iter()).enumerate().for_each(|(c, (s, out))| {
            s.real.copy_from_slice(b.component(c));
            solve_one(r2c, c2r, fwd, inv, inv_symbol, &spec_dims, s, out);
        });
    }

    /// Solve `H u = b` for one scalar field (`b`, `u`: one value per node).
    pub fn solve_scalar(&mut self, b: &[f64], u: &mut [f64]) {
        if D == 3 {
            return self.solve_3d(0, b, u);
        }
        let inv_symbol = if D == 2 { &self.inv_symbol_t } else { &self.inv_symbol };
        let s = &mut self.scratch[0];
        s.real.copy_from_slice(b);
        solve_one(&self.r2c, &self.c2r, &self.fwd, &self.inv, inv_symbol, &self.spec_dims, s, u);
    }
}

impl<const D: usize> CirculantOperator<D> {
    /// The 3D solve of one field with scratch `slot` ([`fft3d::solve`]).
    fn solve_3d(&mut self, slot: usize, b: &[f64], u: &mut [f64]) {
        let cells = self.grid.cells();
        let s = &mut self.scratch[slot];
        let plans = fft3d::Plans {
            r2c: &self.r2c,
            c2r: &self.c2r,
            fwd: [&self.fwd[0], &self.fwd[1]],
            inv: [&self.inv[0], &self.inv[1]],
            scratch_len: s.fft_scratch.len(),
        };
        s.real.copy_from_slice(b);
        let dims = [cells[0], cells[1], cells[2]];
        fft3d::solve(&plans, &self.inv_symbol_t, dims, &mut s.real, (&mut s.spec, &mut s.lines), u);
    }
}

/// Gather the lines along `axis` (stride `stride`, length `n`) of `spec` into `lines`
/// (each line contiguous), or scatter them back when `back` is true.
fn transpose_lines(spec: &mut [Complex64], lines: &mut [Complex64], stride: usize, n: usize, back: bool) {
    let total = spec.len();
    let outer = total / (stride * n);
    let mut l = 0;
    for o in 0..outer {
        for i in 0..stride {
            let start = o * stride * n + i;
            let line = &mut lines[l * n..(l + 1) * n];
            for (j, x) in line.iter_mut().enumerate() {
                let p = start + j * stride;
                if back {
                    spec[p] = *x;
                } else {
                    *x = spec[p];
                }
            }
            l += 1;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn solve_one<const D: usize>(
    r2c: &Arc<dyn RealToComplex<f64>>,
    c2r: &Arc<dyn ComplexToReal<f64>>,
    fwd: &[Arc<dyn Fft<f64>>],
    inv: &[Arc<dyn Fft<f64>>],
    inv_symbol: &[f64],
    spec_dims: &[usize; D],
    s: &mut Scratch,
    out: &mut [f64],
) {
    let n0 = r2c.len();
    let m0 = spec_dims[0];
    let rows = s.real.len() / n0;
    for r in 0..rows {
        r2c.process_with_scratch(
            &mut s.real[r * n0..(r + 1) * n0],
            &mut s.spec[r * m0..(r + 1) * m0],
            &mut s.fft_scratch,
        )
        .expect("FFT buffer sizes are fixed at construction");
    }
    if D == 2 {
        // Rows → (transpose) columns as contiguous lines → forward, symbol, inverse → back.
        let n1 = spec_dims[1];
        transpose::transpose(&s.spec, &mut s.lines, m0, n1);
        fwd[0].process_with_scratch(&mut s.lines, &mut s.fft_scratch);
        for (x, &w) in s.lines.iter_mut().zip(inv_symbol) {
            *x *= w;
        }
        inv[0].process_with_scratch(&mut s.lines, &mut s.fft_scratch);
        transpose::transpose(&s.lines, &mut s.spec, n1, m0);
        inverse_rows(c2r, m0, n0, rows, s, out);
        return;
    }
    let mut stride = m0;
    for a in 1..D {
        let n = spec_dims[a];
        transpose_lines(&mut s.spec, &mut s.lines, stride, n, false);
        fwd[a - 1].process_with_scratch(&mut s.lines, &mut s.fft_scratch);
        transpose_lines(&mut s.spec, &mut s.lines, stride, n, true);
        stride *= n;
    }
    for (x, &w) in s.spec.iter_mut().zip(inv_symbol) {
        *x *= w;
    }
    for a in (1..D).rev() {
        let n = spec_dims[a];
        stride /= n;
        transpose_lines(&mut s.spec, &mut s.lines, stride, n, false);
        inv[a - 1].process_with_scratch(&mut s.lines, &mut s.fft_scratch);
        transpose_lines(&mut s.spec, &mut s.lines, stride, n, true);
    }
    inverse_rows(c2r, m0, n0, rows, s, out);
}

/// The inverse real FFTs along axis 0, from `s.spec` into `out`.
fn inverse_rows(
    c2r: &Arc<dyn ComplexToReal<f64>>,
    m0: usize,
    n0: usize,
    rows: usize,
    s: &mut Scratch,
    out: &mut [f64],
) {
    for r in 0..rows {
        let row = &mut s.spec[r * m0..(r + 1) * m0];
        // The inverse real FFT needs exactly real DC (and Nyquist) terms; round-off in the
        // other axes' transforms leaves ~1e-17 imaginary parts there.
        row[0].im = 0.0;
        if n0 % 2 == 0 {
            row[m0 - 1].im = 0.0;
        }
        c2r.process_with_scratch(row, &mut out[r * n0..(r + 1) * n0], &mut s.fft_scratch)
            .expect("FFT buffer sizes are fixed at construction");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::fe;

    /// The public [`symbol`] is the eigenvalue `new` divides by, bit for bit (2D, odd axis).
    #[test]
    fn public_symbol_is_the_solve_symbol() {
        let grid = Grid::new([7, 6], [1.0, 0.8]).unwrap();
        let mut terms = fe::mass(&grid, 1.0);
        terms.extend(fe::stiffness(&grid, 0.04));
        let op = CirculantOperator::new(grid.clone(), terms.clone()).unwrap();
        let m0 = op.spec_dims[0];
        for (idx, &inv) in op.inv_symbol.iter().enumerate() {
            let s = symbol(&terms, grid.cells(), [idx % m0, idx / m0]);
            assert_eq!(1.0 / (s * grid.nodes() as f64), inv, "mode {idx}");
        }
    }

    /// The 3D solve (parallel inside each field) inverts the stencil apply, on grids with
    /// odd and even axes, and gives the same bits on one thread and on two.
    #[test]
    fn solve_3d_inverts_the_operator_on_any_thread_count() {
        for cells in [[8, 6, 10], [7, 5, 9], [4, 4, 4]] {
            let grid = Grid::new(cells, [1.0, 0.8, 1.3]).unwrap();
            let mut terms = fe::mass(&grid, 1.0);
            terms.extend(fe::stiffness(&grid, 0.05));
            let n = grid.nodes();
            let b: Vec<f64> = (0..3 * n).map(|k| ((k as f64) * 0.37).sin() + 0.1).collect();
            let b = GridField::<3>::from_vec(n, b);
            let solve_on = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut op = CirculantOperator::new(grid.clone(), terms.clone()).unwrap();
                let mut u = GridField::<3>::zeros(n);
                pool.install(|| op.solve(&b, &mut u));
                (op, u)
            };
            let (op, u) = solve_on(2);
            let mut hu = GridField::<3>::zeros(n);
            op.apply(&u, &mut hu);
            let err = (0..3)
                .flat_map(|c| {
                    hu.component(c).iter().zip(b.component(c)).map(|(x, y)| (x - y).abs()).collect::<Vec<_>>()
                })
                .fold(0.0, f64::max);
            assert!(err < 1e-12, "{cells:?}: |H u - b| = {err:e}");
            assert_eq!(solve_on(1).1.as_slice(), u.as_slice(), "{cells:?}: thread count changed the bits");
            let mut one = vec![0.0; n];
            let mut op = op;
            op.solve_scalar(b.component(1), &mut one);
            assert_eq!(one.as_slice(), u.component(1), "{cells:?}: solve_scalar differs from solve");
        }
    }
}
