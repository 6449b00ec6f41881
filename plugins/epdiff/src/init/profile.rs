//! Momentum profiles $m(x)$ on the periodic box.

use vpm::Grid;

use super::{min_image, InitError};

/// A momentum density $m(x) \in \mathbb{R}^D$. Distances are periodic (nearest image).
#[derive(Clone, Debug, PartialEq)]
pub enum MomentumProfile<const D: usize> {
    /// $m(x) = A \prod_a \operatorname{sech}^2(x_a - c_a)$ (in 1D the paper's Fig 4–5 datum
    /// $m_0 = \operatorname{sech}^2(x - x_0)$ for $\alpha = 1$).
    Sech2 { center: [f64; D], amplitude: [f64; D] },
    /// $m(x) = A \exp(-|x - c|^2 / (2 w^2))$.
    Gaussian { center: [f64; D], width: f64, amplitude: [f64; D] },
    /// $m(x) = $ `value` inside the box `lo < x < hi`, zero outside (the paper's Fig 8 with
    /// `value = (1, 0)`).
    TopHat { lo: [f64; D], hi: [f64; D], value: [f64; D] },
    /// A sum of profiles.
    Sum(Vec<MomentumProfile<D>>),
}

impl<const D: usize> MomentumProfile<D> {
    /// Check the parameters (finite numbers, positive width, `lo < hi`).
    pub fn validate(&self) -> Result<(), InitError> {
        let finite = |v: &[f64], what: &str| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(InitError::BadProfile { reason: format!("{what} must be finite") })
            }
        };
        match self {
            MomentumProfile::Sech2 { center, amplitude } => {
                finite(center, "sech2 center")?;
                finite(amplitude, "sech2 amplitude")
            }
            MomentumProfile::Gaussian { center, width, amplitude } => {
                finite(center, "gaussian center")?;
                finite(amplitude, "gaussian amplitude")?;
                if !(width.is_finite() && *width > 0.0) {
                    return Err(InitError::BadProfile {
                        reason: format!("gaussian width {width} must be > 0"),
                    });
                }
                Ok(())
            }
            MomentumProfile::TopHat { lo, hi, value } => {
                finite(lo, "top hat lo")?;
                finite(hi, "top hat hi")?;
                finite(value, "top hat value")?;
                if (0..D).any(|a| lo[a] >= hi[a]) {
                    return Err(InitError::BadProfile {
                        reason: "top hat needs lo < hi on every axis".into(),
                    });
                }
                Ok(())
            }
            MomentumProfile::Sum(parts) => parts.iter().try_for_each(|p| p.validate()),
        }
    }

    /// $m(x)$ on the periodic box of `grid`.
    pub fn eval(&self, grid: &Grid<D>, x: [f64; D]) -> [f64; D] {
        let len = grid.length();
        match self {
            MomentumProfile::Sech2 { center, amplitude } => {
                let mut s = 1.0;
                for a in 0..D {
                    let c = min_image(x[a], center[a], len[a]).cosh();
                    s /= c * c;
                }
                std::array::from_fn(|c| amplitude[c] * s)
            }
            MomentumProfile::Gaussian { center, width, amplitude } => {
                let r2: f64 = (0..D).map(|a| min_image(x[a], center[a], len[a]).powi(2)).sum();
                let g = (-r2 / (2.0 * width * width)).exp();
                std::array::from_fn(|c| amplitude[c] * g)
            }
            MomentumProfile::TopHat { lo, hi, value } => {
                // Inside when some periodic image of x lies in (lo, hi).
                let inside = (0..D).all(|a| {
                    let xs = lo[a] + (x[a] - lo[a]).rem_euclid(len[a]);
                    xs > lo[a] && xs < hi[a]
                });
                if inside {
                    *value
                } else {
                    [0.0; D]
                }
            }
            MomentumProfile::Sum(parts) => {
                let mut m = [0.0; D];
                for p in parts {
                    let v = p.eval(grid, x);
                    for a in 0..D {
                        m[a] += v[a];
                    }
                }
                m
            }
        }
    }
}
