//! The predictor (each stage's starting guess extrapolated from the last steps) changes
//! where the iteration starts, not what it converges to: every scheme and solver gives the
//! same trajectory with and without it, in fewer iterations with it, and a state that does
//! not continue the last step (or a changed step size) starts afresh.
use crate::common;

use common::*;
use vpm::prelude::*;

fn with_predictor(kind: SolverKind, predictor: Predictor) -> SolverParams {
    SolverParams { kind, tol: 1e-13, max_iter: 400, predictor, ..SolverParams::default() }
}

/// Run `steps` steps and return the final state and the total iteration count.
fn run(scheme: &str, params: SolverParams, steps: usize) -> (ParticleState<2>, usize) {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let mut state = random_state(&grid, 256, 0.05, 5).with_deformation();
    let mut integ = integrator::<2, BSpline3>(&grid, 0.2, scheme, params);
    let mut iterations = 0;
    for _ in 0..steps {
        iterations += integ.step(&mut state, 0.01).unwrap().iterations;
    }
    (state, iterations)
}

/// The Euler-A fixed-point integrator with the quadratic predictor on a 16² grid, and a random
/// state for it (the set-up of the history tests).
fn euler_a_case() -> (
    Grid<2>,
    SolverParams,
    Integrator<2, CirculantLagrangian<2>, BSplineDistribution<2, BSpline3>>,
    ParticleState<2>,
) {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let params = with_predictor(SolverKind::FixedPoint, Predictor::Quadratic);
    let integ = integrator::<2, BSpline3>(&grid, 0.2, "symplectic-euler-a", params.clone());
    let state = random_state(&grid, 256, 0.05, 5);
    (grid, params, integ, state)
}

/// Equal bit for bit.
fn bit_identical(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn same_trajectory_in_fewer_iterations() {
    for scheme in SCHEMES {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            let (base, it_none) = run(scheme, with_predictor(kind, Predictor::None), 30);
            for predictor in [Predictor::Linear, Predictor::Quadratic] {
                let (s, it) = run(scheme, with_predictor(kind, predictor), 30);
                let scale = max_abs_diff(base.p(), &vec![0.0; base.p().len()]);
                let dq = max_abs_diff(s.q(), base.q());
                let dp = max_abs_diff(s.p(), base.p()) / scale;
                assert!(dq < 1e-12 && dp < 1e-11, "{scheme} {kind:?} {predictor:?}: dq {dq:e} dp {dp:e}");
                println!(
                    "{scheme:>20} {:>12} {:>10}: {it_none} -> {it} iterations",
                    kind.name(),
                    predictor.name()
                );
                assert!(it <= it_none, "{scheme} {kind:?} {predictor:?}: {it} iterations, {it_none} without");
                // P·J stays conserved to round-off: the guess never enters the update formulas.
                let pj0 = random_state(&Grid::new([16, 16], [1.0, 1.0]).unwrap(), 256, 0.05, 5).p().to_vec();
                let pj = s.p_dot_j().unwrap();
                let drift = max_abs_diff(&pj, &pj0) / scale;
                assert!(drift < 1e-13, "{scheme} {kind:?} {predictor:?}: P·J drift {drift:e}");
            }
        }
    }
    // The paper's scheme and solver gain strictly.
    let (_, it_none) = run("symplectic-euler-a", with_predictor(SolverKind::FixedPoint, Predictor::None), 30);
    let (_, it_quad) =
        run("symplectic-euler-a", with_predictor(SolverKind::FixedPoint, Predictor::Quadratic), 30);
    assert!(
        it_quad < it_none,
        "Euler A fixed point: {it_quad} iterations with the predictor, {it_none} without"
    );
}

#[test]
fn history_applies_only_to_the_continuing_state_and_step() {
    let (grid, params, mut integ, mut state) = euler_a_case();
    let cold = integ.step(&mut state, 0.01).unwrap();
    integ.step(&mut state, 0.01).unwrap();
    let warm = integ.step(&mut state, 0.01).unwrap();
    assert!(warm.iterations < cold.iterations, "warm start {warm:?}, cold {cold:?}");
    // The extrapolated guess is closer: the first residual drops (14× on this rough random
    // state at Δt = 0.01; ≈ 1.5e4× on the smooth Fig 8 flow, see benches/fig8_step.rs).
    assert!(warm.initial_residual < 0.2 * cold.initial_residual, "warm start {warm:?}, cold {cold:?}");
    assert_eq!(integ.guess_history().step, state.step());

    // A fresh integrator with the same history continues identically (a resumed run)...
    let mut resumed = integrator::<2, BSpline3>(&grid, 0.2, "symplectic-euler-a", params.clone());
    resumed.set_guess_history(integ.guess_history().clone());
    let mut copy = state.clone();
    let a = integ.step(&mut state, 0.01).unwrap();
    let b = resumed.step(&mut copy, 0.01).unwrap();
    assert_eq!(a.iterations, b.iterations);
    assert!(bit_identical(state.q(), copy.q()));
    assert!(bit_identical(state.p(), copy.p()));

    // ...while a state that does not continue it (another start) or another step size
    // starts from the stage's own guess, exactly as an integrator without history does.
    for (other, dt) in [(state.clone(), 0.005), (random_state(&grid, 256, 0.05, 6), 0.01)] {
        let mut fresh = integrator::<2, BSpline3>(&grid, 0.2, "symplectic-euler-a", params.clone());
        let (mut s1, mut s2) = (other.clone(), other);
        let i1 = integ.step(&mut s1, dt).unwrap();
        let i2 = fresh.step(&mut s2, dt).unwrap();
        assert_eq!(i1.iterations, i2.iterations, "dt {dt}");
        assert!(bit_identical(s1.p(), s2.p()), "dt {dt}");
    }
}

#[test]
fn a_solve_that_fails_from_the_predicted_guess_is_retried_from_the_stage_guess() {
    // Poison the history so that the predicted guess is NaN: the first solve fails, the
    // retry from the stage's own guess succeeds and gives exactly what an integrator
    // without history gives.
    let (grid, params, mut integ, mut state) = euler_a_case();
    for _ in 0..3 {
        integ.step(&mut state, 0.01).unwrap();
    }
    let mut poisoned = integ.guess_history().clone();
    assert_eq!(poisoned.stages[0].count, 2);
    poisoned.stages[0].newest.iter_mut().for_each(|d| *d = f64::NAN);
    integ.set_guess_history(poisoned);
    let mut fresh = integrator::<2, BSpline3>(&grid, 0.2, "symplectic-euler-a", params);
    let mut copy = state.clone();
    let retried = integ.step(&mut state, 0.01).expect("retried from the stage's own guess");
    let cold = fresh.step(&mut copy, 0.01).unwrap();
    // (The NaN guess fails in the first map, before a completed iteration: the count adds
    // the failed attempt's completed iterations, here none.)
    assert!(retried.iterations >= cold.iterations, "retried {retried:?}, cold {cold:?}");
    assert_eq!(retried.residual.to_bits(), cold.residual.to_bits());
    assert!(bit_identical(state.q(), copy.q()));
    assert!(bit_identical(state.p(), copy.p()));
    // The history recorded after the retry is clean again.
    assert!(integ.guess_history().stages[0].newest.iter().all(|d| d.is_finite()));
}
