//! Fixed-width 2D stencil kernels. With the basis width a const generic, every stencil row is
//! a `[f64; W]`: the loops unroll fully and the rows map onto vector registers (W = 4 for the
//! cubic B-spline, one AVX2 register per row and component).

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

/// The two axes' 1D weights of a 2D stencil, `[axis 0 | axis 1]`.
#[inline(always)]
fn split<const W: usize>(w: &[f64]) -> ([f64; W], [f64; W]) {
    (w[..W].try_into().expect("W weights"), w[W..2 * W].try_into().expect("W weights"))
}
