//! Momentum profiles $m(x)$ on the periodic box.

use crate::Grid;

use super::{min_image, InitError};

/// A momentum density $m(x) \in \mathbb{R}^D$. Distances are periodic (nearest image).
#[derive(Clone, Debug, PartialEq)]
pub enum MomentumProfile<const D: usize> {
    /// $m(x) = A \prod_a \operatorname{sech}^2(x_a - c_a)$ (in 1D the paper's Fig 4–5 datum
    /// $m_0 = \operatorname{sech}^2(x - x_0)$ for $\alpha = 1$).
    Sech2 { center: [f64; D], amplitude: [f64; D] },
    /// $m(x) = A \operatorname{sech}^2(|x - c| / w)$, radial (the `vpm` scene profile
    /// `sech2`; equal to [`Sech2`](Self::Sech2) in 1D with $w = 1$).
    RadialSech2 { center: [f64; D], width: f64, amplitude: [f64; D] },
    /// $m(x) = A \exp(-|x - c|^2 / (2 w^2))$.
    Gaussian { center: [f64; D], width: f64, amplitude: [f64; D] },
    /// $m(x) = $ `value` inside the box `lo < x < hi`, zero outside (the paper's Fig 8 with
    /// `value = (1, 0)`).
    TopHat { lo: [f64; D], hi: [f64; D], value: [f64; D] },
    /// $m(x) = A$ everywhere.
    Constant { value: [f64; D] },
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
            MomentumProfile::RadialSech2 { center, width, amplitude } => {
                finite(center, "sech2 center")?;
                finite(amplitude, "sech2 amplitude")?;
                positive_width(*width, "sech2")
            }
            MomentumProfile::Gaussian { center, width, amplitude } => {
                finite(center, "gaussian center")?;
                finite(amplitude, "gaussian amplitude")?;
                positive_width(*width, "gaussian")
            }
            MomentumProfile::Constant { value } => finite(value, "constant value"),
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
            MomentumProfile::RadialSech2 { center, width, amplitude } => {
                let r2: f64 = (0..D).map(|a| min_image(x[a], center[a], len[a]).powi(2)).sum();
                let c = (r2.sqrt() / width).cosh();
                let s = 1.0 / (c * c);
                std::array::from_fn(|k| amplitude[k] * s)
            }
            MomentumProfile::Constant { value } => *value,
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

fn positive_width(width: f64, what: &str) -> Result<(), InitError> {
    if width.is_finite() && width > 0.0 {
        Ok(())
    } else {
        Err(InitError::BadProfile { reason: format!("{what} width {width} must be > 0") })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radial_sech2_and_constant() {
        let grid = Grid::new([8, 8], [4.0, 4.0]).unwrap();
        let p = MomentumProfile::RadialSech2 { center: [0.5, 0.5], width: 2.0, amplitude: [1.0, -2.0] };
        p.validate().unwrap();
        // (3.5, 4.5) is the periodic image of (-0.5, 0.5): |x - c| = 1, r = 1/2.
        let m = p.eval(&grid, [3.5, 0.5 + 4.0]);
        let s = 1.0 / (0.5f64).cosh().powi(2);
        assert!((m[0] - s).abs() < 1e-15 && (m[1] + 2.0 * s).abs() < 1e-15, "{m:?}");
        assert_eq!(p.eval(&grid, [0.5, 0.5]), [1.0, -2.0]);
        let bad = MomentumProfile::RadialSech2 { center: [0.0; 2], width: 0.0, amplitude: [1.0; 2] };
        assert!(bad.validate().is_err());
        // 1D with w = 1 it is the paper's sech² datum.
        let g1 = Grid::new([8], [20.0]).unwrap();
        let r = MomentumProfile::RadialSech2 { center: [5.0], width: 1.0, amplitude: [1.0] };
        let q = MomentumProfile::Sech2 { center: [5.0], amplitude: [1.0] };
        assert!((r.eval(&g1, [6.3])[0] - q.eval(&g1, [6.3])[0]).abs() < 1e-15);
        let c = MomentumProfile::Constant { value: [0.5, 0.0] };
        c.validate().unwrap();
        assert_eq!(c.eval(&grid, [1.7, 3.9]), [0.5, 0.0]);
        assert!(MomentumProfile::Constant { value: [f64::NAN, 0.0] }.validate().is_err());
    }
}
