//! Tensor-product stencil visits: the inner loops shared by every particle–grid pass.
//!
//! Particles address a *padded* grid, $n_a + W - 1$ nodes per axis, so a stencil is a
//! contiguous box and the innermost loop runs over consecutive memory without modulo.

use super::{kernels2d, kernels3d};

/// One particle's stencil on the padded grid: the padded flat index of its first node and,
/// per axis, the 1D weights `w[a*W + j]` and derivatives `dw[a*W + j]` (physical units).
pub(crate) struct Stencil<'a> {
    pub first: usize,
    pub w: &'a [f64],
    pub dw: &'a [f64],
}

/// Visit every node of a particle's stencil: `f(k, ψ_k, ∇ψ_k)` with `k` a padded flat index.
/// `width` is the basis width (a constant after monomorphization) and `strides` the padded
/// strides.
#[inline(always)]
pub(crate) fn visit<const D: usize, F: FnMut(usize, f64, [f64; D])>(
    s: &Stencil<'_>,
    width: usize,
    strides: &[usize; D],
    mut f: F,
) {
    let w = width;
    if D == 1 {
        for j in 0..w {
            let mut g = [0.0; D];
            g[0] = s.dw[j];
            f(s.first + j, s.w[j], g);
        }
    } else if D == 2 {
        for j1 in 0..w {
            let row = s.first + j1 * strides[1];
            let w1 = s.w[w + j1];
            let d1 = s.dw[w + j1];
            for j0 in 0..w {
                let w0 = s.w[j0];
                let mut g = [0.0; D];
                g[0] = s.dw[j0] * w1;
                g[1] = w0 * d1;
                f(row + j0, w0 * w1, g);
            }
        }
    } else {
        // General dimension: odometer over the W^D offsets.
        let mut j = [0usize; D];
        loop {
            let mut k = s.first;
            let mut wt = 1.0;
            for a in 0..D {
                k += j[a] * strides[a];
                wt *= s.w[a * w + j[a]];
            }
            let mut g = [0.0; D];
            for (c, gc) in g.iter_mut().enumerate() {
                let mut prod = 1.0;
                for a in 0..D {
                    prod *= if a == c { s.dw[a * w + j[a]] } else { s.w[a * w + j[a]] };
                }
                *gc = prod;
            }
            f(k, wt, g);
            if !advance(&mut j, w) {
                return;
            }
        }
    }
}

/// Visit every node with the Hessian of $\psi_k$: `f(k, ∇∇ψ_k)`; `d2w[a*W + j]` holds the
/// second derivatives of the 1D weights.
#[inline(always)]
pub(crate) fn visit_hessian<const D: usize, F: FnMut(usize, &[[f64; D]; D])>(
    s: &Stencil<'_>,
    d2w: &[f64],
    width: usize,
    strides: &[usize; D],
    mut f: F,
) {
    let w = width;
    let mut j = [0usize; D];
    loop {
        let mut k = s.first;
        for a in 0..D {
            k += j[a] * strides[a];
        }
        let mut hess = [[0.0; D]; D];
        for (r, row) in hess.iter_mut().enumerate() {
            for (c, entry) in row.iter_mut().enumerate() {
                let mut prod = 1.0;
                for a in 0..D {
                    let i = a * w + j[a];
                    prod *= if a == r && a == c {
                        d2w[i]
                    } else if a == r || a == c {
                        s.dw[i]
                    } else {
                        s.w[i]
                    };
                }
                *entry = prod;
            }
        }
        f(k, &hess);
        if !advance(&mut j, w) {
            return;
        }
    }
}

/// Next multi-index of an odometer with `w` values per digit; false after the last.
#[inline(always)]
fn advance<const D: usize>(j: &mut [usize; D], w: usize) -> bool {
    for digit in j.iter_mut() {
        *digit += 1;
        if *digit < w {
            return true;
        }
        *digit = 0;
    }
    false
}

/// Velocity and gradient of padded field `pu` at one particle: 1D inline, 2D and 3D by the
/// fixed-width row-factored kernels of [`kernels2d`] and [`kernels3d`], other dimensions by
/// the odometer visit.
#[inline(always)]
pub(crate) fn gather_one<const D: usize, const V: bool, const A: bool>(
    pu: &[f64],
    len: usize,
    s: &Stencil<'_>,
    width: usize,
    strides: &[usize; D],
) -> ([f64; D], [[f64; D]; D]) {
    let mut v = [0.0; D];
    let mut a = [[0.0; D]; D];
    let w = width;
    if D == 1 {
        let r = &pu[s.first..s.first + w];
        let (w0, d0) = (&s.w[..w], &s.dw[..w]);
        for j in 0..w {
            v[0] += w0[j] * r[j];
            a[0][0] += d0[j] * r[j];
        }
        return (v, a);
    }
    if D == 2 {
        let (u0, u1) = pu.split_at(len);
        let (f, st1) = (s.first, strides[1]);
        let fixed = match w {
            2 => Some(kernels2d::gather::<2, V, A>(u0, u1, f, st1, s.w, s.dw)),
            3 => Some(kernels2d::gather::<3, V, A>(u0, u1, f, st1, s.w, s.dw)),
            4 => Some(kernels2d::gather4::<V, A>(u0, u1, f, st1, s.w, s.dw)),
            5 => Some(kernels2d::gather::<5, V, A>(u0, u1, f, st1, s.w, s.dw)),
            _ => None,
        };
        if let Some((v2, a2)) = fixed {
            v[..2].copy_from_slice(&v2);
            for i in 0..2 {
                a[i][..2].copy_from_slice(&a2[i]);
            }
            return (v, a);
        }
    }
    if D == 3 {
        let u = [&pu[..len], &pu[len..2 * len], &pu[2 * len..3 * len]];
        let (f, st) = (s.first, (strides[1], strides[2]));
        let fixed = match w {
            2 => Some(kernels3d::gather::<2, V, A>(u, f, st, s.w, s.dw)),
            3 => Some(kernels3d::gather::<3, V, A>(u, f, st, s.w, s.dw)),
            4 => Some(kernels3d::gather4::<V, A>(u, f, st, s.w, s.dw)),
            5 => Some(kernels3d::gather::<5, V, A>(u, f, st, s.w, s.dw)),
            _ => None,
        };
        if let Some((v3, a3)) = fixed {
            v.copy_from_slice(&v3[..D]);
            for i in 0..D {
                a[i].copy_from_slice(&a3[i][..D]);
            }
            return (v, a);
        }
    }
    visit::<D, _>(s, width, strides, |k, wt, g| {
        for i in 0..D {
            let ui = pu[i * len + k];
            if V {
                v[i] += wt * ui;
            }
            if A {
                for j in 0..D {
                    a[i][j] += ui * g[j];
                }
            }
        }
    });
    (v, a)
}

/// Gradient $\nabla[f]^P$ of a padded scalar field at one particle: `pf` holds `f` as its
/// first component (`len` nodes) and, in 3D, zeros in the next two. The same operations as
/// the first row of [`gather_one`]'s gradient of the field $(f, 0, \dots)$, so the same bits:
/// 1D inline, 2D by the one-component kernels of [`kernels2d`], otherwise [`gather_one`].
#[inline(always)]
pub(crate) fn gradient_one<const D: usize>(
    pf: &[f64],
    len: usize,
    s: &Stencil<'_>,
    width: usize,
    strides: &[usize; D],
) -> [f64; D] {
    let mut g = [0.0; D];
    if D == 1 {
        let r = &pf[s.first..s.first + width];
        for j in 0..width {
            g[0] += s.dw[j] * r[j];
        }
        return g;
    }
    if D == 2 {
        let (f, st1, pf) = (s.first, strides[1], &pf[..len]);
        let fixed = match width {
            2 => Some(kernels2d::gradient::<2>(pf, f, st1, s.w, s.dw)),
            3 => Some(kernels2d::gradient::<3>(pf, f, st1, s.w, s.dw)),
            4 => Some(kernels2d::gradient4(pf, f, st1, s.w, s.dw)),
            5 => Some(kernels2d::gradient::<5>(pf, f, st1, s.w, s.dw)),
            _ => None,
        };
        if let Some(g2) = fixed {
            g[..2].copy_from_slice(&g2);
            return g;
        }
    }
    gather_one::<D, false, true>(pf, len, s, width, strides).1[0]
}

/// Add $c\,\psi_k$ over one particle's stencil into one padded scalar field `b` (`len`
/// nodes): one component of the vector scatter, the same bits (fixed-width kernels in 2D and
/// 3D, the visit otherwise).
#[inline(always)]
pub(crate) fn scatter_scalar<const D: usize>(
    b: &mut [f64],
    s: &Stencil<'_>,
    width: usize,
    strides: &[usize; D],
    c: f64,
) {
    if D == 1 {
        let r = &mut b[s.first..s.first + width];
        for j in 0..width {
            r[j] += s.w[j] * c;
        }
        return;
    }
    if D == 2 {
        let (f, st1) = (s.first, strides[1]);
        match width {
            2 => return kernels2d::scatter_scalar::<2>(b, f, st1, s.w, c),
            3 => return kernels2d::scatter_scalar::<3>(b, f, st1, s.w, c),
            4 => return kernels2d::scatter4_scalar(b, f, st1, s.w, c),
            5 => return kernels2d::scatter_scalar::<5>(b, f, st1, s.w, c),
            _ => {}
        }
    }
    if D == 3 {
        let (f, st) = (s.first, (strides[1], strides[2]));
        match width {
            2 => return kernels3d::scatter_scalar::<2>(b, f, st, s.w, c),
            3 => return kernels3d::scatter_scalar::<3>(b, f, st, s.w, c),
            4 => return kernels3d::scatter4_scalar(b, f, st, s.w, c),
            5 => return kernels3d::scatter_scalar::<5>(b, f, st, s.w, c),
            _ => {}
        }
    }
    visit::<D, _>(s, width, strides, |k, wt, _| b[k] += wt * c);
}
