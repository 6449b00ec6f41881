//! Cardinal B-spline partition-of-unity bases on uniform periodic grids.
//!
//! The basis function of node $k$ is the tensor product
//! $\psi_k(x) = \prod_a B_p\big((x_a - x_{k,a}) / h_a\big)$ of centred cardinal B-splines of
//! degree $p$ (order $p = 1$ is the hat, $p = 3$ the paper's cubic). They form a partition of
//! unity, $\sum_k \psi_k(x) = 1$, and reproduce linear functions.
//!
//! A particle touches $p + 1$ nodes per axis. The weights are evaluated by the Cox–de Boor
//! recursion on the fractional offset $s$, which for the cubic gives
//! $\big((1-s)^3, 4 - 6s^2 + 3s^3, 1 + 3s + 3s^2 - 3s^3, s^3\big)/6$.

use wide::f64x4;

/// Most nodes one particle touches along one axis (degree 4).
pub const MAX_WIDTH: usize = 5;

/// Positions evaluated together by [`Basis1d::weights_and_derivative_lanes`]: one AVX2
/// register of `f64`.
pub const LANES: usize = 4;

/// Base nodes (as floating-point integers), weights and derivatives of [`LANES`] positions,
/// node-major: `w[r][l]` is weight `r` of position `l`.
pub type LaneWeights = ([f64; LANES], [[f64; LANES]; MAX_WIDTH], [[f64; LANES]; MAX_WIDTH]);

/// The 1D weights of one particle along one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights1d {
    /// Index of the first node touched (not wrapped: may be negative or $\ge n$).
    pub base: i64,
    /// $B_p(x - (\text{base} + r))$ for $r = 0..\text{WIDTH}$.
    pub w: [f64; MAX_WIDTH],
    /// First derivative with respect to $x$ (grid units).
    pub dw: [f64; MAX_WIDTH],
    /// Second derivative with respect to $x$ (grid units).
    pub d2w: [f64; MAX_WIDTH],
}

/// A 1D partition-of-unity basis, centred on the nodes, used along every axis.
pub trait Basis1d: Copy + Send + Sync + Default + 'static {
    /// Nodes touched per axis.
    const WIDTH: usize;
    /// Polynomial degree.
    const DEGREE: usize;
    /// Name used in scene files (`"bspline3"`).
    const NAME: &'static str;
    /// Weights and derivatives at position `x` in grid units (node $k$ at $x = k$).
    fn weights(x: f64) -> Weights1d;
    /// Only the base node, the weights and their first derivatives: the hot path of
    /// particle location.
    #[inline(always)]
    fn weights_and_derivative(x: f64) -> (i64, [f64; MAX_WIDTH], [f64; MAX_WIDTH]) {
        let w = Self::weights(x);
        (w.base, w.w, w.dw)
    }
    /// [`weights_and_derivative`](Self::weights_and_derivative) at [`LANES`] finite positions
    /// at once, bit for bit the same per lane (the base as an `f64`). The default evaluates
    /// lane by lane; the cubic B-spline evaluates the lanes in SIMD.
    #[inline(always)]
    fn weights_and_derivative_lanes(x: [f64; LANES]) -> LaneWeights {
        lane_by_lane::<Self>(x)
    }
    /// The bases and weights of [`weights_and_derivative_lanes`](Self::weights_and_derivative_lanes)
    /// without the derivatives (positions that are only interpolated at), the same bits.
    #[inline(always)]
    fn weights_lanes(x: [f64; LANES]) -> ([f64; LANES], [[f64; LANES]; MAX_WIDTH]) {
        let (bases, w, _) = Self::weights_and_derivative_lanes(x);
        (bases, w)
    }
}

/// [`Basis1d::weights_and_derivative_lanes`] by one scalar evaluation per lane.
#[inline(always)]
fn lane_by_lane<K: Basis1d>(x: [f64; LANES]) -> LaneWeights {
    let mut out = ([0.0; LANES], [[0.0; LANES]; MAX_WIDTH], [[0.0; LANES]; MAX_WIDTH]);
    for (l, &xl) in x.iter().enumerate() {
        let (base, w, dw) = K::weights_and_derivative(xl);
        out.0[l] = base as f64;
        for r in 0..MAX_WIDTH {
            out.1[r][l] = w[r];
            out.2[r][l] = dw[r];
        }
    }
    out
}

/// The cubic's [`LaneWeights`] in SIMD, the closed form of
/// [`BSpline::weights_and_derivative`] term by term (so the same bits per lane).
#[inline(always)]
fn cubic_lanes(x: [f64; LANES]) -> LaneWeights {
    let c = f64x4::splat;
    let (m, s, w) = cubic_weights(x);
    let (t, s2) = (c(1.0) - s, s * s);
    let dw = [c(-0.5) * t * t, c(-2.0) * s + c(1.5) * s2, c(0.5) + s - c(1.5) * s2, c(0.5) * s2];
    let mut out = ((m - c(1.0)).to_array(), [[0.0; LANES]; MAX_WIDTH], [[0.0; LANES]; MAX_WIDTH]);
    for r in 0..4 {
        out.1[r] = w[r].to_array();
        out.2[r] = dw[r].to_array();
    }
    out
}

/// The cubic's bases and weights of [`cubic_lanes`] alone.
#[inline(always)]
fn cubic_weight_lanes(x: [f64; LANES]) -> ([f64; LANES], [[f64; LANES]; MAX_WIDTH]) {
    let (m, _, w) = cubic_weights(x);
    let mut out = ((m - f64x4::splat(1.0)).to_array(), [[0.0; LANES]; MAX_WIDTH]);
    for r in 0..4 {
        out.1[r] = w[r].to_array();
    }
    out
}

/// `floor(x)`, the fraction `s` and the four cubic weights, in SIMD.
#[inline(always)]
fn cubic_weights(x: [f64; LANES]) -> (f64x4, f64x4, [f64x4; 4]) {
    let c = f64x4::splat;
    let xs = f64x4::from(x);
    let m = xs.floor();
    let s = xs - m;
    let t = c(1.0) - s;
    let s2 = s * s;
    let sixth = c(1.0 / 6.0);
    let w = [
        t * t * t * sixth,
        (c(4.0) - c(6.0) * s2 + c(3.0) * s2 * s) * sixth,
        (c(1.0) + c(3.0) * s + c(3.0) * s2 - c(3.0) * s2 * s) * sixth,
        s2 * s * sixth,
    ];
    (m, s, w)
}

/// Centred cardinal B-spline of degree `P` (1 ≤ P ≤ 4).
#[derive(Clone, Copy, Debug, Default)]
pub struct BSpline<const P: usize>;

/// The hat function.
pub type BSpline1 = BSpline<1>;
/// Quadratic B-spline.
pub type BSpline2 = BSpline<2>;
/// Cubic B-spline (the paper's choice).
pub type BSpline3 = BSpline<3>;
/// Quartic B-spline.
pub type BSpline4 = BSpline<4>;

impl<const P: usize> BSpline<P> {
    const VALID: () = assert!(P >= 1 && P <= 4, "BSpline degree must be 1..=4");
}

/// Cox–de Boor triangle for uniform knots: `n[k][r]` is the degree-`k` basis function with
/// index `m - k + r` at fractional offset `s` inside knot interval `[m, m+1)`.
#[inline(always)]
fn de_boor_triangle(s: f64, p: usize) -> [[f64; MAX_WIDTH]; MAX_WIDTH] {
    let mut n = [[0.0; MAX_WIDTH]; MAX_WIDTH];
    n[0][0] = 1.0;
    for k in 1..=p {
        let inv_k = 1.0 / k as f64;
        for r in 0..=k {
            let left = if r >= 1 { n[k - 1][r - 1] } else { 0.0 };
            let right = if r < k { n[k - 1][r] } else { 0.0 };
            n[k][r] = ((s + (k - r) as f64) * left + ((r + 1) as f64 - s) * right) * inv_k;
        }
    }
    n
}

impl<const P: usize> Basis1d for BSpline<P> {
    #[inline(always)]
    fn weights_and_derivative(x: f64) -> (i64, [f64; MAX_WIDTH], [f64; MAX_WIDTH]) {
        let shift = if P % 2 == 0 { 0.5 } else { 0.0 };
        let xs = x + shift;
        let m = xs.floor();
        let s = xs - m;
        let base = m as i64 - (P / 2) as i64;
        let mut w = [0.0; MAX_WIDTH];
        let mut dw = [0.0; MAX_WIDTH];
        if P == 3 {
            // The cubic in closed form (the paper's choice; the hottest path).
            let t = 1.0 - s;
            let s2 = s * s;
            const SIXTH: f64 = 1.0 / 6.0;
            w[0] = t * t * t * SIXTH;
            w[1] = (4.0 - 6.0 * s2 + 3.0 * s2 * s) * SIXTH;
            w[2] = (1.0 + 3.0 * s + 3.0 * s2 - 3.0 * s2 * s) * SIXTH;
            w[3] = s2 * s * SIXTH;
            dw[0] = -0.5 * t * t;
            dw[1] = -2.0 * s + 1.5 * s2;
            dw[2] = 0.5 + s - 1.5 * s2;
            dw[3] = 0.5 * s2;
        } else {
            let n = de_boor_triangle(s, P);
            for r in 0..=P {
                w[r] = n[P][r];
                let a = if r >= 1 { n[P - 1][r - 1] } else { 0.0 };
                let b = if r < P { n[P - 1][r] } else { 0.0 };
                dw[r] = a - b;
            }
        }
        (base, w, dw)
    }

    #[inline(always)]
    fn weights_and_derivative_lanes(x: [f64; LANES]) -> LaneWeights {
        if P == 3 {
            cubic_lanes(x)
        } else {
            lane_by_lane::<Self>(x)
        }
    }

    #[inline(always)]
    fn weights_lanes(x: [f64; LANES]) -> ([f64; LANES], [[f64; LANES]; MAX_WIDTH]) {
        if P == 3 {
            cubic_weight_lanes(x)
        } else {
            let (bases, w, _) = lane_by_lane::<Self>(x);
            (bases, w)
        }
    }

    const WIDTH: usize = P + 1;
    const DEGREE: usize = P;
    const NAME: &'static str = match P {
        1 => "bspline1",
        2 => "bspline2",
        3 => "bspline3",
        _ => "bspline4",
    };

    #[inline(always)]
    fn weights(x: f64) -> Weights1d {
        #[allow(clippy::let_unit_value)]
        let _ = Self::VALID;
        // Odd degree: knots on the integers; even degree: knots on the half integers.
        let shift = if P % 2 == 0 { 0.5 } else { 0.0 };
        let xs = x + shift;
        let m = xs.floor();
        let s = xs - m;
        let n = de_boor_triangle(s, P);
        let mut out = Weights1d {
            base: m as i64 - (P / 2) as i64,
            w: [0.0; MAX_WIDTH],
            dw: [0.0; MAX_WIDTH],
            d2w: [0.0; MAX_WIDTH],
        };
        for r in 0..=P {
            out.w[r] = n[P][r];
            // N'_{i,p} = N_{i,p-1} - N_{i+1,p-1}
            let a = if r >= 1 { n[P - 1][r - 1] } else { 0.0 };
            let b = if r < P { n[P - 1][r] } else { 0.0 };
            out.dw[r] = a - b;
            if P >= 2 {
                // N''_{i,p} = N_{i,p-2} - 2 N_{i+1,p-2} + N_{i+2,p-2}
                let get = |j: isize| {
                    if j >= 0 && (j as usize) <= P - 2 {
                        n[P - 2][j as usize]
                    } else {
                        0.0
                    }
                };
                let r = r as isize;
                out.d2w[r as usize] = get(r - 2) - 2.0 * get(r - 1) + get(r);
            }
        }
        out
    }
}

/// The basis kinds available at run time, for dispatch from scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BasisKind {
    /// Degree 1 (hat).
    BSpline1,
    /// Degree 2.
    BSpline2,
    /// Degree 3 (cubic).
    BSpline3,
    /// Degree 4.
    BSpline4,
}

impl BasisKind {
    /// Every kind, in degree order.
    pub const ALL: [BasisKind; 4] =
        [BasisKind::BSpline1, BasisKind::BSpline2, BasisKind::BSpline3, BasisKind::BSpline4];
    /// Name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            BasisKind::BSpline1 => BSpline1::NAME,
            BasisKind::BSpline2 => BSpline2::NAME,
            BasisKind::BSpline3 => BSpline3::NAME,
            BasisKind::BSpline4 => BSpline4::NAME,
        }
    }
    /// Nodes touched per axis.
    pub fn width(self) -> usize {
        self.degree() + 1
    }
    /// Polynomial degree.
    pub fn degree(self) -> usize {
        match self {
            BasisKind::BSpline1 => 1,
            BasisKind::BSpline2 => 2,
            BasisKind::BSpline3 => 3,
            BasisKind::BSpline4 => 4,
        }
    }
    /// Parse a scene-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}
