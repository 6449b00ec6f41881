//! Landmark matching by Levenberg–Marquardt on the Gauss–Newton model: dense and matrix-free
//! steps reach gtol = 1e-10 at the same minimiser, which L-BFGS (gtol = 1e-7) agrees with;
//! the gradient there is checked against central differences of J; bad parameters are
//! refused and the hook can stop the run.
//!
//! `cargo test --release -p vpm-matching --test integration -- gauss_newton:: --nocapture`
//! prints iterations and times.

use crate::landmarks::landmarks;
use vpm_matching::{match_landmarks, GaussNewtonParams, MatchError, MatchParams, Optimizer};

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn dense_and_matrix_free_steps_reach_gtol_1e_10_at_the_lbfgs_minimiser() {
    let gtol = 1e-10;
    let (mut lm, p_true) = landmarks::<2>([16, 16], "stormer-verlet", 6, 0.05);
    let start = vec![0.0; p_true.len()];
    let dense =
        lm.gauss_newton(&start, &GaussNewtonParams { gtol, max_iter: 100, ..Default::default() }, None);
    let dense = dense.unwrap();
    let mf_params = GaussNewtonParams { gtol, max_iter: 100, matrix_free_above: 0, ..Default::default() };
    let mf = lm.gauss_newton(&start, &mf_params, None).unwrap();
    for (name, r) in [("dense", &dense), ("matrix-free", &mf)] {
        eprintln!(
            "2D Gauss-Newton {name}: {} iterations, {} evaluations, {} tangent directions, {:.3} s, {}; \
             |grad J| = {:.2e} ({:.2e} relative)",
            r.iterations,
            r.evaluations,
            r.tangent_directions,
            r.wall_s,
            r.reason,
            r.grad_norm(),
            r.grad_norm() / r.grad_norm_initial
        );
        assert!(r.converged && r.grad_norm() <= gtol, "{name}: {}", r.reason);
        assert_eq!(r.optimizer, Optimizer::GaussNewton);
        assert_eq!(r.history.len() as u64, r.iterations + 1);
        assert!(r
            .history
            .windows(2)
            .all(|w| w[1].objective <= w[0].objective + 1e-12 * w[0].objective.abs()));
    }
    assert!(dense.iterations <= 15, "dense Gauss-Newton took {} iterations", dense.iterations);
    let scale = dense.p0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(max_diff(&dense.p0, &mf.p0) <= 1e-7 * scale, "{:e}", max_diff(&dense.p0, &mf.p0));
    // L-BFGS (with restarts) to its own gtol finds the same minimiser.
    let params = MatchParams { gtol: 1e-7, max_iter: 500, ..Default::default() };
    let (lb, mut lm) = match_landmarks(lm, &start, &params).unwrap();
    assert!(lb.converged, "L-BFGS: {}", lb.reason);
    eprintln!(
        "L-BFGS: {} iterations, {} restarts; P0 differs by {:.2e}",
        lb.iterations,
        lb.restarts,
        max_diff(&lb.p0, &dense.p0)
    );
    assert!(max_diff(&lb.p0, &dense.p0) <= 1e-4 * scale);
    // The gradient at the Gauss-Newton minimiser against central differences of J.
    let eps = 1e-7;
    let fd: Vec<f64> = (0..start.len())
        .map(|k| {
            let (mut a, mut b) = (dense.p0.clone(), dense.p0.clone());
            a[k] += eps;
            b[k] -= eps;
            (lm.objective(&a).unwrap() - lm.objective(&b).unwrap()) / (2.0 * eps)
        })
        .collect();
    let g0 = dense.grad_norm_initial;
    eprintln!("|FD grad J| at the minimiser {:.2e} (initial |grad J| {g0:.2e})", norm(&fd));
    assert!(norm(&fd) <= 1e-7 * g0, "finite-difference gradient {:e}", norm(&fd));
}

#[test]
fn bad_parameters_are_refused_and_the_hook_stops_the_run() {
    let (mut lm, p_true) = landmarks::<1>([32], "stormer-verlet", 6, 0.05);
    let start = vec![0.0; p_true.len()];
    for params in [
        GaussNewtonParams { gtol: 0.0, ..Default::default() },
        GaussNewtonParams { eta: 1.0, ..Default::default() },
        GaussNewtonParams { max_cg: 0, ..Default::default() },
    ] {
        let e = lm.gauss_newton(&start, &params, None).unwrap_err();
        assert!(matches!(e, MatchError::BadInput { .. }), "{e}");
    }
    assert!(matches!(
        lm.gauss_newton(&[0.0; 2], &Default::default(), None),
        Err(MatchError::BadInput { .. })
    ));
    let stop = Box::new(|r: &vpm_matching::IterRow| r.iteration < 1);
    let params = GaussNewtonParams { gtol: 1e-12, ..Default::default() };
    let r = lm.gauss_newton(&start, &params, Some(stop)).unwrap();
    assert!(r.interrupted && !r.converged && r.iterations == 1, "{}", r.reason);
    assert!(r.reason.contains("interrupted"), "{}", r.reason);
    let full = lm.gauss_newton(&start, &params, None).unwrap();
    assert!(full.converged && full.iterations > 1, "{}", full.reason);
    let key = |h: &[vpm_matching::IterRow]| h.iter().map(|r| (r.iteration, r.objective)).collect::<Vec<_>>();
    assert_eq!(key(&r.history), key(&full.history[..2]));
}
