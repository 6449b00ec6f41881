//! The mesh's own kernel $K_h(x, y) = \psi(x)^\top H^{-1} \psi(y)$ and its derivatives.
//!
//! For a circulant $H$ the inverse is the lattice Green's function
//! $(H^{-1})_{kl} = g_{k-l}$, one solve $g = H^{-1} e_0$ (the table). With tensor-product
//! B-splines, $K_h(x,y) = \sum_{k,l}\psi_k(x)\psi_l(y)\,g_{k-l}$ collapses along each axis to
//! a convolution of the two particles' weights: with $c_a(o) = \sum_{r-s=o} w_{x,a}(r)\,w_{y,a}(s)$
//! and $\Delta_a$ the difference of their base nodes,
//! $$K_h(x,y) = \sum_{o} \prod_a c_a(o_a)\; g_{\Delta + o},$$
//! $(2W-1)^D$ terms for a basis of width $W$ (7 in 1D for the cubic). Derivatives replace an
//! axis' factor by the convolution of the weights' derivatives.

use super::NearFieldError;
use crate::basis::{Weights1d, MAX_WIDTH};
use crate::grid::{Grid, GridField};
use crate::lagrangian::FluidLagrangian;

/// $K_h$ at a pair $(x, y)$ with $\nabla_x K_h$, $\nabla_y K_h$, $\nabla_x\nabla_x K_h$ and
/// $\nabla_y\nabla_x K_h$ (`h11[j][k]` $= \partial_{x_k}\partial_{x_j} K_h$, `h21[j][k]`
/// $= \partial_{y_k}\partial_{x_j} K_h$).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MeshPair<const D: usize> {
    pub value: f64,
    pub g1: [f64; D],
    pub g2: [f64; D],
    pub h11: [[f64; D]; D],
    pub h21: [[f64; D]; D],
}

/// Per axis, the five weight convolutions of one pair: value, $\partial_x$, $\partial_y$,
/// $\partial_x^2$, $\partial_y\partial_x$, over offsets $o = -(W-1)..=W-1$.
#[derive(Clone, Copy)]
struct AxisConv {
    delta: i64,
    c: [[f64; 2 * MAX_WIDTH - 1]; 5],
}

/// The lattice Green's function of a circulant quadratic Lagrangian and the basis.
#[derive(Clone, Debug)]
pub(crate) struct MeshKernel<const D: usize> {
    grid: Grid<D>,
    green: Vec<f64>,
    weights: fn(f64) -> Weights1d,
    width: usize,
}

impl<const D: usize> MeshKernel<D> {
    /// The table $g = H^{-1} e_0$ from one inverse Legendre solve of `lag`, checked to be
    /// translation invariant (circulant) by a second solve at another node.
    pub fn new<L: FluidLagrangian<D>>(
        lag: &mut L,
        weights: fn(f64) -> Weights1d,
        width: usize,
    ) -> Result<Self, NearFieldError> {
        if lag.uses_density() {
            return Err(NearFieldError::UsesDensity);
        }
        let grid = lag.grid().clone();
        let nodes = grid.nodes();
        let solve = |lag: &mut L, at: usize| -> Result<GridField<D>, NearFieldError> {
            let mut b = GridField::<D>::zeros(nodes);
            b.component_mut(0)[at] = 1.0;
            let mut u = GridField::<D>::zeros(nodes);
            lag.velocity(&b, &[], &mut u).map_err(NearFieldError::Lagrangian)?;
            Ok(u)
        };
        let u0 = solve(lag, 0)?;
        let shift: [usize; D] = std::array::from_fn(|a| grid.cells()[a] / 3);
        let u1 = solve(lag, grid.flat(shift))?;
        let green = u0.component(0).to_vec();
        let scale = green.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut deviation = 0.0f64;
        for k in 0..nodes {
            let idx = grid.unflat(k);
            let moved: [usize; D] = std::array::from_fn(|a| (idx[a] + shift[a]) % grid.cells()[a]);
            deviation = deviation.max((u1.component(0)[grid.flat(moved)] - green[k]).abs());
            for c in 1..D {
                deviation = deviation.max(u0.component(c)[k].abs());
            }
        }
        if deviation.is_nan() || deviation > 1e-10 * scale {
            return Err(NearFieldError::NotTranslationInvariant { deviation: deviation / scale });
        }
        Ok(Self { grid, green, weights, width })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid<D> {
        &self.grid
    }

    /// The table $g = H^{-1}e_0$ (node order of the grid).
    pub fn green(&self) -> &[f64] {
        &self.green
    }

    /// The basis' weights and width.
    pub fn basis(&self) -> (fn(f64) -> Weights1d, usize) {
        (self.weights, self.width)
    }

    /// The basis weights of every particle along every axis (`n D` entries).
    pub fn weights_of(&self, q: &[f64], out: &mut Vec<Weights1d>) {
        let h = self.grid.spacing();
        out.clear();
        out.extend(q.chunks_exact(D).flat_map(|x| (0..D).map(move |a| (self.weights)(x[a] / h[a]))));
    }

    /// One axis' convolutions of the weights `wx`, `wy` (the first `terms` of the five).
    fn axis(&self, a: usize, wx: &Weights1d, wy: &Weights1d, terms: usize) -> AxisConv {
        let h = self.grid.spacing()[a];
        let w = self.width;
        let mut c = [[0.0; 2 * MAX_WIDTH - 1]; 5];
        for r in 0..w {
            for s in 0..w {
                let o = r + w - 1 - s;
                c[0][o] += wx.w[r] * wy.w[s];
                c[1][o] += wx.dw[r] * wy.w[s];
                if terms > 2 {
                    c[2][o] += wx.w[r] * wy.dw[s];
                    c[3][o] += wx.d2w[r] * wy.w[s];
                    c[4][o] += wx.dw[r] * wy.dw[s];
                }
            }
        }
        // Grid units to physical ones.
        let scale = [1.0, 1.0 / h, 1.0 / h, 1.0 / (h * h), 1.0 / (h * h)];
        for (row, s) in c.iter_mut().zip(scale).take(terms) {
            row.iter_mut().for_each(|x| *x *= s);
        }
        AxisConv { delta: wx.base - wy.base, c }
    }

    /// $K_h(x, y)$ and its derivatives from the weights of $x$ and $y$ (`D` each, from
    /// [`weights_of`](Self::weights_of)); only the value and $\nabla_x K_h$ unless `second`.
    pub fn pair(&self, wx: &[Weights1d], wy: &[Weights1d], second: bool) -> MeshPair<D> {
        let terms = if second { 5 } else { 2 };
        let conv: [AxisConv; D] = std::array::from_fn(|a| self.axis(a, &wx[a], &wy[a], terms));
        let span = 2 * self.width - 1;
        let cells = self.grid.cells();
        // The wrapped node index of every offset along every axis, times the axis' stride
        // (one remainder per axis, not per term).
        let mut index = [[0usize; 2 * MAX_WIDTH - 1]; D];
        for a in 0..D {
            let n = cells[a];
            let stride = self.grid.stride(a);
            let mut k = (conv[a].delta - (self.width as i64 - 1)).rem_euclid(n as i64) as usize;
            for slot in index[a].iter_mut().take(span) {
                *slot = k * stride;
                k += 1;
                if k == n {
                    k = 0;
                }
            }
        }
        let mut out =
            MeshPair { value: 0.0, g1: [0.0; D], g2: [0.0; D], h11: [[0.0; D]; D], h21: [[0.0; D]; D] };
        let total = span.pow(D as u32);
        for flat in 0..total {
            let mut rest = flat;
            let o: [usize; D] = std::array::from_fn(|_| {
                let v = rest % span;
                rest /= span;
                v
            });
            let node: usize = (0..D).map(|a| index[a][o[a]]).sum();
            let g = self.green[node];
            // Product over the axes of the factor `which[a]` of each axis.
            let prod =
                |which: [usize; D]| -> f64 { (0..D).map(|a| conv[a].c[which[a]][o[a]]).product::<f64>() * g };
            out.value += prod([0; D]);
            for j in 0..D {
                let mut w = [0; D];
                w[j] = 1;
                out.g1[j] += prod(w);
                if !second {
                    continue;
                }
                w[j] = 2;
                out.g2[j] += prod(w);
                for k in 0..D {
                    let (mut a11, mut a21) = ([0; D], [0; D]);
                    if j == k {
                        a11[j] = 3;
                        a21[j] = 4;
                    } else {
                        a11[j] = 1;
                        a11[k] = 1;
                        a21[j] = 1;
                        a21[k] = 2;
                    }
                    out.h11[j][k] += prod(a11);
                    out.h21[j][k] += prod(a21);
                }
            }
        }
        out
    }

    /// The mesh velocity fields of a unit momentum at $x$ and their gradients in $x$ on a
    /// window of nodes around $x$ (the hot path of the first-order entries): for node $l$
    /// of the window, `win[0]` holds $(H^{-1}\psi(x))_l = \sum_k\psi_k(x)\,g_{k-l}$ and
    /// `win[1 + j]` its $\partial_{x_j}$. The window starts `reach + 1` nodes before $x$'s
    /// base node and spans `width + 2 reach + 2` per axis; [`pair_from_window`](Self::pair_from_window)
    /// then costs $W^D$ products per value instead of $(2W-1)^D$ convolution terms.
    pub fn window(&self, wx: &[Weights1d], reach: [usize; D], win: &mut Window<D>) {
        let cells = self.grid.cells();
        let w = self.width;
        win.span = std::array::from_fn(|a| w + 2 * reach[a] + 2);
        win.lo = std::array::from_fn(|a| wx[a].base - reach[a] as i64 - 1);
        let size: usize = win.span.iter().product();
        win.values.clear();
        win.values.resize((1 + D) * size, 0.0);
        let h = self.grid.spacing();
        let stencil = w.pow(D as u32);
        for slot in 0..size {
            let mut rest = slot;
            let l: [i64; D] = std::array::from_fn(|a| {
                let v = rest % win.span[a];
                rest /= win.span[a];
                win.lo[a] + v as i64
            });
            let (mut v, mut g) = (0.0, [0.0; D]);
            for flat in 0..stencil {
                let mut rest = flat;
                let r: [usize; D] = std::array::from_fn(|_| {
                    let v = rest % w;
                    rest /= w;
                    v
                });
                let node: usize = (0..D)
                    .map(|a| {
                        ((wx[a].base + r[a] as i64 - l[a]).rem_euclid(cells[a] as i64) as usize)
                            * self.grid.stride(a)
                    })
                    .sum();
                let gk = self.green[node];
                let psi: f64 = (0..D).map(|a| wx[a].w[r[a]]).product();
                v += psi * gk;
                for j in 0..D {
                    let dpsi: f64 =
                        (0..D).map(|a| if a == j { wx[a].dw[r[a]] / h[a] } else { wx[a].w[r[a]] }).product();
                    g[j] += dpsi * gk;
                }
            }
            win.values[slot] = v;
            for j in 0..D {
                win.values[(1 + j) * size + slot] = g[j];
            }
        }
    }

    /// $K_h(x, y)$ and $\nabla_x K_h(x, y)$ from $x$'s [`window`](Self::window) and $y$'s
    /// weights; `None` if $y$'s stencil leaves the window.
    pub fn pair_from_window(&self, win: &Window<D>, wy: &[Weights1d]) -> Option<(f64, [f64; D])> {
        let cells = self.grid.cells();
        let w = self.width;
        let mut off = [0usize; D];
        for a in 0..D {
            let o = (wy[a].base - win.lo[a]).rem_euclid(cells[a] as i64) as usize;
            if o + w > win.span[a] {
                return None;
            }
            off[a] = o;
        }
        let size: usize = win.span.iter().product();
        let (mut v, mut g) = (0.0, [0.0; D]);
        for flat in 0..w.pow(D as u32) {
            let mut rest = flat;
            let mut slot = 0;
            let mut stride = 1;
            let mut psi = 1.0;
            for a in 0..D {
                let s = rest % w;
                rest /= w;
                slot += (off[a] + s) * stride;
                stride *= win.span[a];
                psi *= wy[a].w[s];
            }
            v += psi * win.values[slot];
            for j in 0..D {
                g[j] += psi * win.values[(1 + j) * size + slot];
            }
        }
        Some((v, g))
    }
}

/// A particle's window of mesh velocities (see [`MeshKernel::window`]).
#[derive(Clone, Debug)]
pub(crate) struct Window<const D: usize> {
    lo: [i64; D],
    span: [usize; D],
    values: Vec<f64>,
}

impl<const D: usize> Default for Window<D> {
    fn default() -> Self {
        Self { lo: [0; D], span: [0; D], values: Vec::new() }
    }
}
