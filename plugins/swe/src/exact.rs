//! Exact references: the linear dispersion relation and Stoker's wet-bed dam break.

/// Linear shallow-water waves on depth $\rho_0$: $\omega^2 = g\rho_0 k^2 / (1 + \ell^2 k^2)$.
pub fn dispersion(g: f64, rho0: f64, ell: f64, k: f64) -> f64 {
    (g * rho0 * k * k / (1.0 + ell * ell * k * k)).sqrt()
}

/// Stoker's solution of the wet-bed dam break: depth `h_l` left of the dam, `h_r < h_l`
/// right of it, both at rest at $t = 0$. A rarefaction runs into the deep side, a shock
/// into the shallow side, with the middle state $(h_m, u_m)$ between them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stoker {
    pub g: f64,
    pub h_l: f64,
    pub h_r: f64,
    /// Middle depth and velocity.
    pub h_m: f64,
    pub u_m: f64,
    /// Shock speed.
    pub shock_speed: f64,
}

impl Stoker {
    /// Solve for the middle state: $u_m = 2(c_l - c_m)$ (rarefaction) equals the shock
    /// relation $u_m = (h_m - h_r)\sqrt{g (h_m + h_r) / (2 h_m h_r)}$, by bisection on
    /// $h_m \in (h_r, h_l)$.
    pub fn new(g: f64, h_l: f64, h_r: f64) -> Self {
        let c_l = (g * h_l).sqrt();
        let f =
            |hm: f64| 2.0 * (c_l - (g * hm).sqrt()) - (hm - h_r) * (g * (hm + h_r) / (2.0 * hm * h_r)).sqrt();
        let (mut lo, mut hi) = (h_r, h_l);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let h_m = 0.5 * (lo + hi);
        let u_m = 2.0 * (c_l - (g * h_m).sqrt());
        let shock_speed = h_m * u_m / (h_m - h_r);
        Self { g, h_l, h_r, h_m, u_m, shock_speed }
    }

    /// Depth and velocity at offset `xi = x - x_dam` from the dam at time `t > 0`.
    pub fn at(&self, xi: f64, t: f64) -> (f64, f64) {
        let c_l = (self.g * self.h_l).sqrt();
        let c_m = (self.g * self.h_m).sqrt();
        let s = xi / t;
        if s <= -c_l {
            (self.h_l, 0.0)
        } else if s <= self.u_m - c_m {
            let c = (2.0 * c_l - s) / 3.0;
            (c * c / self.g, 2.0 * (s + c_l) / 3.0)
        } else if s <= self.shock_speed {
            (self.h_m, self.u_m)
        } else {
            (self.h_r, 0.0)
        }
    }

    /// The fan's range of offsets at time `t`: $[-c_l t, (u_m - c_m) t]$.
    pub fn fan(&self, t: f64) -> (f64, f64) {
        let c_l = (self.g * self.h_l).sqrt();
        let c_m = (self.g * self.h_m).sqrt();
        (-c_l * t, (self.u_m - c_m) * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The middle state satisfies both wave relations, and the profile is continuous
    /// through the fan and conserves mass and momentum across the shock (Rankine–Hugoniot).
    #[test]
    fn stoker_middle_state_is_consistent() {
        let s = Stoker::new(1.0, 1.0, 0.5);
        let (g, hm, um, hr) = (s.g, s.h_m, s.u_m, s.h_r);
        approx::assert_abs_diff_eq!(um, 2.0 * (1.0 - hm.sqrt()), epsilon = 1e-12);
        // Rankine–Hugoniot: mass and momentum fluxes jump by σ times the jumps.
        let sig = s.shock_speed;
        approx::assert_abs_diff_eq!(hm * um, sig * (hm - hr), epsilon = 1e-12);
        let flux = |h: f64, u: f64| h * u * u + 0.5 * g * h * h;
        approx::assert_abs_diff_eq!(flux(hm, um) - flux(hr, 0.0), sig * hm * um, epsilon = 1e-10);
        let t = 0.8;
        let (a, b) = s.fan(t);
        let (h0, _) = s.at(a - 1e-12, t);
        let (h1, _) = s.at(a + 1e-12, t);
        approx::assert_abs_diff_eq!(h0, h1, epsilon = 1e-9);
        let (h2, u2) = s.at(b - 1e-12, t);
        approx::assert_abs_diff_eq!(h2, hm, epsilon = 1e-9);
        approx::assert_abs_diff_eq!(u2, um, epsilon = 1e-9);
    }
}
