//! Zero-momentum particles are passive tracers: the integrator solves for the active particles
//! only (every built-in stage) and moves the tracers with the converged velocity. These tests
//! check that the active trajectory is bit for bit the one without tracers (so results do not
//! depend on which outputs ask for tracers), and that the tracers move as in a joint solve.
use crate::common;

use common::*;
use vpm::prelude::*;

/// A random 2D state of `n` particles whose odd particles carry zero momentum, with J tracked.
fn mixed_state(grid: &Grid<2>, n: usize) -> ParticleState<2> {
    let mut s = random_state(grid, n, 0.05 * 300.0 / n as f64, 11);
    for (beta, pb) in s.p_mut().chunks_exact_mut(2).enumerate() {
        if beta % 2 == 1 {
            pb.fill(0.0);
        }
    }
    s.with_deformation()
}

/// The active particles alone, in order.
fn active_part(s: &ParticleState<2>) -> ParticleState<2> {
    let keep = |v: &[f64], w: usize| -> Vec<f64> {
        v.chunks_exact(w).enumerate().filter(|(b, _)| b % 2 == 0).flat_map(|(_, c)| c.to_vec()).collect()
    };
    let a = ParticleState::new(keep(s.q(), 2), keep(s.p(), 2));
    match s.j() {
        Some(j) => a.with_deformation_values(keep(j, 4)).unwrap(),
        None => a,
    }
}

#[test]
fn tracers_do_not_change_the_active_trajectory() {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    for scheme in SCHEMES {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            // 5000 particles: more than one scatter chunk with the tracers (2500 without), so a
            // joint solve would sum the active particles in another order.
            let mut mixed = mixed_state(&grid, 5000);
            let mut alone = active_part(&mixed);
            // The joint solve of every particle (the generic stage has no tracer split).
            let mut joint = mixed.clone();
            let mut im = integrator::<2, BSpline3>(&grid, 0.2, scheme, tight(kind));
            let mut ia = integrator::<2, BSpline3>(&grid, 0.2, scheme, tight(kind));
            let mut ij = integrator::<2, BSpline3>(&grid, 0.2, scheme, tight(kind));
            ij.set_force_generic(true);
            for _ in 0..10 {
                im.step(&mut mixed, 0.01).unwrap();
                ia.step(&mut alone, 0.01).unwrap();
                ij.step(&mut joint, 0.01).unwrap();
            }
            let back = active_part(&mixed);
            assert_eq!(back.q(), alone.q(), "{scheme} {kind:?}: tracers changed the active positions");
            assert_eq!(back.p(), alone.p(), "{scheme} {kind:?}: tracers changed the active momenta");
            assert_eq!(back.j(), alone.j(), "{scheme} {kind:?}: tracers changed the active J");
            // Tracers keep exactly zero momentum and move as in the joint solve.
            for (beta, pb) in mixed.p().chunks_exact(2).enumerate() {
                if beta % 2 == 1 {
                    assert!(pb.iter().all(|&x| x == 0.0), "{scheme}: tracer {beta} gained momentum {pb:?}");
                }
            }
            let dq = max_abs_diff(mixed.q(), joint.q());
            let dj = max_abs_diff(mixed.j().unwrap(), joint.j().unwrap());
            println!("{scheme:20} {kind:?}: tracers vs joint solve |Δq| {dq:.1e}, |ΔJ| {dj:.1e}");
            assert!(dq < 1e-13 && dj < 1e-12, "{scheme} {kind:?}: dq {dq:e} dj {dj:e}");
        }
    }
}

#[test]
fn tracers_move_with_the_converged_velocity() {
    // Euler A: Q' = Q + Δt [u]^P(Q), J' = (I + Δt A(Q)) J with u = u(Q, P'), checked against an
    // independent interpolation of the velocity built from the active particles' new momenta.
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let dt = 0.02;
    let before = mixed_state(&grid, 300);
    let mut after = before.clone();
    let mut integ =
        integrator::<2, BSpline3>(&grid, 0.2, "symplectic-euler-a", tight(SolverKind::FixedPoint));
    integ.step(&mut after, dt).unwrap();
    let mut lag = h1(&grid, 0.2);
    let mut dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let (mut b, mut u) = (GridField::<2>::zeros(grid.nodes()), GridField::<2>::zeros(grid.nodes()));
    dist.locate(before.q());
    dist.spread(after.p(), &mut b);
    lag.velocity(&b, &mut u).unwrap();
    let n = before.len();
    let (mut v, mut a) = (vec![0.0; 2 * n], vec![0.0; 4 * n]);
    dist.gather(&u, Some(&mut v), Some(&mut a));
    let (j0, j1) = (before.j().unwrap(), after.j().unwrap());
    let mut worst: f64 = 0.0;
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(vmax > 1e-3, "the test needs a moving flow (max |v| = {vmax:e})");
    for beta in (1..n).step_by(2) {
        for c in 0..2 {
            let expect = before.q()[2 * beta + c] + dt * v[2 * beta + c];
            worst = worst.max((after.q()[2 * beta + c] - expect).abs());
            for k in 0..2 {
                let mut e = j0[4 * beta + 2 * c + k];
                for l in 0..2 {
                    e += dt * a[4 * beta + 2 * c + l] * j0[4 * beta + 2 * l + k];
                }
                worst = worst.max((j1[4 * beta + 2 * c + k] - e).abs());
            }
        }
    }
    assert!(worst < 1e-13, "tracer update differs from Q + Δt u(Q) by {worst:e}");
}
