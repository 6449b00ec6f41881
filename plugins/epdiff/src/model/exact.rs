//! The exact Green's function of the H¹ metric, for the near-field correction
//! ([`vpm::nearfield`]).
//!
//! In 1D the Green's function of $1 - \alpha^2\partial_x^2$ on the line is
//! $G(x) = e^{-|x|/\alpha}/(2\alpha)$; summed over the images of a period $L$,
//! $$G_L(x) = \frac{e^{-|x|/\alpha} + e^{-(L - |x|)/\alpha}}{2\alpha\,(1 - e^{-L/\alpha})},\qquad |x| \le L/2,$$
//! written with decaying exponentials only, so that no $\cosh$ overflows for $L \gg \alpha$.
//! $G_L'(x) = \operatorname{sign}(x)\,(e^{-(L-|x|)/\alpha} - e^{-|x|/\alpha})/(2\alpha^2(1 - e^{-L/\alpha}))$
//! and $G_L'' = G_L/\alpha^2$ away from 0. $G_L(0)$ is finite, so a particle's exact
//! self-interaction replaces the mesh's.

use vpm::nearfield::ExactKernel;

use super::ModelError;

/// $G_L$ of the periodic 1D H¹ metric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct H1Kernel1d {
    alpha: f64,
    period: f64,
    /// $e^{-L/\alpha}$ and $1/(2\alpha(1 - e^{-L/\alpha}))$.
    wrap: f64,
    scale: f64,
}

impl H1Kernel1d {
    /// The kernel of length scale `alpha` on a ring of length `period`.
    pub fn new(alpha: f64, period: f64) -> Result<Self, ModelError> {
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(ModelError::BadAlpha { alpha });
        }
        if !(period.is_finite() && period > 0.0) {
            return Err(ModelError::BadPeriod { period });
        }
        let wrap = (-period / alpha).exp();
        Ok(Self { alpha, period, wrap, scale: 1.0 / (2.0 * alpha * -(-period / alpha).exp_m1()) })
    }

    /// $(G_L(x), G_L'(x))$ for $|x| \le L/2$ ($G_L'(0) := 0$).
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let a = self.alpha;
        let r = x.abs().min(0.5 * self.period);
        // e^{-(L - r)/α} = e^{-L/α} e^{r/α} = e^{-L/α} / e^{-r/α}: one exponential.
        let near = (-r / a).exp();
        let far = if near > 1e-300 { self.wrap / near } else { (-(self.period - r) / a).exp() };
        let g = (near + far) * self.scale;
        let dg = if x == 0.0 { 0.0 } else { x.signum() * (far - near) * self.scale / a };
        (g, dg)
    }
}

impl ExactKernel<1> for H1Kernel1d {
    fn value(&self, d: [f64; 1]) -> f64 {
        self.eval(d[0]).0
    }
    fn gradient(&self, d: [f64; 1]) -> [f64; 1] {
        [self.eval(d[0]).1]
    }
    fn value_and_gradient(&self, d: [f64; 1]) -> (f64, [f64; 1]) {
        let (g, dg) = self.eval(d[0]);
        (g, [dg])
    }
    fn hessian(&self, d: [f64; 1]) -> [[f64; 1]; 1] {
        [[self.eval(d[0]).0 / (self.alpha * self.alpha)]]
    }
    fn self_value(&self) -> Option<f64> {
        Some(self.eval(0.0).0)
    }
    /// $G_L(d) = s\,(e^{-|d|/\alpha} + e^{-L/\alpha} e^{|d|/\alpha})$ for $|d| \le L/2$.
    fn exponential_sum(&self) -> Option<Vec<(f64, f64)>> {
        let k = 1.0 / self.alpha;
        Some(vec![(self.scale, k), (self.scale * self.wrap, -k)])
    }
    fn name(&self) -> &'static str {
        "H1 1D (periodic)"
    }
}
