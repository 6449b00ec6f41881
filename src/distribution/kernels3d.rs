//! Fixed-width 3D stencil kernels. A particle's stencil on the padded grid is $W^2$ contiguous
//! rows of $W$ nodes (axis 0 innermost); with $W$ a const generic every row is a `[f64; W]`
//! and, for the cubic ($W = 4$), one SIMD register per row and component.
//!
//! The sums are factored by axis. With $x_c(j_1, j_2)$ the row of component $c$ at offsets
//! $(j_1, j_2)$ on axes 1 and 2, and $w_a$, $w'_a$ the 1D weights and derivatives of axis $a$:
//! $$P^w_c(j_2) = \sum_{j_1} w_1(j_1)\, x_c(j_1, j_2), \qquad
//!   P^d_c(j_2) = \sum_{j_1} w_1'(j_1)\, x_c(j_1, j_2),$$
//! $$R^w_c = \sum_{j_2} w_2(j_2) P^w_c(j_2), \quad R^1_c = \sum_{j_2} w_2(j_2) P^d_c(j_2), \quad
//!   R^2_c = \sum_{j_2} w_2'(j_2) P^w_c(j_2),$$
//! then $v_c = w_0 \cdot R^w_c$, $A_{c0} = w_0' \cdot R^w_c$, $A_{c1} = w_0 \cdot R^1_c$,
//! $A_{c2} = w_0 \cdot R^2_c$: $2W^2 + 3W$ row operations per component instead of the
//! $4W^3$ products of the node-by-node visit. The scatter adds $w_0\,(w_1(j_1) w_2(j_2)\, c_c)$
//! to each row. The operation order is fixed per particle, so results do not depend on the
//! thread count.

use wide::f64x4;

use super::kernels2d::{load4, sums4};

/// The three axes' 1D weights of a 3D stencil, `[axis 0 | axis 1 | axis 2]`.
#[inline(always)]
fn split<const W: usize>(w: &[f64]) -> [[f64; W]; 3] {
    std::array::from_fn(|a| w[a * W..a * W + W].try_into().expect("W weights"))
}

/// Velocity (with `V`) and gradient (with `A`) at one particle from the padded components
/// `u[c]`: `first` is the stencil's first node, `s1`, `s2` the padded strides of axes 1, 2.
#[inline(always)]
pub(crate) fn gather<const W: usize, const V: bool, const A: bool>(
    u: [&[f64]; 3],
    first: usize,
    (s1, s2): (usize, usize),
    w: &[f64],
    dw: &[f64],
) -> ([f64; 3], [[f64; 3]; 3]) {
    let [w0, w1, w2] = split::<W>(w);
    let [d0, d1, d2] = split::<W>(dw);
    let (mut rw, mut r1, mut r2) = ([[0.0; W]; 3], [[0.0; W]; 3], [[0.0; W]; 3]);
    for j2 in 0..W {
        for (c, uc) in u.iter().enumerate() {
            let (mut pw, mut pd) = ([0.0; W], [0.0; W]);
            for j1 in 0..W {
                let row = first + j1 * s1 + j2 * s2;
                let x: &[f64; W] = uc[row..row + W].try_into().expect("row of width W");
                for l in 0..W {
                    pw[l] += w1[j1] * x[l];
                    if A {
                        pd[l] += d1[j1] * x[l];
                    }
                }
            }
            for l in 0..W {
                rw[c][l] += w2[j2] * pw[l];
                if A {
                    r1[c][l] += w2[j2] * pd[l];
                    r2[c][l] += d2[j2] * pw[l];
                }
            }
        }
    }
    let dot = |x: &[f64; W], y: &[f64; W]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let v = if V { std::array::from_fn(|c| dot(&w0, &rw[c])) } else { [0.0; 3] };
    let a = if A {
        std::array::from_fn(|c| [dot(&d0, &rw[c]), dot(&w0, &r1[c]), dot(&w0, &r2[c])])
    } else {
        [[0.0; 3]; 3]
    };
    (v, a)
}

/// Add $c\,\psi_k$ over one particle's stencil into the padded components `b[c]`.
#[inline(always)]
pub(crate) fn scatter<const W: usize>(
    b: [&mut [f64]; 3],
    first: usize,
    (s1, s2): (usize, usize),
    w: &[f64],
    c: [f64; 3],
) {
    for (bc, cc) in b.into_iter().zip(c) {
        scatter_scalar::<W>(bc, first, (s1, s2), w, cc);
    }
}

/// Add $c\,\psi_k$ over one particle's stencil into one padded scalar field `b` (one
/// component of [`scatter`]).
#[inline(always)]
pub(crate) fn scatter_scalar<const W: usize>(
    b: &mut [f64],
    first: usize,
    (s1, s2): (usize, usize),
    w: &[f64],
    c: f64,
) {
    let [w0, w1, w2] = split::<W>(w);
    for j2 in 0..W {
        let c2 = w2[j2] * c;
        for j1 in 0..W {
            let row = first + j1 * s1 + j2 * s2;
            let cw = w1[j1] * c2;
            let r: &mut [f64; W] = (&mut b[row..row + W]).try_into().expect("row of width W");
            for l in 0..W {
                r[l] += w0[l] * cw;
            }
        }
    }
}

/// [`gather`] for the cubic (`W = 4`), one register per row and component, fused
/// multiply–adds.
#[inline(always)]
pub(crate) fn gather4<const V: bool, const A: bool>(
    u: [&[f64]; 3],
    first: usize,
    (s1, s2): (usize, usize),
    w: &[f64],
    dw: &[f64],
) -> ([f64; 3], [[f64; 3]; 3]) {
    let zero = f64x4::splat(0.0);
    let (w0, d0) = (load4(w, 0), load4(dw, 0));
    let (mut rw, mut r1, mut r2) = ([zero; 3], [zero; 3], [zero; 3]);
    // The stencil's box, sliced once per component (one bounds check instead of one per row).
    let span = 3 * s1 + 3 * s2 + 4;
    let boxes: [&[f64]; 3] = std::array::from_fn(|c| &u[c][first..first + span]);
    for j2 in 0..4 {
        let (a2, b2) = (f64x4::splat(w[8 + j2]), f64x4::splat(dw[8 + j2]));
        for c in 0..3 {
            let (mut pw, mut pd) = (zero, zero);
            for j1 in 0..4 {
                let x = load4(boxes[c], j1 * s1 + j2 * s2);
                pw = f64x4::splat(w[4 + j1]).mul_add(x, pw);
                if A {
                    pd = f64x4::splat(dw[4 + j1]).mul_add(x, pd);
                }
            }
            rw[c] = a2.mul_add(pw, rw[c]);
            if A {
                r1[c] = a2.mul_add(pd, r1[c]);
                r2[c] = b2.mul_add(pw, r2[c]);
            }
        }
    }
    match (V, A) {
        (_, true) => {
            let s = sums4([w0 * rw[0], w0 * rw[1], w0 * rw[2], d0 * rw[0]]);
            let t = sums4([w0 * r1[0], w0 * r2[0], d0 * rw[1], w0 * r1[1]]);
            let e = sums4([w0 * r2[1], d0 * rw[2], w0 * r1[2], w0 * r2[2]]);
            let v = if V { [s[0], s[1], s[2]] } else { [0.0; 3] };
            (v, [[s[3], t[0], t[1]], [t[2], t[3], e[0]], [e[1], e[2], e[3]]])
        }
        (true, false) => {
            let s = sums4([w0 * rw[0], w0 * rw[1], w0 * rw[2], zero]);
            ([s[0], s[1], s[2]], [[0.0; 3]; 3])
        }
        (false, false) => ([0.0; 3], [[0.0; 3]; 3]),
    }
}

/// [`scatter`] for the cubic (`W = 4`), one register per row and component.
#[inline(always)]
pub(crate) fn scatter4(b: [&mut [f64]; 3], first: usize, (s1, s2): (usize, usize), w: &[f64], c: [f64; 3]) {
    for (bc, cc) in b.into_iter().zip(c) {
        scatter4_scalar(bc, first, (s1, s2), w, cc);
    }
}

/// [`scatter_scalar`] for the cubic (`W = 4`): one component of [`scatter4`].
#[inline(always)]
pub(crate) fn scatter4_scalar(b: &mut [f64], first: usize, (s1, s2): (usize, usize), w: &[f64], c: f64) {
    let w0 = load4(w, 0);
    let bx = &mut b[first..first + 3 * s1 + 3 * s2 + 4];
    for j2 in 0..4 {
        let c2 = w[8 + j2] * c;
        for j1 in 0..4 {
            let row = j1 * s1 + j2 * s2;
            let r = w0.mul_add(f64x4::splat(w[4 + j1] * c2), load4(bx, row));
            bx[row..row + 4].copy_from_slice(r.as_array());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The node-by-node sums the kernels factor.
    fn direct<const W: usize>(
        u: [&[f64]; 3],
        first: usize,
        (s1, s2): (usize, usize),
        w: &[f64],
        dw: &[f64],
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        let (mut v, mut a) = ([0.0; 3], [[0.0; 3]; 3]);
        for j2 in 0..W {
            for j1 in 0..W {
                for j0 in 0..W {
                    let k = first + j0 + j1 * s1 + j2 * s2;
                    let wt = w[j0] * w[W + j1] * w[2 * W + j2];
                    let g = [
                        dw[j0] * w[W + j1] * w[2 * W + j2],
                        w[j0] * dw[W + j1] * w[2 * W + j2],
                        w[j0] * w[W + j1] * dw[2 * W + j2],
                    ];
                    for c in 0..3 {
                        v[c] += wt * u[c][k];
                        for (d, gd) in g.iter().enumerate() {
                            a[c][d] += gd * u[c][k];
                        }
                    }
                }
            }
        }
        (v, a)
    }

    fn field(len: usize, seed: f64) -> Vec<f64> {
        (0..len).map(|i| ((i as f64 + seed) * 0.7531).sin()).collect()
    }

    fn check<const W: usize>(
        fast: impl Fn([&[f64]; 3], usize, (usize, usize), &[f64], &[f64]) -> ([f64; 3], [[f64; 3]; 3]),
    ) {
        let (n0, n1) = (11, 9);
        let strides = (n0, n0 * n1);
        let len = n0 * n1 * 8;
        let comps = [field(len, 0.1), field(len, 7.3), field(len, 3.9)];
        let u = [comps[0].as_slice(), comps[1].as_slice(), comps[2].as_slice()];
        let w: Vec<f64> = (0..3 * W).map(|i| 0.1 + 0.05 * i as f64).collect();
        let dw: Vec<f64> = (0..3 * W).map(|i| (i as f64 * 1.3).cos()).collect();
        let first = 1 + 2 * n0 + n0 * n1;
        let (v, a) = fast(u, first, strides, &w, &dw);
        let (vr, ar) = direct::<W>(u, first, strides, &w, &dw);
        for c in 0..3 {
            assert!((v[c] - vr[c]).abs() <= 1e-14, "W {W} v[{c}] {} vs {}", v[c], vr[c]);
            for d in 0..3 {
                assert!((a[c][d] - ar[c][d]).abs() <= 1e-13, "W {W} a[{c}][{d}] {} vs {}", a[c][d], ar[c][d]);
            }
        }
        // The scatter is the adjoint of the velocity gather: <scatter(c), u> = c . v.
        let cvec = [0.3, -1.1, 0.7];
        let rhs: f64 = (0..3).map(|c| cvec[c] * vr[c]).sum();
        for wide in [false, true] {
            if wide && W != 4 {
                continue;
            }
            let mut bufs = [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
            let [b0, b1, b2] = &mut bufs;
            if wide {
                scatter4([b0, b1, b2], first, strides, &w, cvec);
            } else {
                scatter::<W>([b0, b1, b2], first, strides, &w, cvec);
            }
            let lhs: f64 =
                (0..3).map(|c| bufs[c].iter().zip(&comps[c]).map(|(x, y)| x * y).sum::<f64>()).sum();
            assert!((lhs - rhs).abs() <= 1e-13, "W {W} (wide {wide}): <scatter c, u> {lhs} vs c.v {rhs}");
        }
    }

    #[test]
    fn factored_sums_equal_the_node_by_node_sums() {
        check::<2>(gather::<2, true, true>);
        check::<3>(gather::<3, true, true>);
        check::<4>(gather::<4, true, true>);
        check::<4>(gather4::<true, true>);
        check::<5>(gather::<5, true, true>);
        // Velocity only and gradient only give the same numbers as both.
        let len = 11 * 9 * 8;
        let comps = [field(len, 0.2), field(len, 1.3), field(len, 2.9)];
        let u = [comps[0].as_slice(), comps[1].as_slice(), comps[2].as_slice()];
        let w: Vec<f64> = (0..12).map(|i| 0.1 + 0.05 * i as f64).collect();
        let dw: Vec<f64> = (0..12).map(|i| (i as f64).cos()).collect();
        let both = gather4::<true, true>(u, 100, (11, 99), &w, &dw);
        assert_eq!(gather4::<true, false>(u, 100, (11, 99), &w, &dw).0, both.0);
        assert_eq!(gather4::<false, true>(u, 100, (11, 99), &w, &dw).1, both.1);
    }
}
