//! The generic solvers on small fixed-point problems with known answers.
use vpm::solver::{
    solve, FixedPointProblem, MapError, SolveError, SolverKind, SolverParams, SolverWorkspace,
};

/// $G(x) = a \odot x + 1$ (+ optional rounding-like noise of size `noise`), root $1/(1-a)$.
struct Affine {
    a: Vec<f64>,
    weights: Vec<f64>,
    noise: f64,
    last_x: Vec<f64>,
}

fn hash_noise(x: f64) -> f64 {
    let mut z = x.to_bits().wrapping_mul(0x9E3779B97F4A7C15);
    z ^= z >> 29;
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

impl FixedPointProblem for Affine {
    fn dim(&self) -> usize {
        self.a.len()
    }
    fn weights(&self) -> &[f64] {
        &self.weights
    }
    fn map(&mut self, x: &[f64], gx: &mut [f64], _chained: bool) -> Result<(), MapError> {
        self.last_x.clear();
        self.last_x.extend_from_slice(x);
        for i in 0..x.len() {
            gx[i] = self.a[i] * x[i] + 1.0 + self.noise * hash_noise(x[i]);
        }
        Ok(())
    }
    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError> {
        for i in 0..dx.len() {
            out[i] = self.a[i] * dx[i];
        }
        Ok(())
    }
}

fn problem(a: &[f64], noise: f64) -> Affine {
    Affine { a: a.to_vec(), weights: vec![1.0; a.len()], noise, last_x: Vec::new() }
}

#[test]
fn all_solvers_find_the_root_of_a_contraction() {
    for kind in SolverKind::ALL {
        for depth in [0, 3] {
            let mut p = problem(&[0.5, -0.7, 0.9], 0.0);
            let mut ws = SolverWorkspace::default();
            ws.x = vec![0.0; 3];
            let params =
                SolverParams { kind, anderson_depth: depth, tol: 1e-14, max_iter: 400, ..Default::default() };
            let info = solve(&mut p, &params, &mut ws).unwrap();
            for (i, a) in [0.5, -0.7, 0.9].iter().enumerate() {
                assert!((ws.gx[i] - 1.0 / (1.0 - a)).abs() < 1e-12, "{kind:?} depth {depth}");
            }
            // The tolerance is raised to the round-off floor 8ε·max|x| (x ≈ 10 here).
            assert!(info.residual <= 8.0 * f64::EPSILON * 10.0 + 1e-14);
            if kind == SolverKind::Newton {
                assert!(info.iterations <= 2, "Newton on an affine map: {} iterations", info.iterations);
            }
            if depth == 3 && kind == SolverKind::FixedPoint {
                assert!(info.iterations < 60, "Anderson should beat plain Picard: {}", info.iterations);
            }
        }
    }
}

#[test]
fn fixed_point_diverges_where_newton_converges_and_auto_switches() {
    // |a| > 1: Picard diverges, Newton solves it in one step.
    let a = [-1.8, 0.3];
    let mut ws = SolverWorkspace::default();
    ws.x = vec![0.0; 2];
    let err =
        solve(&mut problem(&a, 0.0), &SolverParams::with_kind(SolverKind::FixedPoint), &mut ws).unwrap_err();
    assert!(matches!(err, SolveError::Diverged { .. } | SolveError::NotConverged { .. }), "{err}");
    for kind in [SolverKind::Newton, SolverKind::Auto] {
        ws.x = vec![0.0; 2];
        let info = solve(&mut problem(&a, 0.0), &SolverParams::with_kind(kind), &mut ws).unwrap();
        assert!((ws.gx[0] - 1.0 / 2.8).abs() < 1e-12);
        assert_eq!(info.switched_to_newton, kind == SolverKind::Auto);
    }
}

#[test]
fn newton_stops_at_the_measured_round_off_floor_and_not_above() {
    // A map whose output carries noise of relative size 1e-10: a tolerance of 1e-14 cannot be
    // met; Newton stops at the measured floor with success and reports the true residual...
    let mut ws = SolverWorkspace::default();
    ws.x = vec![0.0; 4];
    let params = SolverParams { kind: SolverKind::Newton, tol: 1e-14, ..Default::default() };
    let info = solve(&mut problem(&[0.2, 0.4, -0.3, 0.1], 1e-10), &params, &mut ws).unwrap();
    assert!(info.residual > 1e-14 && info.residual < 1e-8, "residual {:e}", info.residual);
    // ...while a problem with no noise and no solution still fails: G(x) = x + 1.
    ws.x = vec![0.0; 1];
    let err = solve(&mut problem(&[1.0], 0.0), &params, &mut ws).unwrap_err();
    assert!(matches!(err, SolveError::Diverged { .. } | SolveError::NotConverged { .. }), "{err}");
}

#[test]
fn fixed_point_stops_at_the_measured_round_off_floor_and_not_above() {
    // The same noisy map for plain fixed point: it stalls at the noise and, measuring the
    // floor as Newton does, succeeds there with its true residual (before, it returned
    // NotConverged, and a long run at the default tolerance stopped).
    let mut ws = SolverWorkspace::default();
    ws.x = vec![0.0; 4];
    let params = SolverParams { kind: SolverKind::FixedPoint, tol: 1e-14, ..Default::default() };
    let info = solve(&mut problem(&[0.2, 0.4, -0.3, 0.1], 1e-10), &params, &mut ws).unwrap();
    assert!(info.residual > 1e-14 && info.residual < 1e-8, "residual {:e}", info.residual);
    // The accepted output is the map at the accepted iterate (the problem's cache matches).
    let root = [1.0 / 0.8, 1.0 / 0.6, 1.0 / 1.3, 1.0 / 0.9];
    for (g, r) in ws.gx.iter().zip(root) {
        assert!((g - r).abs() < 1e-8, "{g} vs {r}");
    }
    // A slow contraction far from its floor still fails when it runs out of iterations.
    ws.x = vec![0.0; 1];
    let slow = SolverParams { kind: SolverKind::FixedPoint, tol: 1e-14, max_iter: 20, ..Default::default() };
    let err = solve(&mut problem(&[0.99], 0.0), &slow, &mut ws).unwrap_err();
    assert!(matches!(err, SolveError::NotConverged { .. }), "{err}");
}

/// Library users get a `Result`, never a panic, from `Integrator::new` and `set_solver` with
/// bad parameters (issue #14) or a distribution on another grid.
#[test]
fn integrator_constructors_return_typed_errors_on_bad_parameters() {
    use crate::common;
    use vpm::integrator::IntegratorError;
    use vpm::prelude::*;
    let grid = Grid::new([16], [1.0]).unwrap();
    let other = Grid::new([8], [1.0]).unwrap();
    let dist = || BSplineDistribution::<1, BSpline3>::new(grid.clone());
    let bad = [
        SolverParams { tol: 0.0, ..SolverParams::default() },
        SolverParams { tol: f64::NAN, ..SolverParams::default() },
        SolverParams { max_iter: 0, ..SolverParams::default() },
        SolverParams { krylov_dim: 0, ..SolverParams::default() },
        SolverParams { stall_factor: 1.5, ..SolverParams::default() },
    ];
    for params in bad {
        let r = Integrator::new(common::h1(&grid, 0.2), dist(), Scheme::stormer_verlet(), params.clone());
        assert!(matches!(r, Err(IntegratorError::InvalidSolver(_))), "{params:?}");
        let mut ok = Integrator::new(
            common::h1(&grid, 0.2),
            dist(),
            Scheme::stormer_verlet(),
            SolverParams::default(),
        )
        .expect("valid");
        assert!(ok.set_solver(params.clone()).is_err(), "set_solver({params:?})");
    }
    let r = Integrator::new(
        common::h1(&grid, 0.2),
        BSplineDistribution::<1, BSpline3>::new(other),
        Scheme::stormer_verlet(),
        SolverParams::default(),
    );
    assert!(matches!(r, Err(IntegratorError::GridMismatch)));
}
