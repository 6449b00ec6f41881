//! Forward-mode automatic differentiation: dual numbers with `N` tangents, nestable for
//! second derivatives.
//!
//! A dual number $x = a + \sum_i b_i\varepsilon_i$ with $\varepsilon_i\varepsilon_j = 0$ carries a
//! value and its derivatives along `N` seed directions; every operation applies the chain rule,
//! $f(a + b\cdot\varepsilon) = f(a) + f'(a)\,b\cdot\varepsilon$. With `T = Dual<f64, 1>` inside, the
//! tangents of a `Dual<T, N>` are themselves differentiated along one more direction $v$: the
//! parts $\partial_v \partial_i f$ of a Hessian–vector product come out of one evaluation.
//!
//! [`Real`] is the scalar interface a density is written against: the field operations and
//! the elementary functions, implemented by `f64` and by every `Dual<T: Real, N>`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// The scalar a [`Density`](super::Density) is generic over: `f64` or a dual number.
pub trait Real:
    Copy
    + Debug
    + Send
    + Sync
    + PartialOrd
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// The constant `x` (zero tangents).
    fn cst(x: f64) -> Self;
    /// The value part ($f64$ at the bottom of a nested dual).
    fn re(&self) -> f64;
    /// $0$.
    fn zero() -> Self {
        Self::cst(0.0)
    }
    /// $1$.
    fn one() -> Self {
        Self::cst(1.0)
    }
    /// $\sqrt x$.
    fn sqrt(self) -> Self;
    /// $e^x$.
    fn exp(self) -> Self;
    /// $\ln x$.
    fn ln(self) -> Self;
    /// $\sin x$.
    fn sin(self) -> Self;
    /// $\cos x$.
    fn cos(self) -> Self;
    /// $\tanh x$.
    fn tanh(self) -> Self;
    /// $x^n$.
    fn powi(self, n: i32) -> Self;
    /// $x^p$ for a constant $p$.
    fn powf(self, p: f64) -> Self;
    /// $|x|$ (derivative $\operatorname{sign} x$).
    fn abs(self) -> Self;
    /// $x \cdot c$ for a constant.
    fn scale(self, c: f64) -> Self {
        self * Self::cst(c)
    }
}

impl Real for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn re(&self) -> f64 {
        *self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn scale(self, c: f64) -> Self {
        self * c
    }
}

/// $a + \sum_{i<N} b_i\varepsilon_i$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<T, const N: usize> {
    /// The value $a$.
    pub re: T,
    /// The tangents $b_i$.
    pub eps: [T; N],
}

impl<T: Real, const N: usize> Dual<T, N> {
    /// The variable `re` seeded along direction `i` (tangent $e_i$).
    pub fn var(re: T, i: usize) -> Self {
        let mut eps = [T::zero(); N];
        eps[i] = T::one();
        Self { re, eps }
    }
    /// A value with the given tangents.
    pub fn new(re: T, eps: [T; N]) -> Self {
        Self { re, eps }
    }
    /// $f(x)$ from $f(a)$ and $f'(a)$.
    fn chain(self, f: T, df: T) -> Self {
        Self { re: f, eps: self.eps.map(|e| e * df) }
    }
}

impl<T: PartialOrd, const N: usize> PartialOrd for Dual<T, N>
where
    Dual<T, N>: PartialEq,
{
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<T: Real, const N: usize> Add for Dual<T, N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let mut eps = self.eps;
        eps.iter_mut().zip(o.eps).for_each(|(a, b)| *a += b);
        Self { re: self.re + o.re, eps }
    }
}

impl<T: Real, const N: usize> Sub for Dual<T, N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        let mut eps = self.eps;
        eps.iter_mut().zip(o.eps).for_each(|(a, b)| *a -= b);
        Self { re: self.re - o.re, eps }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // the product rule adds
impl<T: Real, const N: usize> Mul for Dual<T, N> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut eps = self.eps;
        eps.iter_mut().zip(o.eps).for_each(|(a, b)| *a = *a * o.re + self.re * b);
        Self { re: self.re * o.re, eps }
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // the quotient rule subtracts
impl<T: Real, const N: usize> Div for Dual<T, N> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let inv = T::one() / o.re;
        let q = self.re * inv;
        let mut eps = self.eps;
        eps.iter_mut().zip(o.eps).for_each(|(a, b)| *a = (*a - q * b) * inv);
        Self { re: q, eps }
    }
}

impl<T: Real, const N: usize> Neg for Dual<T, N> {
    type Output = Self;
    fn neg(self) -> Self {
        Self { re: -self.re, eps: self.eps.map(|e| -e) }
    }
}

macro_rules! assign_ops {
    ($($tr:ident $m:ident $op:tt),*) => {$(
        impl<T: Real, const N: usize> $tr for Dual<T, N> {
            fn $m(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<T: Real, const N: usize> Real for Dual<T, N> {
    fn cst(x: f64) -> Self {
        Self { re: T::cst(x), eps: [T::zero(); N] }
    }
    fn re(&self) -> f64 {
        self.re.re()
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, T::cst(0.5) / s)
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), T::one() / self.re)
    }
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        self.chain(t, T::one() - t * t)
    }
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::one();
        }
        self.chain(self.re.powi(n), self.re.powi(n - 1).scale(n as f64))
    }
    fn powf(self, p: f64) -> Self {
        self.chain(self.re.powf(p), self.re.powf(p - 1.0).scale(p))
    }
    fn abs(self) -> Self {
        let s = if self.re.re() < 0.0 { -1.0 } else { 1.0 };
        self.chain(self.re.abs(), T::cst(s))
    }
    fn scale(self, c: f64) -> Self {
        Self { re: self.re.scale(c), eps: self.eps.map(|e| e.scale(c)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// First and second derivatives of a composite function against the calculus.
    #[test]
    fn first_and_second_derivatives() {
        // f(x, y) = x² y + exp(x) / y + sqrt(x y) + sin(x) tanh(y) + x^2.5 ln(y)
        fn f<T: Real>(x: T, y: T) -> T {
            x * x * y + x.exp() / y + (x * y).sqrt() + x.sin() * y.tanh() + x.powf(2.5) * y.ln()
        }
        let (x, y) = (0.7, 1.3);
        let g = f(Dual::<f64, 2>::var(x, 0), Dual::var(y, 1));
        let fx = 2.0 * x * y
            + x.exp() / y
            + 0.5 * (y / x).sqrt()
            + x.cos() * y.tanh()
            + 2.5 * x.powf(1.5) * y.ln();
        let fy = x * x - x.exp() / (y * y)
            + 0.5 * (x / y).sqrt()
            + x.sin() * (1.0 - y.tanh().powi(2))
            + x.powf(2.5) / y;
        approx::assert_relative_eq!(g.eps[0], fx, max_relative = 1e-14);
        approx::assert_relative_eq!(g.eps[1], fy, max_relative = 1e-14);
        // ∂_y ∂_x f by nesting: inner tangent along y, outer along x.
        type D1 = Dual<f64, 1>;
        let h = f(
            Dual::<D1, 1>::var(D1::cst(x), 0),
            Dual::<D1, 1>::cst(0.0) + Dual::new(D1::var(y, 0), [D1::cst(0.0)]),
        );
        let fxy = 2.0 * x - x.exp() / (y * y)
            + 0.25 / (x * y).sqrt()
            + x.cos() * (1.0 - y.tanh().powi(2))
            + 2.5 * x.powf(1.5) / y;
        approx::assert_relative_eq!(h.eps[0].eps[0], fxy, max_relative = 1e-14);
        assert_eq!(Dual::<f64, 1>::var(2.0, 0).powi(0), Dual::one());
        assert_eq!(Dual::<f64, 1>::var(-2.0, 0).abs().eps[0], -1.0);
    }
}
