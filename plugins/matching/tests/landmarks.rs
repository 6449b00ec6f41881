//! Landmark matching: exact shooting recovers a known $P_0$; L-BFGS converges to the gradient
//! tolerance, with the gradient checked against central differences of $J$.
//!
//! `cargo test --release -p vpm-matching -- --nocapture` prints iterations and times.

use std::sync::{Arc, Mutex};
use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;

use vpm_matching::{match_landmarks, minimize, minimize_observed, ExactParams, Landmarks, MatchParams};

pub(crate) type Lm<const D: usize> = Landmarks<D, CirculantLagrangian<D>, BSplineDistribution<D, BSpline3>>;

pub(crate) fn landmarks<const D: usize>(
    cells: [usize; D],
    scheme: &str,
    n: usize,
    sigma: f64,
) -> (Lm<D>, Vec<f64>) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.1f64.powi(2)));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<D, BSpline3>::new(grid);
    let solver = SolverParams { tol: 1e-14, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams { rtol: 1e-13, ..Default::default() }).unwrap();
    // Template on a circle (2D) or evenly spread (1D); momenta a smooth field.
    let mut q = Vec::new();
    let mut p = Vec::new();
    for i in 0..n {
        let s = i as f64 / n as f64;
        let th = std::f64::consts::TAU * s;
        if D == 1 {
            q.push(0.2 + 0.6 * s);
            p.push(0.015 * (th).sin() + 0.005);
        } else {
            q.extend([0.5 + 0.2 * th.cos(), 0.5 + 0.2 * th.sin()]);
            p.extend([0.004 * th.cos() * (1.0 + 0.5 * (2.0 * th).sin()), 0.004 * th.sin()]);
        }
    }
    let mut lm = Landmarks::new(shooting, q.clone(), q.clone(), sigma, 1.0, 10).unwrap();
    let y = lm.shoot(&p).unwrap();
    let moved = y.iter().zip(&q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    eprintln!("{D}D {scheme}: the known P0 moves the template by up to {moved:.3}");
    assert!(moved > 0.02, "the test deformation is too small ({moved})");
    let shooting = std::mem::replace(lm.shooting_mut(), dummy_shooting::<D>(cells));
    (Landmarks::new(shooting, q, y, sigma, 1.0, 10).unwrap(), p)
}

/// A throw-away shooting map, to move the real one out of a `Landmarks`.
fn dummy_shooting<const D: usize>(
    cells: [usize; D],
) -> Shooting<D, CirculantLagrangian<D>, BSplineDistribution<D, BSpline3>> {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let terms = vpm::linalg::fe::mass(&grid, 1.0);
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<D, BSpline3>::new(grid);
    let integ = Integrator::new(lag, dist, Scheme::symplectic_euler_a(), SolverParams::default()).unwrap();
    Shooting::new(integ, AdjointParams::default()).unwrap()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / b.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn exact<const D: usize>(cells: [usize; D], n: usize) {
    for scheme in ["symplectic-euler-a", "stormer-verlet", "implicit-midpoint", "composition-4"] {
        let (mut lm, p_true) = landmarks::<D>(cells, scheme, n, 0.0);
        let info = lm.shoot_exact(&vec![0.0; p_true.len()], &ExactParams::default()).unwrap();
        let err = rel(&info.p0, &p_true);
        eprintln!(
            "{D}D {scheme}: exact shooting from P0 = 0, {} Gauss-Newton iterations, {:.3} s, \
             residuals {:?}, P0 relative error {err:.2e}",
            info.iterations,
            info.wall_s,
            info.residuals.iter().map(|r| format!("{r:.1e}")).collect::<Vec<_>>()
        );
        assert!(err <= 1e-8, "{D}D {scheme}: recovered P0 relative error {err:e}");
    }
}

#[test]
fn exact_shooting_recovers_a_known_momentum_1d() {
    exact::<1>([32], 6);
}

#[test]
fn matrix_free_exact_shooting_recovers_a_known_momentum() {
    let (mut lm, p_true) = landmarks::<2>([16, 16], "stormer-verlet", 6, 0.0);
    let params = ExactParams { matrix_free_above: 0, ..Default::default() };
    let info = lm.shoot_exact(&vec![0.0; p_true.len()], &params).unwrap();
    let err = rel(&info.p0, &p_true);
    eprintln!(
        "2D stormer-verlet: matrix-free exact shooting, {} Gauss-Newton iterations, {} tangent sweeps, {:.3} s, \
         P0 relative error {err:.2e}",
        info.iterations, info.products, info.wall_s
    );
    assert!(err <= 1e-8, "matrix-free: recovered P0 relative error {err:e}");
}

#[test]
fn exact_shooting_recovers_a_known_momentum_2d() {
    exact::<2>([16, 16], 6);
}

fn lbfgs<const D: usize>(cells: [usize; D], n: usize, sigma: f64) {
    let (mut lm, p_true) = landmarks::<D>(cells, "stormer-verlet", n, sigma);
    // The gradient at the start against central differences of J.
    let p_start = vec![0.0; p_true.len()];
    let p_probe: Vec<f64> = p_true.iter().map(|v| 0.5 * v).collect();
    let fd_check = |lm: &mut Lm<D>, p: &[f64]| {
        let g = lm.evaluate(p).unwrap().gradient;
        let eps = 1e-7;
        let fd: Vec<f64> = (0..p.len())
            .map(|k| {
                let (mut a, mut b) = (p.to_vec(), p.to_vec());
                a[k] += eps;
                b[k] -= eps;
                (lm.evaluate(&a).unwrap().objective - lm.evaluate(&b).unwrap().objective) / (2.0 * eps)
            })
            .collect();
        (g, fd)
    };
    let (g, fd) = fd_check(&mut lm, &p_probe);
    let e = rel(&fd, &g);
    assert!(e <= 1e-6, "{D}D: gradient of J against central differences: {e:e}");
    let gtol = 1e-7;
    let dir = std::env::temp_dir().join(format!("vpm-matching-{D}d-{}.csv", std::process::id()));
    let params = MatchParams { gtol, max_iter: 500, csv: Some(dir.clone()), ..Default::default() };
    let (res, mut lm) = match_landmarks(lm, &p_start, &params).unwrap();
    let gnorm = res.best.gradient.iter().map(|g| g * g).sum::<f64>().sqrt();
    let (_, fd_end) = fd_check(&mut lm, &res.p0);
    let fd_norm = fd_end.iter().map(|g| g * g).sum::<f64>().sqrt();
    let csv = std::fs::read_to_string(&dir).unwrap();
    let _ = std::fs::remove_file(&dir);
    eprintln!(
        "{D}D L-BFGS sigma = {sigma}: {} iterations, {} evaluations, {:.3} s, {}; J = {:.6e} (E {:.3e}, data {:.3e}), \
         |grad J| = {gnorm:.2e}, |FD grad J| = {fd_norm:.2e}; start: FD rel err {e:.2e}; CSV rows {}",
        res.iterations,
        res.evaluations,
        res.wall_s,
        res.reason,
        res.best.objective,
        res.best.energy,
        res.best.data,
        csv.lines().count() - 1
    );
    assert!(res.converged, "{D}D: L-BFGS stopped: {}", res.reason);
    assert!(gnorm <= gtol, "{D}D: gradient norm {gnorm:e}");
    assert!(fd_norm <= 1e-5, "{D}D: finite-difference gradient at the optimum {fd_norm:e}");
    assert_eq!(csv.lines().next(), Some("iteration,objective,energy,data,grad_norm,wall_s"));
    assert_eq!(csv.lines().count() - 1, res.history.len());
    // The matched shape is close to the target (the energy term pulls it back a little).
    let miss = res
        .best
        .q_final
        .iter()
        .zip(&lm.shoot(&p_true).unwrap())
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(miss < 0.05, "{D}D: matched shape misses the target by {miss}");
}

#[test]
fn lbfgs_matching_converges_1d() {
    lbfgs::<1>([32], 6, 0.05);
}

#[test]
fn lbfgs_matching_converges_2d() {
    lbfgs::<2>([16, 16], 6, 0.05);
}

/// The iteration hook sees every logged row, in order; one that always goes on changes
/// nothing; one that says stop ends the run after that row, with that row's iterate as the
/// result (`interrupted`).
#[test]
fn the_iteration_hook_observes_and_can_stop_the_optimiser() {
    let params = MatchParams { gtol: 1e-7, max_iter: 500, ..Default::default() };
    let (lm, p_true) = landmarks::<1>([32], "stormer-verlet", 6, 0.05);
    let start = vec![0.0; p_true.len()];
    let (plain, lm) = minimize(lm, &start, &params).unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let hook = {
        let seen = seen.clone();
        Box::new(move |r: &vpm_matching::IterRow| {
            seen.lock().unwrap().push((r.iteration, r.objective));
            true
        })
    };
    let (watched, lm) = minimize_observed(lm, &start, &params, Some(hook)).unwrap();
    assert_eq!(watched.p0, plain.p0);
    assert_eq!(watched.iterations, plain.iterations);
    let rows: Vec<(u64, f64)> = plain.history.iter().map(|r| (r.iteration, r.objective)).collect();
    assert_eq!(*seen.lock().unwrap(), rows);
    assert!(plain.iterations > 3, "too few iterations to test stopping: {}", plain.iterations);
    let stop = Box::new(|r: &vpm_matching::IterRow| r.iteration < 2);
    // The stopped run keeps its last iterate: the one the hook saw after iteration 2.
    let (stopped, _) = minimize_observed(lm, &start, &params, Some(stop)).unwrap();
    assert!(stopped.interrupted && !stopped.converged, "{}", stopped.reason);
    assert_eq!(stopped.iterations, 2);
    assert!(stopped.reason.contains("interrupted"), "{}", stopped.reason);
    assert_eq!(stopped.best.objective, stopped.history[2].objective);
    let first: Vec<(u64, f64)> = stopped.history.iter().map(|r| (r.iteration, r.objective)).collect();
    assert_eq!(first, rows[..3]);
}
