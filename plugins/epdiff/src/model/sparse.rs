//! The H¹ matrix assembled element by element into a sparse CSC matrix and factored once
//! with faer's sparse Cholesky.
//!
//! Each cell $[x_c, x_c + h]$ (a box in 2D) is one P1/Q1 element with $2^D$ local nodes
//! (bit $a$ of the local index = upper node along axis $a$). The local matrices are tensor
//! products of the 1D ones,
//! $$M^e = \bigotimes_a \tfrac{h_a}{6}\begin{pmatrix}2&1\\1&2\end{pmatrix}, \qquad
//! K^e = \sum_a \tfrac{1}{h_a}\begin{pmatrix}1&-1\\-1&1\end{pmatrix} \otimes \bigotimes_{b\ne a} \tfrac{h_b}{6}\begin{pmatrix}2&1\\1&2\end{pmatrix},$$
//! and local node indices wrap periodically. This is an independent construction of the
//! same $H$ that [`h1_lagrangian`](super::h1_lagrangian) builds from stencils.

use std::collections::BTreeMap;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use vpm::{Grid, GridField, QuadraticLagrangian};

use super::{validate, ModelError};

/// $H = M + \alpha^2 K$ as a sparse matrix with its Cholesky factor.
pub struct SparseH1<const D: usize> {
    grid: Grid<D>,
    /// CSC storage of the full symmetric matrix.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    val: Vec<f64>,
    llt: Llt<usize, f64>,
    rhs: Mat<f64>,
}

impl<const D: usize> std::fmt::Debug for SparseH1<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseH1").field("grid", &self.grid).field("nnz", &self.val.len()).finish()
    }
}

/// 1D local mass and stiffness entries between local nodes `i, j ∈ {0, 1}`.
fn local_1d(h: f64, i: usize, j: usize) -> (f64, f64) {
    let same = i == j;
    let m = if same { 2.0 * h / 6.0 } else { h / 6.0 };
    let k = if same { 1.0 / h } else { -1.0 / h };
    (m, k)
}

impl<const D: usize> SparseH1<D> {
    /// Assemble and factor $H$; fails on a bad $\alpha$, a grid with fewer than 3 nodes per
    /// axis, or a factorization error.
    pub fn new(grid: &Grid<D>, alpha: f64) -> Result<Self, ModelError> {
        validate(grid, alpha)?;
        let n = grid.nodes();
        let h = grid.spacing();
        let cells = grid.cells();
        let a2 = alpha * alpha;
        let corners = 1usize << D;
        let mut acc: BTreeMap<(usize, usize), f64> = BTreeMap::new();
        for cell in 0..n {
            let base = grid.unflat(cell);
            let node_of = |local: usize| {
                let idx: [usize; D] = std::array::from_fn(|a| (base[a] + ((local >> a) & 1)) % cells[a]);
                grid.flat(idx)
            };
            for li in 0..corners {
                for lj in 0..corners {
                    let mut mass = 1.0;
                    let per_axis: [(f64, f64); D] =
                        std::array::from_fn(|a| local_1d(h[a], (li >> a) & 1, (lj >> a) & 1));
                    for &(m, _) in &per_axis {
                        mass *= m;
                    }
                    let mut stiff = 0.0;
                    for a in 0..D {
                        let mut t = per_axis[a].1;
                        for (b, &(m, _)) in per_axis.iter().enumerate() {
                            if b != a {
                                t *= m;
                            }
                        }
                        stiff += t;
                    }
                    *acc.entry((node_of(lj), node_of(li))).or_insert(0.0) += mass + a2 * stiff;
                }
            }
        }
        // BTreeMap keys are (col, row) sorted: that is CSC order.
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(acc.len());
        let mut val = Vec::with_capacity(acc.len());
        let mut triplets = Vec::with_capacity(acc.len());
        for (&(col, row), &v) in &acc {
            col_ptr[col + 1] += 1;
            row_idx.push(row);
            val.push(v);
            triplets.push(Triplet::new(row, col, v));
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| ModelError::Sparse { reason: format!("assembly: {e:?}") })?;
        let llt = mat
            .sp_cholesky(Side::Lower)
            .map_err(|e| ModelError::Sparse { reason: format!("Cholesky: {e}") })?;
        Ok(Self { grid: grid.clone(), col_ptr, row_idx, val, llt, rhs: Mat::zeros(n, D) })
    }

    /// Stored nonzeros of $H$.
    pub fn nonzeros(&self) -> usize {
        self.val.len()
    }

    /// `out = H u` for one scalar field.
    pub fn apply_scalar(&self, u: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (col, &uc) in u.iter().enumerate() {
            for e in self.col_ptr[col]..self.col_ptr[col + 1] {
                out[self.row_idx[e]] += self.val[e] * uc;
            }
        }
    }
}

impl<const D: usize> QuadraticLagrangian<D> for SparseH1<D> {
    fn grid(&self) -> &Grid<D> {
        &self.grid
    }
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>) {
        for c in 0..D {
            self.apply_scalar(u.component(c), out.component_mut(c));
        }
    }
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        let n = self.grid.nodes();
        for c in 0..D {
            let src = b.component(c);
            for (k, &v) in src.iter().enumerate().take(n) {
                self.rhs[(k, c)] = v;
            }
        }
        self.llt.solve_in_place(self.rhs.as_mut());
        for c in 0..D {
            let dst = u.component_mut(c);
            for (k, v) in dst.iter_mut().enumerate().take(n) {
                *v = self.rhs[(k, c)];
            }
        }
    }
}
