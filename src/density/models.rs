//! Three densities, the reference problems of the tests and benches.
//!
//! | density | $\ell_{\rm cell}$ (Gauss) | $\ell_{\rm node}$ (nodes) |
//! |---|---|---|
//! | [`ShallowWaterDensity`] | — | $\tfrac12\rho\lvert u\rvert^2 - \tfrac g2\rho^2$ |
//! | [`H1PotentialDensity`] | $\tfrac12(\lvert u\rvert^2 + \alpha^2\lvert\nabla u\rvert^2)$ | $-\tfrac g2\rho^2$ |
//! | [`QuarticH1Density`] | $\tfrac12(\lvert u\rvert^2 + \alpha^2\lvert\nabla u\rvert^2) + \tfrac\beta4\lvert u\rvert^4$ | $-\tfrac g2\rho^2$ |
//!
//! The first two are `swe::ShallowWater` and `epdiff::H1Potential` without smoothing
//! ($\ell = 0$); the third is new: EPDiff-H¹ with an anharmonic kinetic energy, whose
//! inverse Legendre map $(M + \alpha^2K)u + \beta\,\Pi(|u|^2u) = b$ ($\Pi$ the Q1 Gauss
//! projection) is a nonlinear elliptic solve. Linearized about rest it is
//! [`H1PotentialDensity`] (the quartic term has no second derivative at $u = 0$).

use super::{Density, Parts, Point, Real};

fn sq<T: Real, const D: usize>(v: &[T; D]) -> T {
    v.iter().fold(T::zero(), |s, &x| s + x * x)
}

fn h1<T: Real, const D: usize>(p: &Point<T, D>, alpha: f64) -> T {
    let grad: T = p.grad_u.iter().fold(T::zero(), |s, row| s + sq(row));
    (sq(&p.u) + grad.scale(alpha * alpha)).scale(0.5)
}

/// Shallow water, $\ell_{\rm node} = \tfrac12\rho|u|^2 - \tfrac g2\rho^2$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShallowWaterDensity {
    /// Gravity.
    pub g: f64,
}

impl<const D: usize> Density<D> for ShallowWaterDensity {
    fn parts(&self) -> Parts {
        Parts::NODE
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        (p.rho * sq(&p.u) - p.rho * p.rho.scale(self.g)).scale(0.5)
    }
}

/// EPDiff-H¹ with potential energy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct H1PotentialDensity {
    /// The H¹ length scale.
    pub alpha: f64,
    /// Gravity (0: plain EPDiff, which never forms $\rho$).
    pub g: f64,
}

impl<const D: usize> Density<D> for H1PotentialDensity {
    fn parts(&self) -> Parts {
        if self.g == 0.0 {
            Parts::CELL
        } else {
            Parts::BOTH
        }
    }
    fn uses_density(&self) -> bool {
        self.g != 0.0
    }
    fn cell<T: Real>(&self, p: &Point<T, D>) -> T {
        h1(p, self.alpha)
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        -(p.rho * p.rho).scale(0.5 * self.g)
    }
}

/// EPDiff-H¹ with a quartic kinetic term and potential energy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarticH1Density {
    /// The H¹ length scale.
    pub alpha: f64,
    /// The quartic coefficient $\beta \ge 0$.
    pub beta: f64,
    /// Gravity.
    pub g: f64,
}

impl<const D: usize> Density<D> for QuarticH1Density {
    fn parts(&self) -> Parts {
        Parts::BOTH
    }
    fn uses_density(&self) -> bool {
        self.g != 0.0
    }
    fn cell<T: Real>(&self, p: &Point<T, D>) -> T {
        let u2 = sq(&p.u);
        h1(p, self.alpha) + (u2 * u2).scale(0.25 * self.beta)
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        -(p.rho * p.rho).scale(0.5 * self.g)
    }
}
