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
///
/// **Linear waves on a uniform flow.** In the continuum (1D) the Lagrangian
/// $l = \int \tfrac12(u^2 + \alpha^2u_x^2) + \tfrac\beta4 u^4 - \tfrac g2\rho^2\,dx$ has
/// $m = \delta l/\delta u = u - \alpha^2u_{xx} + \beta u^3$, $\delta l/\delta\rho = -g\rho$, and the
/// Euler–Poincaré equations with an advected density are
/// $$m_t + u\,m_x + 2m\,u_x = \rho\,\partial_x\frac{\delta l}{\delta\rho} = -g\rho\rho_x,\qquad \rho_t + (\rho u)_x = 0.$$
/// A uniform flow $u = U$, $\rho = \rho_0$ is steady. About it, with $u = U + u'$,
/// $\rho = \rho_0 + \rho'$: $m' = (1 + 3\beta U^2)u' - \alpha^2u'_{xx}$, $m_0 = U + \beta U^3$ and
/// $$m'_t + U m'_x + 2m_0u'_x = -g\rho_0\rho'_x,\qquad \rho'_t + U\rho'_x + \rho_0u'_x = 0.$$
/// A plane wave $e^{i(kx - \omega t)}$ with the Doppler-shifted $\Omega = \omega - Uk$ and
/// $\mu(k) = 1 + 3\beta U^2 + \alpha^2k^2$ gives $\hat\rho = \rho_0k\hat u/\Omega$ and
/// $-\Omega\mu + 2m_0k = -g\rho_0^2k^2/\Omega$, i.e.
/// $$\mu\,\Omega^2 - 2m_0k\,\Omega - g\rho_0^2k^2 = 0,\qquad
///   \omega_\pm = Uk + \frac{m_0k \pm \sqrt{m_0^2k^2 + \mu\,g\rho_0^2k^2}}{\mu}$$
/// ([`Self::dispersion`]), the eigenvector $\hat u = \Omega\hat\rho/(\rho_0k)$. Checks: at
/// $U = 0$ it is $\omega^2 = g\rho_0^2k^2/(1 + \alpha^2k^2)$ of EPDiff with potential energy (the
/// quartic term has no second derivative at rest, so the flow must move for $\beta$ to show);
/// with $g = \beta = 0$ it is $\omega = Uk + 2Uk/(1 + \alpha^2k^2)$, the Camassa–Holm equation
/// linearized about $U$, and $\omega = Uk$, the advected density. The grid model (Q1 Gauss
/// points, cubic B-splines) reproduces it at second order in $h$ (`tests/density_quartic.rs`).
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

impl QuarticH1Density {
    /// The two frequencies $\omega_+ \ge \omega_-$ of linear waves $e^{i(kx - \omega t)}$ on
    /// the uniform flow $u = U$, $\rho = \rho_0$ (1D; the type's docs), with their velocity
    /// amplitudes per unit density amplitude, $\hat u/\hat\rho = (\omega - Uk)/(\rho_0k)$.
    pub fn dispersion(&self, rho0: f64, u0: f64, k: f64) -> [(f64, f64); 2] {
        let mu = 1.0 + 3.0 * self.beta * u0 * u0 + self.alpha * self.alpha * k * k;
        let m0 = u0 + self.beta * u0.powi(3);
        let disc = (m0 * m0 * k * k + mu * self.g * rho0 * rho0 * k * k).sqrt();
        [1.0, -1.0].map(|s| {
            let big_omega = (m0 * k + s * disc) / mu;
            (u0 * k + big_omega, big_omega / (rho0 * k))
        })
    }
}
