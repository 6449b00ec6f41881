//! Curve matching through currents: the data term's gradient and the objective's gradient
//! against central differences, and a circle matched to a three-lobed shape with
//! concavities (Cotter 2008's kind of example), sampled with a different number of points.
//!
//! `cargo test --release -p vpm-matching --test integration -- curves:: --nocapture` prints the run.

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_matching::{minimize, Curves, MatchParams, MatchingProblem, Polyline};

type Cv = Curves<2, CirculantLagrangian<2>, BSplineDistribution<2, BSpline3>>;

fn shape(n: usize, eps: f64) -> Polyline {
    let mut points = Vec::with_capacity(2 * n);
    for i in 0..n {
        let th = std::f64::consts::TAU * i as f64 / n as f64;
        let r = 0.2 * (1.0 + eps * (3.0 * th).cos());
        points.extend([0.5 + r * th.cos(), 0.5 + r * th.sin()]);
    }
    Polyline { points, closed: true }
}

fn problem(sigma: f64) -> Cv {
    let grid = Grid::new([32, 32], [1.0, 1.0]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.01));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<2, BSpline3>::new(grid);
    let metric = (lag.clone(), dist.clone());
    let solver = SolverParams { tol: 1e-13, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams { rtol: 1e-13, ..Default::default() }).unwrap();
    Curves::new(shooting, metric, shape(24, 0.0), &shape(37, 0.15), sigma, 1.0, 5).unwrap()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / b.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn currents_data_gradient_matches_finite_differences() {
    let mut cv = problem(0.1);
    let q = shape(24, 0.05).points;
    let mut g = vec![0.0; q.len()];
    cv.data(&q, &mut g).unwrap();
    let eps = 1e-6;
    let mut scratch = vec![0.0; q.len()];
    let fd: Vec<f64> = (0..q.len())
        .map(|k| {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += eps;
            b[k] -= eps;
            (cv.data(&a, &mut scratch).unwrap() - cv.data(&b, &mut scratch).unwrap()) / (2.0 * eps)
        })
        .collect();
    let e = rel(&fd, &g);
    eprintln!("currents data term: gradient against central differences {e:.2e}");
    assert!(e <= 1e-6, "{e:e}");
}

#[test]
fn circle_matched_to_a_concave_shape() {
    let mut cv = problem(1.0);
    let n = cv.dim();
    // σ so that the data term starts at 0.05.
    let d1 = cv.evaluate(&vec![0.0; n]).unwrap().data;
    let sigma = (d1 / 0.05).sqrt();
    let mut cv = problem(sigma);
    // The objective's gradient against central differences at a non-zero P0.
    let p: Vec<f64> = (0..n).map(|k| 1e-3 * ((k * 7919 % 13) as f64 / 13.0 - 0.5)).collect();
    let g = cv.evaluate(&p).unwrap().gradient;
    let eps = 1e-7;
    let fd: Vec<f64> = (0..n)
        .map(|k| {
            let (mut a, mut b) = (p.clone(), p.clone());
            a[k] += eps;
            b[k] -= eps;
            (cv.evaluate(&a).unwrap().objective - cv.evaluate(&b).unwrap().objective) / (2.0 * eps)
        })
        .collect();
    let e = rel(&fd, &g);
    assert!(e <= 1e-6, "gradient of J against central differences: {e:e}");
    let g0 = cv.evaluate(&vec![0.0; n]).unwrap().gradient.iter().map(|v| v * v).sum::<f64>().sqrt();
    let params = MatchParams { gtol: 1e-4 * g0, max_iter: 300, ..Default::default() };
    let (res, _) = minimize(cv, &vec![0.0; n], &params).unwrap();
    let g = res.best.gradient.iter().map(|v| v * v).sum::<f64>().sqrt();
    eprintln!(
        "curves (24-point circle → 37-point three-lobed shape, σ = {sigma:.3e}): J gradient FD {e:.2e}; \
         {} iterations, {} evaluations, {:.2} s, {}; |grad J| {g0:.2e} → {g:.2e}, data 0.05 → {:.3e}, energy {:.3e}",
        res.iterations, res.evaluations, res.wall_s, res.reason, res.best.data, res.best.energy
    );
    // Radial distance of the matched vertices from the target shape, before and after.
    let radial = |q: &[f64]| {
        q.chunks_exact(2).fold(0.0f64, |m, x| {
            let (dx, dy) = (x[0] - 0.5, x[1] - 0.5);
            let th = dy.atan2(dx);
            m.max(((dx * dx + dy * dy).sqrt() - 0.2 * (1.0 + 0.15 * (3.0 * th).cos())).abs())
        })
    };
    let (before, after) = (radial(&shape(24, 0.0).points), radial(&res.best.q_final));
    eprintln!("  largest radial distance to the target shape: {before:.4} → {after:.4}");
    assert!(after < 0.25 * before, "matched shape: radial distance {before} → {after}");
    assert!(res.best.data < 0.01, "data term only fell to {}", res.best.data);
    assert!(res.converged, "stopped: {} at |grad J| = {g:e}", res.reason);
}

/// A closed curve in 3D: a ring of radius 0.2 tilted about the x axis, its radius modulated
/// by `wobble cos 2θ` and lifted by `lift cos 3θ` along z.
fn ring3(n: usize, wobble: f64, lift: f64) -> Polyline {
    let tilt = 0.5f64;
    let points = (0..n)
        .flat_map(|i| {
            let th = std::f64::consts::TAU * i as f64 / n as f64;
            let r = 0.2 * (1.0 + wobble * (2.0 * th).cos());
            let (x, y) = (r * th.cos(), r * th.sin());
            [0.5 + x, 0.5 + y * tilt.cos(), 0.5 + y * tilt.sin() + lift * (3.0 * th).cos()]
        })
        .collect();
    Polyline { points, closed: true }
}

#[test]
fn curves_in_3d_data_and_objective_gradients_match_finite_differences() {
    let grid = Grid::new([12, 12, 12], [1.0; 3]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.15f64.powi(2)));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<3, BSpline3>::new(grid);
    let metric = (lag.clone(), dist.clone());
    let solver = SolverParams { tol: 1e-13, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams { rtol: 1e-13, ..Default::default() }).unwrap();
    let mut cv =
        Curves::new(shooting, metric, ring3(16, 0.0, 0.0), &ring3(27, 0.2, 0.04), 0.05, 1.0, 4).unwrap();
    let q = ring3(16, 0.05, 0.02).points;
    let (mut g, mut scratch) = (vec![0.0; q.len()], vec![0.0; q.len()]);
    cv.data(&q, &mut g).unwrap();
    // The gradient leaves the template's plane: the problem is 3D.
    assert!(g.chunks_exact(3).any(|v| v[2].abs() > 1e-2 * v[0].abs().max(v[1].abs())), "{g:?}");
    let eps = 1e-6;
    let fd: Vec<f64> = (0..q.len())
        .map(|k| {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[k] += eps;
            b[k] -= eps;
            (cv.data(&a, &mut scratch).unwrap() - cv.data(&b, &mut scratch).unwrap()) / (2.0 * eps)
        })
        .collect();
    let e_data = rel(&fd, &g);
    let n = cv.dim();
    let p: Vec<f64> = (0..n).map(|k| 2e-4 * ((k * 7919 % 13) as f64 / 13.0 - 0.5)).collect();
    let grad = cv.evaluate(&p).unwrap().gradient;
    let eps = 1e-7;
    let fd: Vec<f64> = (0..n)
        .map(|k| {
            let (mut a, mut b) = (p.clone(), p.clone());
            a[k] += eps;
            b[k] -= eps;
            (cv.evaluate(&a).unwrap().objective - cv.evaluate(&b).unwrap().objective) / (2.0 * eps)
        })
        .collect();
    let e_j = rel(&fd, &grad);
    eprintln!("3D curves: data gradient against central differences {e_data:.2e}, J gradient {e_j:.2e}");
    assert!(e_data <= 1e-7, "data gradient {e_data:e}");
    assert!(e_j <= 1e-6, "J gradient {e_j:e}");
}
