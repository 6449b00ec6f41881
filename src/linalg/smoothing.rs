//! The density smoothing $S = (I - \ell^2 \Delta_h)^{-1}$ of the Hamiltonian particle-mesh
//! method (Frank, Gottwald & Reich), and the potential energy it defines.
//!
//! $\Delta_h$ is the standard second-difference Laplacian, per axis
//! $(f_{k+1} - 2 f_k + f_{k-1}) / h^2$; on a periodic grid $S$ is circulant with symbol
//! $1 / (1 + \ell^2 \sum_a (2 - 2\cos\theta_a)/h_a^2)$ and is applied by real FFTs.
//! $\ell = 0$ is the identity (no FFT). The potential energy of the fluid models is
//! $V_{\rm pot} = \tfrac{g}{2} V \sum_k \rho_k (S\rho)_k$, with $\partial V_{\rm pot}/\partial\rho = g V S\rho$
//! ($S$ is symmetric).

use super::circulant::{CirculantError, CirculantOperator, SeparableTerm};
use crate::grid::Grid;

/// $S = (I - \ell^2\Delta_h)^{-1}$ on a periodic grid.
#[derive(Clone, Debug)]
pub struct Smoothing<const D: usize> {
    ell: f64,
    /// $I - \ell^2 \Delta_h$, or `None` for $\ell = 0$.
    op: Option<CirculantOperator<D>>,
}

impl<const D: usize> Smoothing<D> {
    /// The smoothing of length `ell` (finite, ≥ 0).
    pub fn new(grid: &Grid<D>, ell: f64) -> Result<Self, CirculantError> {
        if !(ell.is_finite() && ell >= 0.0) {
            return Err(CirculantError::BadParameter { name: "smoothing length", value: ell });
        }
        if ell == 0.0 {
            return Ok(Self { ell, op: None });
        }
        let h = grid.spacing();
        let mut terms = vec![SeparableTerm { coef: 1.0, stencils: std::array::from_fn(|_| vec![1.0]) }];
        for a in 0..D {
            terms.push(SeparableTerm {
                coef: ell * ell,
                stencils: std::array::from_fn(|b| {
                    if a == b {
                        vec![2.0 / (h[a] * h[a]), -1.0 / (h[a] * h[a])]
                    } else {
                        vec![1.0]
                    }
                }),
            });
        }
        Ok(Self { ell, op: Some(CirculantOperator::new(grid.clone(), terms)?) })
    }

    /// The length $\ell$.
    pub fn length(&self) -> f64 {
        self.ell
    }

    /// The operator $I - \ell^2 \Delta_h$ that [`apply`](Self::apply) inverts (`None` for
    /// $\ell = 0$): its [`terms`](CirculantOperator::terms) build the same solve on a
    /// decomposed grid (`vpm-distributed`).
    pub fn operator(&self) -> Option<&CirculantOperator<D>> {
        self.op.as_ref()
    }

    /// `out = S f`.
    pub fn apply(&mut self, f: &[f64], out: &mut [f64]) {
        match &mut self.op {
            None => out.copy_from_slice(f),
            Some(op) => op.solve_scalar(f, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// $(I - \ell^2\Delta_h) S f = f$ with $\Delta_h$ applied by its stencil.
    #[test]
    fn inverts_the_screened_laplacian() {
        let grid = Grid::new([8, 6], [1.0, 2.0]).unwrap();
        let ell = 0.3;
        let mut s = Smoothing::new(&grid, ell).unwrap();
        let f: Vec<f64> = (0..48).map(|k| ((k * 37) % 11) as f64 - 5.0).collect();
        let mut sf = vec![0.0; 48];
        s.apply(&f, &mut sf);
        let h = grid.spacing();
        for k in 0..48 {
            let [i, j] = grid.unflat(k);
            let at = |di: i64, dj: i64| {
                let ii = (i as i64 + di).rem_euclid(8) as usize;
                let jj = (j as i64 + dj).rem_euclid(6) as usize;
                sf[grid.flat([ii, jj])]
            };
            let lap = (at(1, 0) - 2.0 * at(0, 0) + at(-1, 0)) / (h[0] * h[0])
                + (at(0, 1) - 2.0 * at(0, 0) + at(0, -1)) / (h[1] * h[1]);
            approx::assert_abs_diff_eq!(sf[k] - ell * ell * lap, f[k], epsilon = 1e-12);
        }
        let mut id = Smoothing::new(&grid, 0.0).unwrap();
        id.apply(&f, &mut sf);
        assert_eq!(sf, f);
        assert!(Smoothing::new(&grid, -1.0).is_err());
    }
}

/// The smoothed potential energy $V_{\rm pot}(\rho) = \tfrac g2 V \sum_k \rho_k (S\rho)_k$ of the
/// fluid models, with its gradient $g V S\rho$ and the gradient's derivative $g V S\,\delta\rho$.
///
/// The FFT scratch sits behind a lock so that the methods take `&self`, as the value methods
/// of [`crate::FluidLagrangian`] do.
#[derive(Debug)]
pub struct SmoothedPotential<const D: usize> {
    g: f64,
    vol: f64,
    smoothing: std::sync::Mutex<Smoothing<D>>,
}

impl<const D: usize> SmoothedPotential<D> {
    /// Gravity `g` and smoothing length `ell` (both finite, ≥ 0) on `grid`.
    pub fn new(grid: &Grid<D>, g: f64, ell: f64) -> Result<Self, CirculantError> {
        if !(g.is_finite() && g >= 0.0) {
            return Err(CirculantError::BadParameter { name: "gravity", value: g });
        }
        Ok(Self { g, vol: grid.cell_volume(), smoothing: std::sync::Mutex::new(Smoothing::new(grid, ell)?) })
    }

    /// Gravity.
    pub fn gravity(&self) -> f64 {
        self.g
    }

    /// The smoothing length $\ell$.
    pub fn length(&self) -> f64 {
        self.lock().length()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Smoothing<D>> {
        self.smoothing.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// $V_{\rm pot}(\rho)$.
    pub fn energy(&self, rho: &[f64]) -> f64 {
        let mut s = vec![0.0; rho.len()];
        self.lock().apply(rho, &mut s);
        0.5 * self.g * self.vol * rho.iter().zip(&s).map(|(a, b)| a * b).sum::<f64>()
    }

    /// `out = ∂V_pot/∂ρ = g V S ρ` (also the gradient's derivative in direction `rho`: the
    /// map is linear).
    pub fn gradient(&self, rho: &[f64], out: &mut [f64]) {
        self.lock().apply(rho, out);
        let c = self.g * self.vol;
        out.iter_mut().for_each(|x| *x *= c);
    }
}
