//! The correction's derivatives against central differences of its energy and velocity, in
//! 1D and 2D, with a smooth test kernel (a Gaussian, finite at 0).

use super::{ExactKernel, NearField, NearFieldParams, Summation};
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
    let params = NearFieldParams { cutoff: 3.0, switch_from: 1.0, ..Default::default() };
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
        let err = NearField::<1>::new::<BSpline3, _>(
            &mut lag,
            k(),
            NearFieldParams { cutoff, switch_from, ..Default::default() },
        );
        assert!(matches!(err, Err(super::NearFieldError::InvalidParams { .. })), "{cutoff} {switch_from}");
    }
    let err = NearField::<1>::new::<BSpline3, _>(
        &mut lag,
        k(),
        NearFieldParams { cutoff: 8.0, switch_from: 2.0, ..Default::default() },
    );
    assert!(matches!(err, Err(super::NearFieldError::CutoffTooLarge { .. })));
}

/// $G(d) = \sum_m c_m e^{-\kappa_m |d|}$ in 1D, one term growing (as the periodic H¹ kernel's
/// image term does), with its exponential sum given: the line sums' kernel.
pub(crate) struct Exponentials {
    pub terms: Vec<(f64, f64)>,
}

impl ExactKernel<1> for Exponentials {
    fn value(&self, d: [f64; 1]) -> f64 {
        self.terms.iter().map(|&(c, k)| c * (-k * d[0].abs()).exp()).sum()
    }
    fn gradient(&self, d: [f64; 1]) -> [f64; 1] {
        [self.terms.iter().map(|&(c, k)| -k * d[0].signum() * c * (-k * d[0].abs()).exp()).sum()]
    }
    fn hessian(&self, d: [f64; 1]) -> [[f64; 1]; 1] {
        [[self.terms.iter().map(|&(c, k)| k * k * c * (-k * d[0].abs()).exp()).sum()]]
    }
    fn self_value(&self) -> Option<f64> {
        Some(self.terms.iter().map(|t| t.0).sum())
    }
    fn exponential_sum(&self) -> Option<Vec<(f64, f64)>> {
        Some(self.terms.clone())
    }
    fn name(&self) -> &'static str {
        "exponentials"
    }
}

fn line_setup(cells: usize, summation: Summation) -> NearField<1> {
    let grid = Grid::new([cells], [1.0]).unwrap();
    let mut t = fe::mass(&grid, 1.0);
    t.extend(fe::stiffness(&grid, 0.01));
    let mut lag = CirculantLagrangian::new(grid, t).unwrap();
    let h = 1.0 / cells as f64;
    let kernel = Exponentials { terms: vec![(1.3, 1.0 / (3.0 * h)), (0.02, -0.5 / h)] };
    let params = NearFieldParams { cutoff: 4.0, switch_from: 2.0, summation, ..Default::default() };
    NearField::new::<BSpline3, _>(&mut lag, Box::new(kernel), params).unwrap()
}

/// Positions that exercise every run of the line sums: a dense cluster inside one cell,
/// particles exactly on top of each other, some across the periodic boundary and outside
/// [0, 1), and a sparse rest.
fn line_positions(cells: usize) -> Vec<f64> {
    let h = 1.0 / cells as f64;
    let mut q: Vec<f64> = (0..60).map(|i| 0.41 + h * 0.3 * ((i * 7919 % 113) as f64 / 113.0)).collect();
    q.extend([0.2, 0.2, 0.2 + 1e-13, 0.5 * h, 1.0 - 0.5 * h, 1.0 + 0.25 * h, -0.75 * h]);
    q.extend((0..40).map(|i| ((i * 104729 % 997) as f64 / 997.0).rem_euclid(1.0)));
    q
}

/// The line sums equal the pair table's to round-off: velocities, gradients, energy and the
/// number of pairs, on a clustered configuration with ties and periodic wrap.
#[test]
fn line_sums_equal_the_pair_table() {
    let cells = 32;
    let q = line_positions(cells);
    let n = q.len();
    let p: Vec<f64> = (0..n).map(|i| ((i * 6151 % 1000) as f64 / 1000.0 - 0.3) * 0.2).collect();
    let mut out = Vec::new();
    for summation in [Summation::Line, Summation::Pairs] {
        let mut near = line_setup(cells, summation);
        assert_eq!(near.summation(), summation);
        near.prepare(&q);
        assert_eq!(near.uses_line_sums(), summation == Summation::Line);
        let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
        near.add(&p, Some(&mut v), Some(&mut a));
        // The one-sided calls agree with the two-sided one bit for bit.
        let (mut v1, mut a1) = (vec![0.0; n], vec![0.0; n]);
        near.add(&p, Some(&mut v1), None);
        near.add(&p, None, Some(&mut a1));
        assert_eq!((&v1, &a1), (&v, &a));
        out.push((v, a, near.energy(&p), near.pairs()));
    }
    let ((v, a, e, pairs), (tv, ta, te, tpairs)) = (&out[0], &out[1]);
    assert_eq!(pairs, tpairs, "pairs within the cutoff");
    assert!(*pairs > 60 * 60, "the cluster's pairs are counted ({pairs})");
    let dv = v.iter().zip(tv).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let da = a.iter().zip(ta).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(dv < 1e-13 * max_abs(tv), "velocity: {dv:e} of {:e}", max_abs(tv));
    assert!(da < 1e-13 * max_abs(ta), "gradient: {da:e} of {:e}", max_abs(ta));
    assert!((e - te).abs() < 1e-13 * te.abs(), "energy {e} against {te}");
}

/// With the line sums, $\partial E/\partial P_a = \delta v_a$ and $\partial E/\partial Q_a =
/// P_a\,\delta A_a$ by central differences.
#[test]
fn line_sums_are_the_energys_derivatives() {
    let cells = 32;
    let mut near = line_setup(cells, Summation::Line);
    // No ties here (the exact kernel's cusp is not differentiable there).
    let q: Vec<f64> = (0..30).map(|i| 0.3 + 0.2 * ((i * 7919 % 113) as f64 / 113.0)).collect();
    let n = q.len();
    let p: Vec<f64> = (0..n).map(|i| ((i * 6151 % 1000) as f64 / 1000.0 - 0.3) * 0.2).collect();
    near.prepare(&q);
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    near.add(&p, Some(&mut v), Some(&mut a));
    let e = 1e-7;
    let (mut wp, mut wq) = (0.0f64, 0.0f64);
    for i in 0..n {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[i] += e;
        pm[i] -= e;
        wp = wp.max(((energy(&mut near, &q, &pp) - energy(&mut near, &q, &pm)) / (2.0 * e) - v[i]).abs());
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[i] += e;
        qm[i] -= e;
        wq = wq
            .max(((energy(&mut near, &qp, &p) - energy(&mut near, &qm, &p)) / (2.0 * e) - p[i] * a[i]).abs());
    }
    let scale = max_abs(&v).max(max_abs(&a) * max_abs(&p));
    assert!(wp < 1e-7 * scale && wq < 1e-7 * scale, "∂E/∂P {wp:e}, ∂E/∂Q {wq:e} (scale {scale:e})");
}

/// The discrete action with the correction's term is stationary along corrected steps of
/// every scheme (line sums and pair table), and the same records fail the check without
/// that term: the check sees the correction.
#[test]
fn the_corrected_action_is_stationary_and_the_plain_one_is_not() {
    use crate::action::check_records;
    use crate::{check_discrete_action, BSplineDistribution, Integrator, ParticleState, Scheme};
    use crate::{SolverKind, SolverParams};
    let cells = 32;
    let grid = Grid::new([cells], [1.0]).unwrap();
    let mut t = fe::mass(&grid, 1.0);
    t.extend(fe::stiffness(&grid, 0.01));
    let lag = CirculantLagrangian::new(grid.clone(), t).unwrap();
    let h = 1.0 / cells as f64;
    let kernel = |line: bool| -> Box<dyn ExactKernel<1>> {
        if line {
            Box::new(Exponentials { terms: vec![(1.0, 1.0 / (3.0 * h)), (0.01, -0.5 / h)] })
        } else {
            Box::new(Gauss { s: 2.0 * h })
        }
    };
    // A cluster and a sparse rest, momenta of both signs.
    let q: Vec<f64> = (0..24).map(|i| 0.3 + 0.25 * ((i * 7919 % 113) as f64 / 113.0).powi(2)).collect();
    let p: Vec<f64> = (0..24).map(|i| 0.02 * (((i * 6151 % 1000) as f64 / 1000.0) - 0.2)).collect();
    let state = ParticleState::<1>::new(q, p);
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = 1e-14;
    for line in [true, false] {
        for scheme in ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint"] {
            let mut l = lag.clone();
            let params = NearFieldParams { summation: Summation::Line, ..Default::default() };
            let near = NearField::new::<BSpline3, _>(&mut l, kernel(line), params).unwrap();
            assert_eq!(near.summation() == Summation::Line, line);
            let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
            let mut integ =
                Integrator::new(l, dist, Scheme::by_name(scheme).unwrap(), solver.clone()).unwrap();
            integ.set_near_field(Some(near));
            let dt = 0.5 * h;
            let c = check_discrete_action(&mut integ, &state, dt, 3).unwrap();
            assert!(c.passes(1e-7), "{scheme}, line sums {line}: {c:?}");
            integ.record_stages(true);
            let mut s = state.clone();
            for _ in 0..3 {
                integ.step(&mut s, dt).unwrap();
            }
            let records = integ.take_stage_records();
            let (l, d, _) = integ.parts_and_near_mut();
            let plain = check_records(l, d, None, &[], &records);
            assert!(plain.worst() > 1e-3, "{scheme}, line sums {line}: the plain action passes: {plain:?}");
            eprintln!(
                "{scheme:18} line sums {line:5}: corrected {:.1e}, without the term {:.1e}",
                c.worst(),
                plain.worst()
            );
        }
    }
}
