//! Measured convergence orders of every scheme against a fine reference, on a smooth
//! problem (particles stay inside their cells, so the B-spline pieces never change) and on a
//! problem where particles cross cell faces (reported, not asserted).
use crate::common;

use common::*;
use vpm::prelude::*;

/// Particles at cell centres of every other cell, smooth small momenta.
fn smooth_problem(grid: &Grid<1>) -> ParticleState<1> {
    let n = grid.cells()[0];
    let h = grid.spacing()[0];
    let q: Vec<f64> = (0..n / 2).map(|i| (2 * i) as f64 * h + 0.5 * h).collect();
    let p: Vec<f64> = q.iter().map(|x| 0.01 * (2.0 * std::f64::consts::PI * x).sin() + 0.004).collect();
    ParticleState::new(q, p)
}

fn run(
    scheme: &str,
    kind: SolverKind,
    state: &ParticleState<1>,
    grid: &Grid<1>,
    t_end: f64,
    steps: usize,
) -> ParticleState<1> {
    let mut integ = integrator::<1, BSpline3>(grid, 0.2, scheme, tight(kind));
    let mut s = state.clone();
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        integ.step(&mut s, dt).unwrap_or_else(|e| panic!("{scheme}: {e}"));
    }
    s
}

fn error(a: &ParticleState<1>, b: &ParticleState<1>) -> f64 {
    max_abs_diff(a.q(), b.q()).max(max_abs_diff(a.p(), b.p()) * 10.0)
}

fn measured_order(
    scheme: &str,
    t_end: f64,
    steps: &[usize],
    grid: &Grid<1>,
    state: &ParticleState<1>,
) -> (f64, Vec<f64>) {
    let reference = run("composition-4", SolverKind::Newton, state, grid, t_end, 4 * steps.last().unwrap());
    let mut dts = Vec::new();
    let mut errs = Vec::new();
    for &n in steps {
        let s = run(scheme, SolverKind::FixedPoint, state, grid, t_end, n);
        dts.push(t_end / n as f64);
        errs.push(error(&s, &reference));
    }
    (slope(&dts, &errs), errs)
}

#[test]
fn orders_match_nominal_on_smooth_problem() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let state = smooth_problem(&grid);
    let t_end = 0.5;
    for (scheme, nominal, steps) in [
        ("symplectic-euler-a", 1.0, vec![8, 16, 32, 64]),
        ("symplectic-euler-b", 1.0, vec![8, 16, 32, 64]),
        ("stormer-verlet", 2.0, vec![4, 8, 16, 32]),
        ("implicit-midpoint", 2.0, vec![4, 8, 16, 32]),
        ("composition-4", 4.0, vec![2, 4, 8, 16]),
    ] {
        let (p, errs) = measured_order(scheme, t_end, &steps, &grid, &state);
        println!("{scheme:20} nominal {nominal} measured {p:.3} errors {errs:?}");
        assert!((p - nominal).abs() <= 0.15, "{scheme}: measured order {p:.3}, nominal {nominal}");
    }
    // The reference run keeps every particle inside its cell (the premise of "smooth").
    let fine = run("composition-4", SolverKind::Newton, &state, &grid, t_end, 64);
    let h = grid.spacing()[0];
    for (q0, q1) in state.q().iter().zip(fine.q()) {
        assert_eq!((q0 / h).floor(), (q1 / h).floor(), "a particle crossed a cell face");
    }
}

/// Orders when particles cross cell faces: the vector field is only as smooth as the basis
/// (cubic: C² weights, C¹ gradients), so high-order schemes lose order. Printed for the
/// record; only the first- and second-order schemes are asserted to keep their order.
#[test]
fn orders_when_particles_cross_cells() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let mut state = smooth_problem(&grid);
    for p in state.p_mut().iter_mut() {
        *p *= 8.0;
    }
    let t_end = 1.0;
    let fine = run("composition-4", SolverKind::Newton, &state, &grid, t_end, 256);
    let h = grid.spacing()[0];
    let crossings: f64 = state.q().iter().zip(fine.q()).map(|(a, b)| ((b - a) / h).abs()).sum();
    println!("total cell widths travelled by particles: {crossings:.1}");
    assert!(crossings > 4.0, "the test needs particles to cross cell faces");
    for (scheme, nominal, steps) in [
        ("symplectic-euler-a", 1.0, vec![16, 32, 64, 128]),
        ("stormer-verlet", 2.0, vec![16, 32, 64, 128]),
        ("implicit-midpoint", 2.0, vec![16, 32, 64, 128]),
        ("composition-4", 4.0, vec![8, 16, 32, 64]),
    ] {
        let (p, errs) = measured_order(scheme, t_end, &steps, &grid, &state);
        println!("crossing: {scheme:20} nominal {nominal} measured {p:.3} errors {errs:?}");
        if nominal <= 2.0 {
            assert!((p - nominal).abs() <= 0.3, "{scheme}: order {p:.3} with crossings");
        }
    }
}
