//! Second-order forward-mode AD in one pass: a value with its gradient and Hessian along
//! `W` seed directions, $x = (a, \nabla a, \nabla^2 a)$.
//!
//! Every operation applies the second-order chain rule: for $y = \varphi(x)$,
//! $\nabla y = \varphi'\nabla x$, $\nabla^2 y = \varphi'\nabla^2x + \varphi''\,\nabla x\,\nabla x^{\mathsf T}$;
//! for $y = ab$, $\nabla^2 y = a\nabla^2 b + b\nabla^2 a + \nabla a\nabla b^{\mathsf T} + \nabla b\nabla a^{\mathsf T}$.
//! Only the upper triangle is computed ([`Hyper::hessian`] mirrors it), about half the
//! work of a dual of duals (`Dual<Dual<f64, W>, W>`), which computes the Hessian twice.

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use super::dual::Real;

/// $(a, \nabla a, \nabla^2 a)$ along `W` directions (Hessian upper triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hyper<const W: usize> {
    re: f64,
    g: [f64; W],
    h: [[f64; W]; W],
}

impl<const W: usize> Hyper<W> {
    /// The variable `re` seeded along direction `i`.
    pub fn var(re: f64, i: usize) -> Self {
        let mut x = Self::cst(re);
        x.g[i] = 1.0;
        x
    }
    /// The gradient.
    pub fn gradient(&self) -> &[f64; W] {
        &self.g
    }
    /// The Hessian (row-major, symmetric).
    pub fn hessian(&self) -> [[f64; W]; W] {
        let mut h = self.h;
        for i in 0..W {
            for j in 0..i {
                h[i][j] = h[j][i];
            }
        }
        h
    }
    /// $\varphi(x)$ from $\varphi$, $\varphi'$, $\varphi''$ at $a$.
    fn chain(self, f: f64, f1: f64, f2: f64) -> Self {
        let mut y = Self { re: f, g: self.g.map(|g| f1 * g), h: self.h };
        for i in 0..W {
            for j in i..W {
                y.h[i][j] = f1 * self.h[i][j] + f2 * self.g[i] * self.g[j];
            }
        }
        y
    }
    fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
}

impl<const W: usize> PartialOrd for Hyper<W> {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        self.re.partial_cmp(&other.re)
    }
}

impl<const W: usize> Add for Hyper<W> {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for i in 0..W {
            self.g[i] += o.g[i];
            for j in i..W {
                self.h[i][j] += o.h[i][j];
            }
        }
        self
    }
}

impl<const W: usize> Sub for Hyper<W> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self + -o
    }
}

impl<const W: usize> Neg for Hyper<W> {
    type Output = Self;
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // the product rule adds
impl<const W: usize> Mul for Hyper<W> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut y = Self { re: self.re * o.re, g: self.g, h: self.h };
        for i in 0..W {
            y.g[i] = self.g[i] * o.re + self.re * o.g[i];
            for j in i..W {
                y.h[i][j] =
                    self.re * o.h[i][j] + o.re * self.h[i][j] + self.g[i] * o.g[j] + self.g[j] * o.g[i];
            }
        }
        y
    }
}

#[allow(clippy::suspicious_arithmetic_impl)] // a / b = a · (1/b)
impl<const W: usize> Div for Hyper<W> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

macro_rules! assign_ops {
    ($($tr:ident $m:ident $op:tt),*) => {$(
        impl<const W: usize> $tr for Hyper<W> {
            fn $m(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl<const W: usize> Real for Hyper<W> {
    fn cst(x: f64) -> Self {
        Self { re: x, g: [0.0; W], h: [[0.0; W]; W] }
    }
    fn re(&self) -> f64 {
        self.re
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.re))
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e, e)
    }
    fn ln(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(self.re.ln(), r, -r * r)
    }
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s, -c)
    }
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        let d = 1.0 - t * t;
        self.chain(t, d, -2.0 * t * d)
    }
    fn powi(self, n: i32) -> Self {
        match n {
            0 => Self::one(),
            1 => self,
            _ => {
                let a = self.re;
                let nf = n as f64;
                self.chain(a.powi(n), nf * a.powi(n - 1), nf * (nf - 1.0) * a.powi(n - 2))
            }
        }
    }
    fn powf(self, p: f64) -> Self {
        let a = self.re;
        self.chain(a.powf(p), p * a.powf(p - 1.0), p * (p - 1.0) * a.powf(p - 2.0))
    }
    fn abs(self) -> Self {
        let s = if self.re < 0.0 { -1.0 } else { 1.0 };
        self.chain(self.re.abs(), s, 0.0)
    }
    fn scale(mut self, c: f64) -> Self {
        self.re *= c;
        for i in 0..W {
            self.g[i] *= c;
            for j in i..W {
                self.h[i][j] *= c;
            }
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::dual::Dual;

    /// Gradient and Hessian of a composite function against duals of duals.
    #[test]
    fn matches_nested_duals() {
        fn f<T: Real>(x: T, y: T) -> T {
            x * x * y + x.exp() / y + (x * y).sqrt() + x.sin() * y.tanh() + x.powf(2.5) * y.ln()
                - x.cos().powi(3)
                + (x - y).abs()
        }
        let (x, y) = (0.7, 1.3);
        let h = f(Hyper::<2>::var(x, 0), Hyper::var(y, 1));
        type D2 = Dual<f64, 2>;
        let seed = |v: f64, i: usize| {
            let mut eps = [D2::cst(0.0); 2];
            eps[i] = D2::cst(1.0);
            Dual::new(D2::var(v, i), eps)
        };
        let n = f(seed(x, 0), seed(y, 1));
        let hess = h.hessian();
        for i in 0..2 {
            approx::assert_relative_eq!(h.gradient()[i], n.re.eps[i], max_relative = 1e-14);
            for j in 0..2 {
                approx::assert_relative_eq!(hess[i][j], n.eps[i].eps[j], max_relative = 1e-13);
            }
        }
        assert!(hess[0][1] != 0.0);
    }
}
