//! Exact peakon references (see `reference/peakons.md`).
//!
//! Line Green function $G(x) = e^{-|x|/\alpha}/(2\alpha)$; periodic (period $L$)
//! $$G_L(x) = \frac{\cosh\big((\langle x\rangle - L/2)/\alpha\big)}{2\alpha\sinh(L/2\alpha)},\qquad \langle x\rangle = x \bmod L.$$
//! N peakons $m = \sum_i P_i\delta(x - Q_i)$ obey the canonical system with
//! $H = \tfrac12\sum_{ij}P_iP_jG(Q_i - Q_j)$:
//! $\dot Q_i = \sum_j P_j G(Q_i - Q_j)$, $\dot P_i = -P_i\sum_j P_j G'(Q_i - Q_j)$, $G'(0) := 0$.

use super::PeakonError;

/// Speed of one peakon of momentum `p` on a periodic line of length `period`:
/// $c = \frac{P}{2\alpha}\coth\frac{L}{2\alpha}$ (`period = ∞` gives the line value $P/2\alpha$).
pub fn periodic_peakon_speed(p: f64, alpha: f64, period: f64) -> f64 {
    let r = period / (2.0 * alpha);
    if r > 350.0 {
        p / (2.0 * alpha)
    } else {
        p / (2.0 * alpha) / r.tanh()
    }
}

/// Asymptotic phase shifts `(fast, slow)` of a two-peakon overtaking collision on the line
/// with speeds $c_1 > c_2 > 0$: $\Delta_\text{fast} = 2\alpha\ln\frac{c_1}{c_1 - c_2}$,
/// $\Delta_\text{slow} = 2\alpha\ln\frac{c_1 - c_2}{c_2}$.
pub fn two_peakon_phase_shifts(c1: f64, c2: f64, alpha: f64) -> Result<(f64, f64), PeakonError> {
    if !(c1 > c2 && c2 > 0.0 && alpha > 0.0 && c1.is_finite()) {
        return Err(PeakonError::BadParameter {
            reason: format!("need c1 > c2 > 0, got c1 = {c1}, c2 = {c2}"),
        });
    }
    Ok((2.0 * alpha * (c1 / (c1 - c2)).ln(), 2.0 * alpha * ((c1 - c2) / c2).ln()))
}

/// The N-peakon Hamiltonian system on the line (`period = None`) or a periodic line.
#[derive(Clone, Debug, PartialEq)]
pub struct NPeakon {
    /// H¹ length scale $\alpha$.
    pub alpha: f64,
    /// Period $L$, or `None` for the line.
    pub period: Option<f64>,
    /// Positions $Q_i$ (unwrapped).
    pub q: Vec<f64>,
    /// Momenta $P_i$.
    pub p: Vec<f64>,
    /// Time.
    pub t: f64,
}

impl NPeakon {
    /// A system; fails on bad $\alpha$, period, or mismatched arrays.
    pub fn new(alpha: f64, period: Option<f64>, q: Vec<f64>, p: Vec<f64>) -> Result<Self, PeakonError> {
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(PeakonError::BadParameter { reason: format!("alpha = {alpha} must be > 0") });
        }
        if let Some(l) = period {
            if !(l.is_finite() && l > 0.0) {
                return Err(PeakonError::BadParameter { reason: format!("period = {l} must be > 0") });
            }
        }
        if q.len() != p.len() {
            return Err(PeakonError::Length { expected: q.len(), got: p.len() });
        }
        Ok(Self { alpha, period, q, p, t: 0.0 })
    }

    /// $G(x)$ and $G'(x)$ ($G'(0) := 0$).
    pub fn green(&self, x: f64) -> (f64, f64) {
        let a = self.alpha;
        match self.period {
            None => {
                let g = (-x.abs() / a).exp() / (2.0 * a);
                (g, -x.signum() * g / a * if x == 0.0 { 0.0 } else { 1.0 })
            }
            Some(l) => {
                let y = x.rem_euclid(l);
                let den = 2.0 * a * (l / (2.0 * a)).sinh();
                let z = (y - 0.5 * l) / a;
                let g = z.cosh() / den;
                let dg = if y == 0.0 { 0.0 } else { z.sinh() / (a * den) };
                (g, dg)
            }
        }
    }

    /// Velocity $u(x) = \sum_j P_j G(x - Q_j)$.
    pub fn velocity(&self, x: f64) -> f64 {
        self.q.iter().zip(&self.p).map(|(&q, &p)| p * self.green(x - q).0).sum()
    }

    /// The Hamiltonian $\tfrac12\sum_{ij}P_iP_jG(Q_i - Q_j)$.
    pub fn energy(&self) -> f64 {
        let mut e = 0.0;
        for (i, &pi) in self.p.iter().enumerate() {
            for (j, &pj) in self.p.iter().enumerate() {
                e += 0.5 * pi * pj * self.green(self.q[i] - self.q[j]).0;
            }
        }
        e
    }

    fn rhs(&self, q: &[f64], p: &[f64], dq: &mut [f64], dp: &mut [f64]) {
        for i in 0..q.len() {
            let (mut v, mut f) = (0.0, 0.0);
            for j in 0..q.len() {
                let (g, dg) = self.green(q[i] - q[j]);
                v += p[j] * g;
                f += p[j] * dg;
            }
            dq[i] = v;
            dp[i] = -p[i] * f;
        }
    }

    /// Advance by `dt` with one classical RK4 step (global error $O(dt^4)$).
    pub fn rk4_step(&mut self, dt: f64) {
        let n = self.q.len();
        let mut k = [
            (vec![0.0; n], vec![0.0; n]),
            (vec![0.0; n], vec![0.0; n]),
            (vec![0.0; n], vec![0.0; n]),
            (vec![0.0; n], vec![0.0; n]),
        ];
        let (q0, p0) = (self.q.clone(), self.p.clone());
        let mut qs = q0.clone();
        let mut ps = p0.clone();
        let coef = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            if s > 0 {
                for i in 0..n {
                    qs[i] = q0[i] + coef[s] * dt * k[s - 1].0[i];
                    ps[i] = p0[i] + coef[s] * dt * k[s - 1].1[i];
                }
            }
            let (dq, dp) = &mut k[s];
            self.rhs(&qs, &ps, dq, dp);
        }
        for i in 0..n {
            self.q[i] = q0[i] + dt / 6.0 * (k[0].0[i] + 2.0 * k[1].0[i] + 2.0 * k[2].0[i] + k[3].0[i]);
            self.p[i] = p0[i] + dt / 6.0 * (k[0].1[i] + 2.0 * k[1].1[i] + 2.0 * k[2].1[i] + k[3].1[i]);
        }
        self.t += dt;
    }

    /// Integrate to time `t_end` in RK4 steps of at most `max_dt`, calling `observe` after
    /// every step. The RHS is smooth as long as no two peakons cross (true for overtaking
    /// collisions, where they exchange momentum instead).
    pub fn integrate<F: FnMut(&NPeakon)>(
        &mut self,
        t_end: f64,
        max_dt: f64,
        mut observe: F,
    ) -> Result<(), PeakonError> {
        if !(max_dt.is_finite() && max_dt > 0.0) {
            return Err(PeakonError::BadParameter { reason: format!("max_dt = {max_dt} must be > 0") });
        }
        let steps = ((t_end - self.t) / max_dt).ceil().max(0.0) as usize;
        if steps == 0 {
            return Ok(());
        }
        let dt = (t_end - self.t) / steps as f64;
        for _ in 0..steps {
            self.rk4_step(dt);
            if !self.q.iter().chain(&self.p).all(|x| x.is_finite()) {
                return Err(PeakonError::NonFinite { t: self.t });
            }
            observe(self);
        }
        Ok(())
    }
}
