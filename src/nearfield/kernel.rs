//! The exact kernel of a metric and the smooth switch that confines the correction.
//!
//! A quadratic grid Lagrangian $L(u) = \tfrac12 u\cdot Hu$ discretises a continuous metric
//! whose Green's function $G$ gives the exact particle Hamiltonian
//! $\tfrac12\sum_{a,b} P_a\cdot P_b\, G(Q_a - Q_b)$. An [`ExactKernel`] is that $G$ (with its
//! periodic images summed by the implementor) and its first two derivatives. The
//! [`Switch`] $S(r)$ is 1 up to $r_1$ and 0 from $r_c$ on, a quintic of $C^2$ smoothness in
//! between: $S = 1 - 10t^3 + 15t^4 - 6t^5$, $t = (r - r_1)/(r_c - r_1)$.

/// The exact Green's function $G(d)$ of a metric, as a function of the (minimum-image)
/// displacement $d = x - y$, with its periodic images summed.
pub trait ExactKernel<const D: usize>: Send + Sync {
    /// $G(d)$ for $d \ne 0$.
    fn value(&self, d: [f64; D]) -> f64;
    /// $\nabla G(d)$ for $d \ne 0$.
    fn gradient(&self, d: [f64; D]) -> [f64; D];
    /// $G(d)$ and $\nabla G(d)$ together for $d \ne 0$ (the hot path; override where the two
    /// share work).
    fn value_and_gradient(&self, d: [f64; D]) -> (f64, [f64; D]) {
        (self.value(d), self.gradient(d))
    }
    /// $\nabla\nabla G(d)$ for $d \ne 0$ (row-major).
    fn hessian(&self, d: [f64; D]) -> [[f64; D]; D];
    /// $G(0)$ where it is finite (a particle's exact interaction with itself, which then
    /// replaces the mesh's); `None` where $G$ is singular at 0 (the mesh's self-interaction,
    /// the particle's smoothed blob, is kept).
    fn self_value(&self) -> Option<f64>;
    /// In 1D, $G$ as a sum of exponentials $G(d) = \sum_m c_m e^{-\kappa_m |d|}$: the terms
    /// $(c_m, \kappa_m)$ (periodic images included). Where given, the near sums cost $O(n)$
    /// instead of one entry per pair (`line/`); the default, `None`, keeps the pair table.
    fn exponential_sum(&self) -> Option<Vec<(f64, f64)>> {
        None
    }
    /// A short name for messages (`"H1 1D"`).
    fn name(&self) -> &'static str;
}

/// The smooth cutoff $S(r)$ of the correction, with its first two derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Switch {
    /// $S = 1$ for $r \le r_1$.
    pub r1: f64,
    /// $S = 0$ for $r \ge r_c$.
    pub rc: f64,
}

impl Switch {
    /// $(S, S', S'')$ at $r \ge 0$.
    pub fn eval(&self, r: f64) -> (f64, f64, f64) {
        if r <= self.r1 {
            return (1.0, 0.0, 0.0);
        }
        if r >= self.rc {
            return (0.0, 0.0, 0.0);
        }
        let w = self.rc - self.r1;
        let t = (r - self.r1) / w;
        let (t2, t3) = (t * t, t * t * t);
        let s = 1.0 - 10.0 * t3 + 15.0 * t3 * t - 6.0 * t3 * t2;
        let ds = (-30.0 * t2 + 60.0 * t3 - 30.0 * t2 * t2) / w;
        let d2s = (-60.0 * t + 180.0 * t2 - 120.0 * t3) / (w * w);
        (s, ds, d2s)
    }
}

#[cfg(test)]
mod tests {
    use super::Switch;

    #[test]
    fn switch_is_c2_and_its_derivatives_match_differences() {
        let s = Switch { r1: 2.0, rc: 4.0 };
        for r in [2.1, 2.3, 3.0, 3.7, 3.9] {
            let e = 1e-6;
            let (f, df, d2f) = s.eval(r);
            let (fp, dfp, _) = s.eval(r + e);
            let (fm, dfm, _) = s.eval(r - e);
            assert!(((fp - fm) / (2.0 * e) - df).abs() < 1e-8, "S' at {r}");
            assert!(((dfp - dfm) / (2.0 * e) - d2f).abs() < 1e-6, "S'' at {r}");
            assert!((0.0..=1.0).contains(&f));
        }
        // C² at both ends: value and two derivatives continuous.
        for (edge, inside) in [(2.0, (1.0, 0.0, 0.0)), (4.0, (0.0, 0.0, 0.0))] {
            for side in [-1e-9, 1e-9] {
                let (f, df, d2f) = s.eval(edge + side);
                assert!(
                    (f - inside.0).abs() < 1e-12 && df.abs() < 1e-12 && d2f.abs() < 1e-7,
                    "{edge}{side:+}"
                );
            }
        }
        assert_eq!(s.eval(1.0), (1.0, 0.0, 0.0));
        assert_eq!(s.eval(5.0), (0.0, 0.0, 0.0));
    }
}
