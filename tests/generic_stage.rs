//! The generic discrete-action stage against the hand-derived fast stages, its derivative
//! against finite differences (through Newton), and the discrete-action check.
use crate::common;

use common::*;
use vpm::prelude::*;

/// Every scheme run through the generic stage agrees with the fast stages to 1e-13
/// relative over a few steps (both solved to the round-off floor).
fn generic_matches_fast<const D: usize>(cells: [usize; D], n: usize) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    for scheme in SCHEMES {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            let solver = tight(kind);
            let mut fast = integrator::<D, BSpline3>(&grid, 0.1, scheme, solver.clone());
            let mut gen = integrator::<D, BSpline3>(&grid, 0.1, scheme, solver);
            gen.set_force_generic(true);
            let s0 = random_state(&grid, n, 0.5 / n as f64, 11).with_deformation();
            let (mut a, mut b) = (s0.clone(), s0.clone());
            for _ in 0..5 {
                fast.step(&mut a, 2e-2).unwrap();
                gen.step(&mut b, 2e-2).unwrap_or_else(|e| panic!("{scheme} {kind:?}: {e}"));
            }
            let scale_p = a.p().iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let dq = max_abs_diff(a.q(), b.q());
            let dp = max_abs_diff(a.p(), b.p()) / scale_p;
            let dj = max_abs_diff(a.j().unwrap(), b.j().unwrap());
            println!("{scheme:20} {kind:?}: |Δq| {dq:.1e}, |Δp|/|p| {dp:.1e}, |ΔJ| {dj:.1e}");
            assert!(
                dq <= 1e-13 && dp <= 1e-13 && dj <= 1e-12,
                "{scheme} {kind:?} D={D}: {dq:e} {dp:e} {dj:e}"
            );
        }
    }
}

#[test]
fn generic_stage_matches_fast_stages_1d() {
    generic_matches_fast::<1>([16], 12);
}

#[test]
fn generic_stage_matches_fast_stages_2d() {
    generic_matches_fast::<2>([8, 8], 10);
}

/// The action check passes along EPDiff trajectories of every scheme.
#[test]
fn discrete_action_is_stationary_for_epdiff() {
    let grid = Grid::new([8, 8], [1.0, 1.0]).unwrap();
    for scheme in SCHEMES {
        let mut integ = integrator::<2, BSpline3>(&grid, 0.1, scheme, tight(SolverKind::Newton));
        let s0 = random_state(&grid, 10, 0.05, 3);
        let c = vpm::check_discrete_action(&mut integ, &s0, 2e-2, 3).unwrap();
        println!("{scheme:20} {c:?}");
        assert!(c.passes(1e-7), "{scheme}: {c:?}");
    }
}
