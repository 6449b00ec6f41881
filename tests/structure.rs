//! Structure tests of every scheme × solver: P·J conservation, symplecticity,
//! reversibility, bounded energy, solver agreement and typed failures.
#![allow(clippy::needless_range_loop)]
use crate::common;

use common::*;
use vpm::prelude::*;
use vpm::SolveError;

fn pj_conserved<const D: usize, K: Basis1d>(cells: [usize; D], n: usize, steps: usize, dt: f64) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    for scheme in SCHEMES {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            let mut integ = integrator::<D, K>(
                &grid,
                0.1,
                scheme,
                SolverParams { kind, tol: 1e-10, ..Default::default() },
            );
            let mut state = random_state(&grid, n, 1.0 / n as f64, 7).with_deformation();
            let pj0 = state.p_dot_j().unwrap();
            let scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for _ in 0..steps {
                integ.step(&mut state, dt).unwrap_or_else(|e| panic!("{scheme} {kind:?}: {e}"));
            }
            let drift = max_abs_diff(&state.p_dot_j().unwrap(), &pj0) / scale;
            assert!(drift <= 1e-13, "{scheme} {kind:?} D={D}: P·J drift {drift:e}");
        }
    }
}

#[test]
fn p_dot_j_is_conserved_per_particle_1d() {
    pj_conserved::<1, BSpline3>([32], 64, 1000, 2e-3);
}

#[test]
fn p_dot_j_is_conserved_per_particle_2d() {
    pj_conserved::<2, BSpline3>([12, 12], 100, 1000, 1e-3);
}

/// One-step map z = (Q, P) ↦ z' of a scheme, by central finite differences: ‖MᵀΩM − Ω‖.
fn symplecticity_defect<const D: usize, K: Basis1d>(
    grid: &Grid<D>,
    state: &ParticleState<D>,
    scheme: &str,
    dt: f64,
) -> f64 {
    let mut integ = integrator::<D, K>(grid, 0.15, scheme, tight(SolverKind::Newton));
    vpm::symplectic::symplecticity_defect(&mut integ, state, dt, 1e-6).unwrap()
}

#[test]
fn one_step_maps_are_symplectic() {
    let grid1 = Grid::new([10], [1.0]).unwrap();
    let s1 = random_state(&grid1, 4, 0.05, 21);
    let grid2 = Grid::new([6, 6], [1.0, 1.0]).unwrap();
    let s2 = random_state(&grid2, 3, 0.02, 5);
    for scheme in SCHEMES {
        let d1 = symplecticity_defect::<1, BSpline3>(&grid1, &s1, scheme, 0.05);
        let d2 = symplecticity_defect::<2, BSpline3>(&grid2, &s2, scheme, 0.05);
        println!("{scheme:20} ‖MᵀΩM − Ω‖: 1D {d1:.2e}, 2D {d2:.2e}");
        assert!(d1 <= 1e-8 && d2 <= 1e-8, "{scheme}: symplecticity defect {d1:e} / {d2:e}");
    }
    // Control: the measurement detects a non-symplectic map. Scaling the momenta of the
    // step's output by 1.01 multiplies the symplectic form by 1.01.
    let mut integ = integrator::<1, BSpline3>(&grid1, 0.15, "stormer-verlet", tight(SolverKind::Newton));
    let n = s1.q().len();
    let z0: Vec<f64> = s1.q().iter().chain(s1.p()).copied().collect();
    let defect = vpm::symplectic::map_defect(&z0, 1e-6, |z| {
        let mut s = ParticleState::<1>::new(z[..n].to_vec(), z[n..].to_vec());
        integ.step(&mut s, 0.05)?;
        Ok::<_, vpm::StepError>(s.q().iter().copied().chain(s.p().iter().map(|p| 1.01 * p)).collect())
    })
    .unwrap();
    assert!(defect > 1e-3, "the symplecticity measurement cannot see a scaled map: {defect:e}");
}

#[test]
fn symmetric_schemes_are_time_reversible() {
    let grid1 = Grid::new([16], [1.0]).unwrap();
    let grid2 = Grid::new([8, 8], [1.0, 1.0]).unwrap();
    for scheme in ["stormer-verlet", "implicit-midpoint", "composition-4"] {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            let s0 = random_state(&grid1, 12, 0.02, 3);
            let mut integ = integrator::<1, BSpline3>(&grid1, 0.1, scheme, tight(kind));
            let mut s = s0.clone();
            for _ in 0..10 {
                integ.step(&mut s, 0.02).unwrap();
            }
            for _ in 0..10 {
                integ.step(&mut s, -0.02).unwrap();
            }
            let e1 = max_abs_diff(s.q(), s0.q()).max(max_abs_diff(s.p(), s0.p()));
            let s0 = random_state(&grid2, 10, 0.01, 4);
            let mut integ = integrator::<2, BSpline3>(&grid2, 0.1, scheme, tight(kind));
            let mut s = s0.clone();
            integ.step(&mut s, 0.02).unwrap();
            integ.step(&mut s, -0.02).unwrap();
            let e2 = max_abs_diff(s.q(), s0.q()).max(max_abs_diff(s.p(), s0.p()));
            println!("{scheme:20} {kind:?}: reversibility error 1D {e1:.2e} 2D {e2:.2e}");
            assert!(e1 <= 1e-12 && e2 <= 1e-12, "{scheme} {kind:?}: {e1:e} {e2:e}");
        }
    }
    // The non-symmetric schemes are not reversible: the test can fail.
    let s0 = random_state(&grid1, 12, 0.02, 3);
    let mut integ = integrator::<1, BSpline3>(&grid1, 0.1, "symplectic-euler-a", tight(SolverKind::Newton));
    let mut s = s0.clone();
    integ.step(&mut s, 0.02).unwrap();
    integ.step(&mut s, -0.02).unwrap();
    assert!(max_abs_diff(s.q(), s0.q()).max(max_abs_diff(s.p(), s0.p())) > 1e-9);
}

#[test]
fn energy_error_is_bounded_without_drift() {
    let grid = Grid::new([16], [1.0]).unwrap();
    for scheme in SCHEMES {
        let mut integ =
            integrator::<1, BSpline3>(&grid, 0.1, scheme, SolverParams { tol: 1e-13, ..Default::default() });
        // Positive momenta: overtaking only, no peakon–antipeakon collisions.
        let mut s = random_state(&grid, 16, 0.01, 9);
        s.p_mut().iter_mut().for_each(|p| *p = p.abs());
        let e0 = integ.energy(&s).unwrap();
        let steps = 10_000;
        let (mut first, mut second) = (0.0f64, 0.0f64);
        for k in 0..steps {
            integ.step(&mut s, 0.01).unwrap();
            let err = (integ.energy(&s).unwrap() - e0).abs() / e0;
            if k < steps / 2 {
                first = first.max(err);
            } else {
                second = second.max(err);
            }
        }
        println!("{scheme:20} max relative energy error: first half {first:.3e}, second half {second:.3e}");
        assert!(second <= 1.5 * first, "{scheme}: energy drifts ({first:e} then {second:e})");
        assert!(second < 1e-2, "{scheme}: energy error too large {second:e}");
    }
}

#[test]
fn newton_and_fixed_point_agree() {
    let grid = Grid::new([10, 10], [1.0, 1.0]).unwrap();
    for scheme in SCHEMES {
        let mut a = integrator::<2, BSpline3>(&grid, 0.1, scheme, tight(SolverKind::FixedPoint));
        let mut b = integrator::<2, BSpline3>(&grid, 0.1, scheme, tight(SolverKind::Newton));
        let mut sa = random_state(&grid, 40, 0.01, 1);
        let mut sb = sa.clone();
        for _ in 0..5 {
            a.step(&mut sa, 0.01).unwrap();
            b.step(&mut sb, 0.01).unwrap();
        }
        let d = max_abs_diff(sa.q(), sb.q()).max(max_abs_diff(sa.p(), sb.p()));
        assert!(d <= 1e-10, "{scheme}: Newton and fixed point differ by {d:e}");
    }
}

/// The paper's Fig 5 setting (α = 1, m₀ = sech²(x − 10) on [0, 40), 4 nodes per α,
/// 2 particles per node) evolved with Newton to t = 8, when the first peakon has formed.
fn peakon_state() -> (Grid<1>, ParticleState<1>) {
    let grid = Grid::new([160], [40.0]).unwrap();
    let h = grid.spacing()[0];
    let q: Vec<f64> = (0..320).map(|i| (i as f64 + 0.5) * h / 2.0).collect();
    let p: Vec<f64> = q.iter().map(|x| h / 2.0 / (x - 10.0f64).cosh().powi(2)).collect();
    let mut s = ParticleState::new(q, p);
    let mut integ = integrator::<1, BSpline3>(
        &grid,
        1.0,
        "symplectic-euler-a",
        SolverParams::with_kind(SolverKind::Newton),
    );
    for _ in 0..400 {
        integ.step(&mut s, 0.02).unwrap();
    }
    (grid, s)
}

fn one_step_converges(grid: &Grid<1>, s: &ParticleState<1>, kind: SolverKind, scheme: &str, dt: f64) -> bool {
    let mut integ = integrator::<1, BSpline3>(
        grid,
        1.0,
        scheme,
        SolverParams { kind, max_iter: 100, ..Default::default() },
    );
    let mut t = s.clone();
    match integ.step(&mut t, dt) {
        Ok(_) => true,
        Err(e) => {
            println!("  {kind:?} at Δt = {dt:.4}: {e}");
            false
        }
    }
}

#[test]
fn newton_converges_well_past_where_fixed_point_diverges() {
    let (grid, s) = peakon_state();
    // Asserted for the paper's scheme (Euler A, implicit in P only). For the schemes with a
    // stage implicit in Q, a 4× step moves particles several α and the Q-stage itself becomes
    // ill-posed; their ratios are printed (see the issue note), not asserted.
    for (scheme, assert_4x) in
        [("symplectic-euler-a", true), ("stormer-verlet", false), ("implicit-midpoint", false)]
    {
        let mut dt = 0.05;
        while one_step_converges(&grid, &s, SolverKind::FixedPoint, scheme, dt) {
            dt *= 1.25;
            assert!(dt < 100.0, "fixed point never failed");
        }
        let mut newton_dt = dt;
        while newton_dt < 64.0 * dt
            && one_step_converges(&grid, &s, SolverKind::Newton, scheme, newton_dt * 1.25)
        {
            newton_dt *= 1.25;
        }
        println!(
            "{scheme}: fixed point fails at Δt = {dt:.4}; Newton converges up to Δt = {newton_dt:.4} ({:.1}×)",
            newton_dt / dt
        );
        if assert_4x {
            let at = 4.0 * dt;
            assert!(
                one_step_converges(&grid, &s, SolverKind::Newton, scheme, at),
                "{scheme}: Newton failed at 4×"
            );
            assert!(
                one_step_converges(&grid, &s, SolverKind::Auto, scheme, at),
                "{scheme}: auto failed at 4×"
            );
        }
    }
}

#[test]
fn forced_non_convergence_returns_typed_error_and_keeps_state() {
    let grid = Grid::new([16], [1.0]).unwrap();
    for scheme in SCHEMES {
        for kind in SolverKind::ALL {
            let mut integ = integrator::<1, BSpline3>(
                &grid,
                0.1,
                scheme,
                SolverParams { kind, tol: 1e-15, max_iter: 1, ..Default::default() },
            );
            let mut s = random_state(&grid, 8, 0.05, 2).with_deformation();
            integ.step(&mut s, 0.01).ok();
            let before = s.clone();
            let err = integ.step(&mut s, 0.5).expect_err("one iteration cannot reach 1e-15");
            assert_eq!(s, before, "{scheme} {kind:?}: failed step changed the state");
            assert_eq!(err.step, before.step());
            assert!(
                matches!(err.source, SolveError::NotConverged { .. } | SolveError::Diverged { .. }),
                "{err}"
            );
            let msg = err.to_string();
            assert!(msg.contains("step") && msg.contains("residual"), "{msg}");
        }
    }
}

#[path = "../examples/theta_phi.rs"]
mod theta_phi;

/// A φ map defined outside the framework (`examples/theta_phi.rs`, θ = 0.3) gives a
/// symplectic scheme through the generic stage, conserves P·J, and its action is stationary.
#[test]
fn a_user_phi_map_is_symplectic() {
    let grid1 = Grid::new([10], [1.0]).unwrap();
    let s1 = random_state(&grid1, 4, 0.05, 21);
    let grid2 = Grid::new([6, 6], [1.0, 1.0]).unwrap();
    let s2 = random_state(&grid2, 3, 0.02, 5);
    let scheme = theta_phi::scheme(0.3);
    let mut i1 = Integrator::new(
        h1(&grid1, 0.15),
        BSplineDistribution::<1, BSpline3>::new(grid1.clone()),
        scheme.clone(),
        tight(SolverKind::Newton),
    )
    .expect("valid integrator");
    let mut i2 = Integrator::new(
        h1(&grid2, 0.15),
        BSplineDistribution::<2, BSpline3>::new(grid2.clone()),
        scheme,
        tight(SolverKind::Newton),
    )
    .expect("valid integrator");
    let d1 = vpm::symplectic::symplecticity_defect(&mut i1, &s1, 0.05, 1e-6).unwrap();
    let d2 = vpm::symplectic::symplecticity_defect(&mut i2, &s2, 0.05, 1e-6).unwrap();
    println!("sampled(0.3) ‖MᵀΩM − Ω‖: 1D {d1:.2e}, 2D {d2:.2e}");
    assert!(d1 <= 1e-8 && d2 <= 1e-8, "θ = 0.3: symplecticity defect {d1:e} / {d2:e}");
    let c = vpm::check_discrete_action(&mut i2, &s2, 0.05, 3).unwrap();
    assert!(c.passes(1e-7), "θ = 0.3: {c:?}");
    let mut s = s2.clone().with_deformation();
    let pj0 = s.p_dot_j().unwrap();
    for _ in 0..100 {
        i2.step(&mut s, 0.02).unwrap();
    }
    let scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let drift = max_abs_diff(&s.p_dot_j().unwrap(), &pj0) / scale;
    assert!(drift <= 1e-13, "θ = 0.3: P·J drift {drift:e}");
}
