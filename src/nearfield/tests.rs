//! The correction's derivatives against central differences of its energy and velocity, in
//! 1D and 2D, with a smooth test kernel (a Gaussian, finite at 0).

use super::{ExactKernel, NearField, NearFieldParams};
use crate::basis::BSpline3;
use crate::grid::Grid;
use crate::linalg::fe;
use crate::quadratic::CirculantLagrangian;

/// $G(d) = e^{-|d|^2/(2s^2)}$.
pub(crate) struct Gauss {
    pub s: f64,
}

impl<const D: usize> ExactKernel<D> for Gauss {
    fn value(&self, d: [f64; D]) -> f64 {
        (-d.iter().map(|x| x * x).sum::<f64>() / (2.0 * self.s * self.s)).exp()
    }
    fn gradient(&self, d: [f64; D]) -> [f64; D] {
        let g = <Self as ExactKernel<D>>::value(self, d);
        std::array::from_fn(|j| -d[j] / (self.s * self.s) * g)
    }
    fn hessian(&self, d: [f64; D]) -> [[f64; D]; D] {
        let g = <Self as ExactKernel<D>>::value(self, d);
        let s2 = self.s * self.s;
        std::array::from_fn(|j| {
            std::array::from_fn(|k| (d[j] * d[k] / (s2 * s2) - if j == k { 1.0 / s2 } else { 0.0 }) * g)
        })
    }
    fn self_value(&self) -> Option<f64> {
        Some(1.0)
    }
    fn name(&self) -> &'static str {
        "gauss"
    }
}

fn setup<const D: usize>(cells: usize, n: usize) -> (NearField<D>, Vec<f64>, Vec<f64>) {
    let grid = Grid::new([cells; D], [1.0; D]).unwrap();
    let mut t = fe::mass(&grid, 1.0);
    t.extend(fe::stiffness(&grid, 0.01));
    let mut lag = CirculantLagrangian::new(grid, t).unwrap();
    let h = 1.0 / cells as f64;
    let params = NearFieldParams { cutoff: 3.0, switch_from: 1.0 };
    let near = NearField::new::<BSpline3, _>(&mut lag, Box::new(Gauss { s: 2.0 * h }), params).unwrap();
    // Particles within a few cells of each other (many pairs in the switch), some across
    // the periodic boundary.
    let q: Vec<f64> =
        (0..n * D).map(|i| (0.97 + 0.31 * ((i * 7919 % 101) as f64 / 101.0)).rem_euclid(1.0)).collect();
    let p: Vec<f64> = (0..n * D).map(|i| ((i * 104729 % 1000) as f64 / 1000.0 - 0.5) * 0.3).collect();
    (near, q, p)
}

fn energy<const D: usize>(near: &mut NearField<D>, q: &[f64], p: &[f64]) -> f64 {
    near.prepare(q);
    near.energy(p)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// $\partial E/\partial P_a = \delta v_a$, $\partial E/\partial Q_a = P_a\cdot\delta A_a$, and the
/// position derivative of $(\delta v, \delta A)$, by central differences.
fn derivatives<const D: usize>(cells: usize, n: usize) {
    let (mut near, q, p) = setup::<D>(cells, n);
    near.prepare_second(&q);
    assert!(near.pairs() > 2 * n, "too few pairs ({}) to test anything", near.pairs());
    let (mut v, mut a) = (vec![0.0; n * D], vec![0.0; n * D * D]);
    near.add(&p, Some(&mut v), Some(&mut a));
    let e = 1e-6;
    let mut worst = 0.0f64;
    for i in 0..n * D {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[i] += e;
        pm[i] -= e;
        let fd = (energy(&mut near, &q, &pp) - energy(&mut near, &q, &pm)) / (2.0 * e);
        worst = worst.max((fd - v[i]).abs());
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[i] += e;
        qm[i] -= e;
        let fd = (energy(&mut near, &qp, &p) - energy(&mut near, &qm, &p)) / (2.0 * e);
        let (b, j) = (i / D, i % D);
        let pa: f64 = (0..D).map(|r| p[b * D + r] * a[b * D * D + r * D + j]).sum();
        worst = worst.max((fd - pa).abs());
    }
    let scale = max_abs(&v).max(max_abs(&a));
    assert!(worst < 1e-7 * scale, "first derivatives: error {worst:e} (scale {scale:e}), D = {D}");
    // Position derivative of the velocity and gradient.
    let dq: Vec<f64> = (0..n * D).map(|i| ((i * 31337 % 97) as f64 / 97.0 - 0.5) * 1e-3).collect();
    let (mut dv, mut da) = (vec![0.0; n * D], vec![0.0; n * D * D]);
    near.prepare_second(&q);
    near.add_position_derivative(&p, &dq, &mut dv, &mut da);
    // The ∇₁ part of δv is A_corr δq_a.
    for b in 0..n {
        for r in 0..D {
            dv[b * D + r] += (0..D).map(|c| a[b * D * D + r * D + c] * dq[b * D + c]).sum::<f64>();
        }
    }
    let eval = |near: &mut NearField<D>, s: f64| {
        let qs: Vec<f64> = q.iter().zip(&dq).map(|(x, d)| x + s * d).collect();
        near.prepare(&qs);
        let (mut v, mut a) = (vec![0.0; n * D], vec![0.0; n * D * D]);
        near.add(&p, Some(&mut v), Some(&mut a));
        (v, a)
    };
    let ((vp, ap), (vm, am)) = (eval(&mut near, 1e-3), eval(&mut near, -1e-3));
    let fd_v: Vec<f64> = vp.iter().zip(&vm).map(|(x, y)| (x - y) / 2e-3).collect();
    let fd_a: Vec<f64> = ap.iter().zip(&am).map(|(x, y)| (x - y) / 2e-3).collect();
    let ev = fd_v.iter().zip(&dv).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let ea = fd_a.iter().zip(&da).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(ev < 1e-6 * max_abs(&dv), "position derivative of δv: error {ev:e} of {:e}", max_abs(&dv));
    assert!(ea < 1e-6 * max_abs(&da), "position derivative of δA: error {ea:e} of {:e}", max_abs(&da));
}

#[test]
fn correction_derivatives_match_finite_differences() {
    derivatives::<1>(24, 12);
    derivatives::<2>(12, 10);
}

#[test]
fn bad_parameters_and_density_lagrangians_are_refused() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let mut lag = CirculantLagrangian::new(grid, fe::mass(&Grid::new([16], [1.0]).unwrap(), 1.0)).unwrap();
    let k = || Box::new(Gauss { s: 0.1 });
    for (cutoff, switch_from) in [(2.0, 2.0), (f64::NAN, 1.0), (3.0, -1.0)] {
        let err = NearField::<1>::new::<BSpline3, _>(&mut lag, k(), NearFieldParams { cutoff, switch_from });
        assert!(matches!(err, Err(super::NearFieldError::InvalidParams { .. })), "{cutoff} {switch_from}");
    }
    let err =
        NearField::<1>::new::<BSpline3, _>(&mut lag, k(), NearFieldParams { cutoff: 8.0, switch_from: 2.0 });
    assert!(matches!(err, Err(super::NearFieldError::CutoffTooLarge { .. })));
}
