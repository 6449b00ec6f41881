//! The framework in three dimensions (issue #23): measured orders of every scheme, the
//! symplecticity defect, reversibility of the symmetric schemes, P·J per particle and the
//! Kelvin circulation at round-off, the generic stage against the fast stages, the tracer
//! split bit for bit, and one thread against two bit for bit, each with every basis degree
//! where it is cheap.
#![allow(clippy::needless_range_loop)]
use crate::common;

use common::*;
use vpm::diagnostics::{circle_points_normal, nearest_particles, MaterialLoop};
use vpm::prelude::*;

fn grid(cells: usize) -> Grid<3> {
    Grid::new([cells; 3], [1.0; 3]).unwrap()
}

fn run<K: Basis1d>(
    scheme: &str,
    kind: SolverKind,
    s0: &ParticleState<3>,
    g: &Grid<3>,
    t: f64,
    n: usize,
) -> ParticleState<3> {
    let mut integ = integrator::<3, K>(g, 0.2, scheme, tight(kind));
    let mut s = s0.clone();
    for _ in 0..n {
        integ.step(&mut s, t / n as f64).unwrap_or_else(|e| panic!("{scheme}: {e}"));
    }
    s
}

#[test]
fn orders_match_nominal_in_3d() {
    // 8³ grid, 4³ lattice particles with smooth momenta that stay inside their cells.
    let g = grid(8);
    let s0 = smooth_state(&g, 4, 0.02);
    let t_end = 0.5;
    let reference = run::<BSpline3>("composition-4", SolverKind::Newton, &s0, &g, t_end, 64);
    let h = g.spacing()[0];
    for (q0, q1) in s0.q().iter().zip(reference.q()) {
        assert_eq!((q0 / h).floor(), (q1 / h).floor(), "a particle crossed a cell face");
    }
    let scale_p = s0.p().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (scheme, nominal, steps) in [
        ("symplectic-euler-a", 1.0, [4, 8, 16]),
        ("symplectic-euler-b", 1.0, [4, 8, 16]),
        ("stormer-verlet", 2.0, [2, 4, 8]),
        ("implicit-midpoint", 2.0, [2, 4, 8]),
        ("composition-4", 4.0, [1, 2, 4]),
    ] {
        let (mut dts, mut errs) = (Vec::new(), Vec::new());
        for n in steps {
            let s = run::<BSpline3>(scheme, SolverKind::FixedPoint, &s0, &g, t_end, n);
            dts.push(t_end / n as f64);
            errs.push(
                max_abs_diff(s.q(), reference.q()).max(max_abs_diff(s.p(), reference.p()) / scale_p * h),
            );
        }
        let p = slope(&dts, &errs);
        println!("3D {scheme:20} nominal {nominal} measured {p:.3} errors {errs:?}");
        assert!((p - nominal).abs() <= 0.15, "{scheme}: measured order {p:.3} in 3D, nominal {nominal}");
    }
}

#[test]
fn one_step_maps_are_symplectic_in_3d() {
    let g = grid(5);
    let s = random_state(&g, 3, 0.004, 5);
    for scheme in SCHEMES {
        let mut integ = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::Newton));
        let d = vpm::symplectic::symplecticity_defect(&mut integ, &s, 0.05, 1e-6).unwrap();
        println!("3D {scheme:20} ‖MᵀΩM − Ω‖ {d:.2e}");
        assert!(d <= 1e-8, "{scheme}: symplecticity defect {d:e} in 3D");
    }
}

#[test]
fn symmetric_schemes_are_time_reversible_in_3d() {
    let g = grid(6);
    let s0 = random_state(&g, 20, 0.002, 4);
    for scheme in ["stormer-verlet", "implicit-midpoint", "composition-4", "symplectic-euler-a"] {
        let mut integ = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
        let mut s = s0.clone();
        for dt in [0.02, 0.02, -0.02, -0.02] {
            integ.step(&mut s, dt).unwrap();
        }
        let e = max_abs_diff(s.q(), s0.q()).max(max_abs_diff(s.p(), s0.p()));
        println!("3D {scheme:20} reversibility error {e:.2e}");
        if scheme == "symplectic-euler-a" {
            // Not symmetric: the test can fail.
            assert!(e > 1e-9, "Euler A looks reversible ({e:e}): the check cannot fail");
        } else {
            assert!(e <= 1e-13, "{scheme}: reversibility error {e:e} in 3D");
        }
    }
}

#[test]
fn p_dot_j_and_circulation_are_conserved_over_1000_steps_in_3d() {
    // A lattice of 6³ particles on a 6³ grid, a material loop through 24 of them on a tilted
    // circle, every scheme (fixed point).
    let g = grid(6);
    let s0 = smooth_state(&g, 6, 0.5).with_deformation();
    let pts = circle_points_normal([0.5; 3], 0.3, [0.3, -0.5, 0.8], 24).unwrap();
    let members = nearest_particles(&s0, &pts, [1.0; 3]);
    assert!(members.len() >= 12, "loop of {} particles", members.len());
    let lp = MaterialLoop::periodic(&s0, members, [1.0; 3]).unwrap();
    for scheme in SCHEMES {
        let mut integ = integrator::<3, BSpline3>(
            &g,
            0.2,
            scheme,
            SolverParams { tol: 1e-13, ..SolverParams::default() },
        );
        let mut s = s0.clone();
        let pj0 = s.p_dot_j().unwrap();
        let c0 = lp.circulation(&s).unwrap();
        let scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for _ in 0..1000 {
            integ.step(&mut s, 2e-3).unwrap();
        }
        let drift = max_abs_diff(&s.p_dot_j().unwrap(), &pj0) / scale;
        let moved = max_abs_diff(s.j().unwrap(), s0.j().unwrap());
        let dc = (lp.circulation(&s).unwrap() - c0).abs() / c0.abs();
        println!(
            "3D {scheme:20} P·J drift {drift:.2e} (J moved {moved:.2e}), circulation {c0:.4e} drift {dc:.2e}"
        );
        assert!(moved > 1e-3, "{scheme}: J hardly moved ({moved:e}), the test proves nothing");
        assert!(drift <= 1e-13, "{scheme}: P·J drift {drift:e} in 3D");
        assert!(dc <= 1e-12, "{scheme}: circulation drift {dc:e} in 3D");
    }
}

#[test]
fn generic_stage_matches_fast_stages_in_3d() {
    let g = grid(6);
    let s0 = random_state(&g, 12, 0.002, 11).with_deformation();
    for scheme in SCHEMES {
        let mut fast = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
        let mut gen = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
        gen.set_force_generic(true);
        let (mut a, mut b) = (s0.clone(), s0.clone());
        for _ in 0..3 {
            fast.step(&mut a, 2e-2).unwrap();
            gen.step(&mut b, 2e-2).unwrap();
        }
        let scale_p = a.p().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let dq = max_abs_diff(a.q(), b.q());
        let dp = max_abs_diff(a.p(), b.p()) / scale_p;
        let dj = max_abs_diff(a.j().unwrap(), b.j().unwrap());
        println!("3D {scheme:20}: generic vs fast |Δq| {dq:.1e}, |Δp|/|p| {dp:.1e}, |ΔJ| {dj:.1e}");
        assert!(dq <= 1e-13 && dp <= 1e-13 && dj <= 1e-12, "{scheme}: {dq:e} {dp:e} {dj:e}");
    }
}

/// Every basis degree: one Euler-A step of the fixed-width 3D kernels against the generic
/// stage, whose passes visit the stencil node by node.
fn kernels_match_generic<K: Basis1d>() {
    let g = grid(8);
    let s0 = random_state(&g, 40, 0.002, 3).with_deformation();
    let mut fast = integrator::<3, K>(&g, 0.2, "stormer-verlet", tight(SolverKind::FixedPoint));
    let mut gen = integrator::<3, K>(&g, 0.2, "stormer-verlet", tight(SolverKind::FixedPoint));
    gen.set_force_generic(true);
    let (mut a, mut b) = (s0.clone(), s0);
    fast.step(&mut a, 2e-2).unwrap();
    gen.step(&mut b, 2e-2).unwrap();
    let d = max_abs_diff(a.q(), b.q()).max(max_abs_diff(a.j().unwrap(), b.j().unwrap()));
    assert!(d <= 1e-13, "degree {}: {d:e}", K::DEGREE);
}

#[test]
fn every_basis_degree_agrees_with_the_generic_stage_in_3d() {
    kernels_match_generic::<BSpline1>();
    kernels_match_generic::<BSpline2>();
    kernels_match_generic::<BSpline3>();
    kernels_match_generic::<BSpline4>();
}

/// `n` random particles of which every odd one carries no momentum, J tracked.
fn mixed(g: &Grid<3>, n: usize) -> ParticleState<3> {
    let mut s = random_state(g, n, 0.01 * 300.0 / n as f64, 17);
    for (beta, pb) in s.p_mut().chunks_exact_mut(3).enumerate() {
        if beta % 2 == 1 {
            pb.fill(0.0);
        }
    }
    s.with_deformation()
}

fn even(v: &[f64], w: usize) -> Vec<f64> {
    v.chunks_exact(w).enumerate().filter(|(b, _)| b % 2 == 0).flat_map(|(_, c)| c.to_vec()).collect()
}

#[test]
fn tracers_do_not_change_the_active_trajectory_in_3d() {
    let g = grid(10);
    for scheme in SCHEMES {
        // 6000 particles: more than one scatter chunk either way.
        let mut with = mixed(&g, 6000);
        let mut alone = ParticleState::new(even(with.q(), 3), even(with.p(), 3))
            .with_deformation_values(even(with.j().unwrap(), 9))
            .unwrap();
        let mut iw = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
        let mut ia = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
        for _ in 0..4 {
            iw.step(&mut with, 0.01).unwrap();
            ia.step(&mut alone, 0.01).unwrap();
        }
        assert_eq!(even(with.q(), 3), alone.q(), "{scheme}: tracers changed the active positions");
        assert_eq!(even(with.p(), 3), alone.p(), "{scheme}: tracers changed the active momenta");
        assert_eq!(even(with.j().unwrap(), 9), alone.j().unwrap(), "{scheme}: tracers changed the active J");
    }
}

#[test]
fn one_and_two_threads_give_the_same_bits_in_3d() {
    let g = grid(12);
    let s0 = mixed(&g, 20_000);
    let on = |threads: usize, scheme: &str| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut integ = integrator::<3, BSpline3>(&g, 0.2, scheme, tight(SolverKind::FixedPoint));
            let mut s = s0.clone();
            for _ in 0..3 {
                integ.step(&mut s, 0.01).unwrap();
            }
            s
        })
    };
    for scheme in ["symplectic-euler-a", "stormer-verlet"] {
        let (a, b) = (on(1, scheme), on(2, scheme));
        assert_eq!(a.q(), b.q(), "{scheme}: positions depend on the thread count");
        assert_eq!(a.p(), b.p(), "{scheme}: momenta depend on the thread count");
        assert_eq!(a.j(), b.j(), "{scheme}: J depends on the thread count");
        assert!(max_abs_diff(a.q(), s0.q()) > 1e-6, "{scheme}: nothing moved");
    }
}
