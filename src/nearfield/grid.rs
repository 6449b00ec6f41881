//! The grid form of the correction ([`super::NearForm::Grid`]): the mesh part of the
//! correction moved onto the grid.
//!
//! The total kernel is
//! $$K_{\text{tot}}(x, y) = K_h(x, y) - K_h^S(x, y) + S(\lvert x-y\rvert)\,G(x-y),\qquad
//! K_h^S(x, y) = \sum_{ij}\psi_i(x)\,\psi_j(y)\,g_{i-j}\,S_n(\lvert i-j\rvert h),$$
//! with $g = H^{-1}e_0$ the lattice Green's function and $S_n$ the node switch,
//! pre-corrected for the smoothing of the two particles' weights (variance $\sigma^2$ each,
//! $h^2/3$ for the cubic B-spline):
//! $$S_n(r) = S(r) - \sigma^2\big(S''(r) + 2S'(r)\,G'(r)/G(r)\big)$$
//! ($S - \tfrac{h^2}{3}(S'' - 2S'/\alpha)$ for the H¹ kernel). Its mesh part is
//! $\psi(x)^\top (H^{-1} - C_S)\,\psi(y)$ with $C_S$ the circulant of $c_k = g_k S_n(|k|h)$:
//! the velocity is one FFT solve with the symbol $1/\sigma_k - \hat c_k$ (the table
//! $g - c$, [`SymbolOperator`]), at no cost per particle, and only the exact $S\,G$ is left
//! to the particles (with the self term $G(0)$). The correction's energy is
//! $H_{\text{near}} = \tfrac12\sum_{a,b}P_aP_b\,S G_{ab} - \tfrac12 b^\top C_S b$,
//! $b = [P]^G$.
//!
//! **Definiteness.** The mesh symbol $1/\sigma_k - \hat c_k$ is negative at some $k$
//! whatever the radii (it is the symbol of the far part $g(1 - S_n)$ alone), so it is not
//! the test. The particle Hamiltonian needs $K_{\text{tot}}$ positive: on the lattice of
//! one particle per cell at the cells' centres it is a circulant, and
//! [`GridPart::lattice_symbol_ratio`] is its smallest symbol over its largest. A
//! non-positive ratio is refused ([`super::NearFieldError::Indefinite`]): on Fig 5 with a
//! cutoff of α and the switch from α/2 it is −3.7e-3 at 4 nodes per α, +2.3e-3 at 8 and
//! +9.1e-4 at 16; with radii of 4 and 2 cells it is negative at 4, 8 and 16.

use super::kernel::Switch;
use crate::basis::Weights1d;
use crate::linalg::symbol::{SymbolError, SymbolOperator};

/// The grid part of the correction on a 1D periodic grid.
#[derive(Debug)]
pub(crate) struct GridPart {
    h: f64,
    weights: fn(f64) -> Weights1d,
    width: usize,
    switch: Switch,
    /// $c_k = g_k S_n(|k|h)$.
    cs: Vec<f64>,
    /// $g_k - c_k$: the mesh part's table.
    total: Vec<f64>,
    /// The velocity solve, symbol $1/\sigma - \hat c$.
    solve: SymbolOperator,
    /// $C_S$ itself (for the energy).
    cs_op: SymbolOperator,
    /// $G(0)$.
    g0: f64,
    /// $G(d)$ for $d \ne 0$ (minimum image), and $G'/G$ at $r > 0$.
    exact: Vec<f64>,
}

/// The variance of the basis' weights about the position, in cells² (averaged over a cell;
/// constant for B-splines of degree ≥ 2).
pub(crate) fn basis_variance(weights: fn(f64) -> Weights1d, width: usize) -> f64 {
    let samples = 16;
    (0..samples)
        .map(|i| {
            let x = (i as f64 + 0.5) / samples as f64;
            let w = weights(x);
            (0..width).map(|r| w.w[r] * (w.base as f64 + r as f64 - x).powi(2)).sum::<f64>()
        })
        .sum::<f64>()
        / samples as f64
}

impl GridPart {
    /// The grid part for the lattice Green's function `green` (node order), the switch, the
    /// basis, and the exact kernel as `g_of(r) = (G(r), G'(r))` for $r \ge 0$ with `g0` = $G(0)$.
    pub fn new(
        green: &[f64],
        switch: Switch,
        h: f64,
        (weights, width): (fn(f64) -> Weights1d, usize),
        g0: f64,
        g_of: impl Fn(f64) -> (f64, f64),
    ) -> Result<Self, SymbolError> {
        let n = green.len();
        let var = basis_variance(weights, width) * h * h;
        let dist = |k: usize| k.min(n - k) as f64 * h;
        let node_switch = |r: f64| -> f64 {
            let (s, ds, d2s) = switch.eval(r);
            let log_derivative = if r > 0.0 && ds != 0.0 {
                let (g, dg) = g_of(r);
                dg / g
            } else {
                0.0
            };
            s - var * (d2s + 2.0 * ds * log_derivative)
        };
        let cs: Vec<f64> = (0..n).map(|k| green[k] * node_switch(dist(k))).collect();
        let total: Vec<f64> = green.iter().zip(&cs).map(|(g, c)| g - c).collect();
        let exact = (0..n).map(|k| if k == 0 { g0 } else { g_of(dist(k)).0 }).collect();
        Ok(Self {
            h,
            weights,
            width,
            switch,
            solve: SymbolOperator::from_table(&total)?,
            cs_op: SymbolOperator::from_table(&cs)?,
            cs,
            total,
            g0,
            exact,
        })
    }

    /// $u = (H^{-1} - C_S)\,b$ (one value per node).
    pub fn velocity(&self, b: &[f64], u: &mut [f64]) {
        self.solve.apply(b, u);
    }

    /// $[P]^G$ of momenta `p` at positions `q`.
    fn spread(&self, q: &[f64], p: &[f64]) -> Vec<f64> {
        let n = self.cs.len() as i64;
        let mut b = vec![0.0; n as usize];
        for (x, pa) in q.iter().zip(p) {
            let w = (self.weights)(x / self.h);
            for r in 0..self.width {
                b[(w.base + r as i64).rem_euclid(n) as usize] += pa * w.w[r];
            }
        }
        b
    }

    /// The grid part's energy $-\tfrac12 b^\top C_S b$ at positions `q`, momenta `p`.
    pub fn energy(&self, q: &[f64], p: &[f64]) -> f64 {
        let b = self.spread(q, p);
        let mut cb = vec![0.0; b.len()];
        self.cs_op.apply(&b, &mut cb);
        -0.5 * b.iter().zip(&cb).map(|(x, y)| x * y).sum::<f64>()
    }

    /// $\sum_{r,s} w_r(x)\,w_s(y)\,t_{\text{base}_x + r - \text{base}_y - s}$ for a table `t`.
    fn mesh_pair(&self, t: &[f64], x: f64, y: f64) -> f64 {
        let n = t.len() as i64;
        let (wx, wy) = ((self.weights)(x / self.h), (self.weights)(y / self.h));
        let mut v = 0.0;
        for r in 0..self.width {
            for s in 0..self.width {
                let k = (wx.base + r as i64 - wy.base - s as i64).rem_euclid(n) as usize;
                v += wx.w[r] * wy.w[s] * t[k];
            }
        }
        v
    }

    /// $K_{\text{tot}}(x, y)$ with the exact kernel `g` ($G(d)$ at the minimum-image
    /// displacement, $d \ne 0$).
    pub fn total_kernel(&self, x: f64, y: f64, g: impl Fn(f64) -> f64) -> f64 {
        let len = self.cs.len() as f64 * self.h;
        let d = x - y - len * ((x - y) / len).round();
        let exact = if d == 0.0 { self.g0 } else { self.switch.eval(d.abs()).0 * g(d) };
        self.mesh_pair(&self.total, x, y) + exact
    }

    /// The smallest over the largest symbol of $K_{\text{tot}}$ on the lattice of one
    /// particle per cell at the cells' centres (see the module docs).
    pub fn lattice_symbol_ratio(&self) -> Result<f64, SymbolError> {
        let n = self.cs.len();
        let (x0, len) = (0.5 * self.h, n as f64 * self.h);
        let table: Vec<f64> = (0..n)
            .map(|k| {
                let x = (x0 + k as f64 * self.h).rem_euclid(len);
                let r = k.min(n - k) as f64 * self.h;
                self.mesh_pair(&self.total, x, x0) + self.switch.eval(r).0 * self.exact[k]
            })
            .collect();
        let symbol = SymbolOperator::from_table(&table)?.symbol();
        let hi = symbol.iter().fold(f64::MIN, |m, &s| m.max(s));
        let lo = symbol.iter().fold(f64::MAX, |m, &s| m.min(s));
        Ok(lo / hi)
    }
}
