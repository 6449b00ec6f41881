//! Fixed-width 2D stencil kernels. With the basis width a const generic, every stencil row is
//! a `[f64; W]`: the loops unroll fully and the rows map onto vector registers (W = 4 for the
//! cubic B-spline, one AVX2 register per row and component; the cubic's kernels are written
//! with `wide`'s registers, which the compiler does not find on its own).

use wide::f64x4;

/// Velocity (with `V`) and gradient (with `A`) at one particle from the padded components
/// `u0`, `u1`: the lane vectors $R^w_c = \sum_{j_1} w_1(j_1)\, r_c(j_1,\cdot)$ and
/// $R^d_c = \sum_{j_1} w_1'(j_1)\, r_c(j_1,\cdot)$ over the stencil rows $r_c(j_1, \cdot)$, then
/// $v_c = w_0 \cdot R^w_c$, $A_{c0} = w_0' \cdot R^w_c$, $A_{c1} = w_0 \cdot R^d_c$.
#[inline(always)]
pub(crate) fn gather<const W: usize, const V: bool, const A: bool>(
    u0: &[f64],
    u1: &[f64],
    first: usize,
    stride: usize,
    w: &[f64],
    dw: &[f64],
) -> ([f64; 2], [[f64; 2]; 2]) {
    let (w0, w1) = split::<W>(w);
    let (d0, d1) = split::<W>(dw);
    let (mut r0w, mut r0d, mut r1w, mut r1d) = ([0.0; W], [0.0; W], [0.0; W], [0.0; W]);
    for j1 in 0..W {
        let row = first + j1 * stride;
        let x0: &[f64; W] = u0[row..row + W].try_into().expect("row of width W");
        let x1: &[f64; W] = u1[row..row + W].try_into().expect("row of width W");
        let (a, b) = (w1[j1], d1[j1]);
        for l in 0..W {
            r0w[l] += a * x0[l];
            r1w[l] += a * x1[l];
            if A {
                r0d[l] += b * x0[l];
                r1d[l] += b * x1[l];
            }
        }
    }
    let dot = |x: &[f64; W], y: &[f64; W]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let v = if V { [dot(&w0, &r0w), dot(&w0, &r1w)] } else { [0.0; 2] };
    let a =
        if A { [[dot(&d0, &r0w), dot(&w0, &r0d)], [dot(&d0, &r1w), dot(&w0, &r1d)]] } else { [[0.0; 2]; 2] };
    (v, a)
}

/// Add $c\,\psi_k$ over one particle's stencil into the padded components `b0`, `b1`.
#[inline(always)]
pub(crate) fn scatter<const W: usize>(
    b0: &mut [f64],
    b1: &mut [f64],
    first: usize,
    stride: usize,
    w: &[f64],
    c: [f64; 2],
) {
    let (w0, w1) = split::<W>(w);
    for j1 in 0..W {
        let row = first + j1 * stride;
        let (c0, c1) = (w1[j1] * c[0], w1[j1] * c[1]);
        let r0: &mut [f64; W] = (&mut b0[row..row + W]).try_into().expect("row of width W");
        for l in 0..W {
            r0[l] += w0[l] * c0;
        }
        let r1: &mut [f64; W] = (&mut b1[row..row + W]).try_into().expect("row of width W");
        for l in 0..W {
            r1[l] += w0[l] * c1;
        }
    }
}

/// The gradient $\nabla[s]^P$ of one padded scalar field `s` at one particle: the `A` row of
/// [`gather`] for one component, the same operations (so the same bits).
#[inline(always)]
pub(crate) fn gradient<const W: usize>(
    s: &[f64],
    first: usize,
    stride: usize,
    w: &[f64],
    dw: &[f64],
) -> [f64; 2] {
    let (w0, w1) = split::<W>(w);
    let (d0, d1) = split::<W>(dw);
    let (mut rw, mut rd) = ([0.0; W], [0.0; W]);
    for j1 in 0..W {
        let row = first + j1 * stride;
        let x: &[f64; W] = s[row..row + W].try_into().expect("row of width W");
        let (a, b) = (w1[j1], d1[j1]);
        for l in 0..W {
            rw[l] += a * x[l];
            rd[l] += b * x[l];
        }
    }
    let dot = |x: &[f64; W], y: &[f64; W]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    [dot(&d0, &rw), dot(&w0, &rd)]
}

/// Add $c\,\psi_k$ over one particle's stencil into one padded scalar field `b`: one
/// component of [`scatter`] (the same bits).
#[inline(always)]
pub(crate) fn scatter_scalar<const W: usize>(b: &mut [f64], first: usize, stride: usize, w: &[f64], c: f64) {
    let (w0, w1) = split::<W>(w);
    for j1 in 0..W {
        let row = first + j1 * stride;
        let cw = w1[j1] * c;
        let r: &mut [f64; W] = (&mut b[row..row + W]).try_into().expect("row of width W");
        for l in 0..W {
            r[l] += w0[l] * cw;
        }
    }
}

/// The two axes' 1D weights of a 2D stencil, `[axis 0 | axis 1]`.
#[inline(always)]
fn split<const W: usize>(w: &[f64]) -> ([f64; W], [f64; W]) {
    (w[..W].try_into().expect("W weights"), w[W..2 * W].try_into().expect("W weights"))
}

/// Four doubles of `x` from `at` as one SIMD register.
#[inline(always)]
pub(super) fn load4(x: &[f64], at: usize) -> f64x4 {
    let r: [f64; 4] = x[at..at + 4].try_into().expect("row of width 4");
    f64x4::from(r)
}

/// The four sums $\sum_l x_k[l]$ as one register, each added left to right (the order of
/// the scalar dot products, so the same bits).
#[inline(always)]
pub(super) fn sums4(x: [f64x4; 4]) -> [f64; 4] {
    let t = f64x4::transpose(x);
    (((t[0] + t[1]) + t[2]) + t[3]).to_array()
}

/// [`gather`] for the cubic (`W = 4`) with one SIMD register per stencil row: the same
/// operations in the same order, so the same bits.
#[inline(always)]
pub(crate) fn gather4<const V: bool, const A: bool>(
    u0: &[f64],
    u1: &[f64],
    first: usize,
    stride: usize,
    w: &[f64],
    dw: &[f64],
) -> ([f64; 2], [[f64; 2]; 2]) {
    let (w0, d0) = (load4(w, 0), load4(dw, 0));
    let zero = f64x4::splat(0.0);
    let (mut r0w, mut r0d, mut r1w, mut r1d) = (zero, zero, zero, zero);
    // The stencil's box, sliced once (one bounds check instead of one per row).
    let (b0, b1) = (&u0[first..first + 3 * stride + 4], &u1[first..first + 3 * stride + 4]);
    for j1 in 0..4 {
        let row = j1 * stride;
        let (x0, x1) = (load4(b0, row), load4(b1, row));
        let a = f64x4::splat(w[4 + j1]);
        r0w += a * x0;
        r1w += a * x1;
        if A {
            let b = f64x4::splat(dw[4 + j1]);
            r0d += b * x0;
            r1d += b * x1;
        }
    }
    match (V, A) {
        (_, true) => {
            let s = sums4([w0 * r0w, w0 * r1w, d0 * r0w, w0 * r0d]);
            let t = sums4([d0 * r1w, w0 * r1d, zero, zero]);
            let v = if V { [s[0], s[1]] } else { [0.0; 2] };
            (v, [[s[2], s[3]], [t[0], t[1]]])
        }
        (true, false) => {
            let s = sums4([w0 * r0w, w0 * r1w, zero, zero]);
            ([s[0], s[1]], [[0.0; 2]; 2])
        }
        (false, false) => ([0.0; 2], [[0.0; 2]; 2]),
    }
}

/// [`scatter`] for the cubic (`W = 4`) with one SIMD register per stencil row (the same
/// bits).
#[inline(always)]
pub(crate) fn scatter4(b0: &mut [f64], b1: &mut [f64], first: usize, stride: usize, w: &[f64], c: [f64; 2]) {
    let w0 = load4(w, 0);
    let (b0, b1) = (&mut b0[first..first + 3 * stride + 4], &mut b1[first..first + 3 * stride + 4]);
    for j1 in 0..4 {
        let row = j1 * stride;
        let (c0, c1) = (w[4 + j1] * c[0], w[4 + j1] * c[1]);
        let r0 = load4(b0, row) + w0 * f64x4::splat(c0);
        b0[row..row + 4].copy_from_slice(r0.as_array());
        let r1 = load4(b1, row) + w0 * f64x4::splat(c1);
        b1[row..row + 4].copy_from_slice(r1.as_array());
    }
}

/// [`gradient`] for the cubic (`W = 4`), one SIMD register per row: the operations of
/// [`gather4`]'s gradient for one component (the same bits).
#[inline(always)]
pub(crate) fn gradient4(s: &[f64], first: usize, stride: usize, w: &[f64], dw: &[f64]) -> [f64; 2] {
    let (w0, d0) = (load4(w, 0), load4(dw, 0));
    let zero = f64x4::splat(0.0);
    let (mut rw, mut rd) = (zero, zero);
    let bx = &s[first..first + 3 * stride + 4];
    for j1 in 0..4 {
        let x = load4(bx, j1 * stride);
        rw += f64x4::splat(w[4 + j1]) * x;
        rd += f64x4::splat(dw[4 + j1]) * x;
    }
    let t = sums4([d0 * rw, w0 * rd, zero, zero]);
    [t[0], t[1]]
}

/// [`scatter_scalar`] for the cubic (`W = 4`): one component of [`scatter4`] (the same bits).
#[inline(always)]
pub(crate) fn scatter4_scalar(b: &mut [f64], first: usize, stride: usize, w: &[f64], c: f64) {
    let w0 = load4(w, 0);
    let bx = &mut b[first..first + 3 * stride + 4];
    for j1 in 0..4 {
        let row = j1 * stride;
        let r = load4(bx, row) + w0 * f64x4::splat(w[4 + j1] * c);
        bx[row..row + 4].copy_from_slice(r.as_array());
    }
}
