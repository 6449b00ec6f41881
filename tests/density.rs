//! Lagrangians from densities (`vpm::density`): EPDiff-H¹ as a density against the
//! circulant H¹ Lagrangian, and the new quartic model (Newton–Krylov inverse Legendre map,
//! the discrete-action check, energy and P·J), with the typed failures.
use crate::common;

use common::*;
use vpm::density::models::{H1PotentialDensity, QuarticH1Density};
use vpm::density::{
    Density, DensityError, DensityLagrangian, DensityParams, LegendreMap, Parts, Point, Preconditioner, Real,
};
use vpm::prelude::*;
use vpm::{check_discrete_action, FluidLagrangian, LagrangianError};

fn quartic<const D: usize>(grid: &Grid<D>, beta: f64) -> DensityLagrangian<D, QuarticH1Density> {
    DensityLagrangian::new(grid, QuarticH1Density { alpha: 0.1, beta, g: 1.0 }, DensityParams::default())
        .unwrap()
}

fn field<const D: usize>(n: usize, amp: f64, seed: u64) -> GridField<D> {
    let mut rng = Rng(seed);
    GridField::from_vec(n, (0..D * n).map(|_| amp * (2.0 * rng.next() - 1.0)).collect())
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    max_abs_diff(a, b) / b.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(x.abs()))
}

/// ℓ = ½(|u|² + α²|∇u|²) on Gauss points is M + α²K: the framework finds the circulant,
/// and momentum, velocity and five steps of every scheme agree with the hand-built H¹.
fn h1_density_matches<const D: usize>(cells: [usize; D], n: usize) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let dens = H1PotentialDensity { alpha: 0.1, g: 0.0 };
    let params = DensityParams { legendre: LegendreMap::Circulant, ..Default::default() };
    let mut lag = DensityLagrangian::new(&grid, dens, params).unwrap();
    let mut hand = h1(&grid, 0.1);
    let u = field::<D>(grid.nodes(), 1.0, 5);
    let (mut b1, mut b2) = (GridField::zeros(grid.nodes()), GridField::zeros(grid.nodes()));
    FluidLagrangian::momentum(&lag, &u, &[], &mut b1);
    GridLagrangian::momentum(&hand, &u, &mut b2);
    assert!(rel(b1.as_slice(), b2.as_slice()) <= 1e-14);
    // The AD momentum itself (Newton–Krylov path) is the same matrix.
    let nk = DensityParams { legendre: LegendreMap::NewtonKrylov, ..Default::default() };
    let mut ad = DensityLagrangian::new(&grid, dens, nk).unwrap();
    FluidLagrangian::momentum(&ad, &u, &[], &mut b1);
    let r = rel(b1.as_slice(), b2.as_slice());
    println!("D={D}: AD momentum vs hand-built H u: {r:.1e}");
    assert!(r <= 1e-13);
    let (mut v1, mut v2, mut v3) =
        (GridField::zeros(grid.nodes()), GridField::zeros(grid.nodes()), GridField::zeros(grid.nodes()));
    lag.velocity(&b2, &[], &mut v1).unwrap();
    GridLagrangian::velocity(&mut hand, &b2, &mut v2).unwrap();
    ad.velocity(&b2, &[], &mut v3).unwrap();
    let info = ad.last_solve();
    println!(
        "D={D}: Newton–Krylov on a quadratic density: {} Newton, {} matvecs, residuals {:?}",
        info.newton, info.matvecs, info.residuals
    );
    assert!(rel(v1.as_slice(), v2.as_slice()) <= 1e-14);
    assert!(rel(v3.as_slice(), v2.as_slice()) <= 1e-12);
    for scheme in SCHEMES {
        let solver = tight(SolverKind::Newton);
        let dist = || BSplineDistribution::<D, BSpline3>::new(grid.clone());
        let mut a = Integrator::new(h1(&grid, 0.1), dist(), Scheme::by_name(scheme).unwrap(), solver.clone())
            .unwrap();
        let lag = DensityLagrangian::new(&grid, dens, params).unwrap();
        let mut b = Integrator::new(lag, dist(), Scheme::by_name(scheme).unwrap(), solver).unwrap();
        let s0 = random_state(&grid, n, 0.5 / n as f64, 11).with_deformation();
        let (mut sa, mut sb) = (s0.clone(), s0);
        for _ in 0..5 {
            a.step(&mut sa, 2e-2).unwrap();
            b.step(&mut sb, 2e-2).unwrap();
        }
        let (dq, dp) = (max_abs_diff(sa.q(), sb.q()), rel(sb.p(), sa.p()));
        println!("D={D} {scheme:20}: |Δq| {dq:.1e} |Δp|/|p| {dp:.1e}");
        assert!(dq <= 1e-14 && dp <= 1e-13, "{scheme}: {dq:e} {dp:e}");
    }
}

#[test]
fn h1_density_is_the_circulant_h1_1d() {
    h1_density_matches::<1>([16], 12);
}

#[test]
fn h1_density_is_the_circulant_h1_2d() {
    h1_density_matches::<2>([8, 8], 10);
}

/// The quartic model's inverse Legendre map: Newton–Krylov converges quadratically, and
/// its derivative matches finite differences of the map.
#[test]
fn quartic_newton_krylov_converges() {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let mut lag = quartic(&grid, 4.0);
    assert!(lag.circulant_operator().is_none(), "a quartic density is not circulant");
    let n = grid.nodes();
    let rho = vec![1.0; n];
    let u_true = field::<2>(n, 0.5, 3);
    let mut b = GridField::zeros(n);
    lag.momentum(&u_true, &rho, &mut b);
    let mut u = GridField::zeros(n);
    lag.velocity(&b, &rho, &mut u).unwrap();
    let info = lag.last_solve().clone();
    println!(
        "quartic 16², |u| ≤ 0.5: {} Newton, {} matvecs, residuals {:?}",
        info.newton, info.matvecs, info.residuals
    );
    assert!(rel(u.as_slice(), u_true.as_slice()) <= 1e-12);
    assert!(info.newton <= 8, "{info:?}");
    // Quadratic convergence: each residual below 1e-1 is at most ~ its predecessor squared × 10.
    for w in info.residuals.windows(2).filter(|w| w[0] < 1e-1) {
        assert!(w[1] <= 10.0 * w[0] * w[0] + 1e-15, "{:?}", info.residuals);
    }
    // δu = H⁻¹ δb against central differences of the map.
    let db = field::<2>(n, 1e-6, 9);
    let mut du = GridField::zeros(n);
    lag.velocity_derivative(&u, &rho, &db, &[], &mut du).unwrap();
    let shifted = |s: f64, lag: &mut DensityLagrangian<2, QuarticH1Density>| {
        let bb = GridField::<2>::from_vec(
            n,
            b.as_slice().iter().zip(db.as_slice()).map(|(x, d)| x + s * d).collect(),
        );
        let mut v = u.clone();
        lag.velocity(&bb, &rho, &mut v).unwrap();
        v
    };
    let (up, um) = (shifted(1.0, &mut lag), shifted(-1.0, &mut lag));
    let fd: Vec<f64> = up.as_slice().iter().zip(um.as_slice()).map(|(a, c)| 0.5 * (a - c)).collect();
    let r = rel(du.as_slice(), &fd);
    println!("velocity_derivative vs central differences: {r:.1e}");
    assert!(r <= 1e-6);
}

fn massive_state<const D: usize>(grid: &Grid<D>, n: usize, amp: f64) -> ParticleState<D> {
    let s = random_state(grid, n, amp, 17).with_deformation();
    let vol = grid.length().iter().product::<f64>() / n as f64;
    s.with_masses(vec![vol; n]).unwrap()
}

/// The discrete action is stationary for the quartic model with every scheme (the check
/// sees only the density's value), 1D and 2D.
#[test]
fn quartic_action_is_stationary() {
    fn run<const D: usize>(cells: [usize; D], n: usize) {
        let grid = Grid::new(cells, [1.0; D]).unwrap();
        let state = massive_state(&grid, n, 0.3 / n as f64 * 8.0);
        for scheme in SCHEMES {
            let dist = BSplineDistribution::<D, BSpline3>::new(grid.clone());
            let solver =
                SolverParams { kind: SolverKind::Newton, tol: 1e-14, max_iter: 200, ..Default::default() };
            let mut integ =
                Integrator::new(quartic(&grid, 4.0), dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
            let c = check_discrete_action(&mut integ, &state, 5e-3, 3)
                .unwrap_or_else(|e| panic!("{scheme}: {e}"));
            println!("quartic D={D} {scheme:20} {c:?}");
            assert!(c.passes(1e-7), "{scheme}: {c:?}");
        }
    }
    run::<1>([16], 24);
    run::<2>([8, 8], 40);
}

/// Without potential energy (no force) the quartic model keeps P·J per particle to
/// round-off with every scheme (Corollary 6.2 needs only the Euler–Poincaré structure).
#[test]
fn quartic_keeps_p_dot_j() {
    let grid = Grid::new([8, 8], [1.0, 1.0]).unwrap();
    let dens = QuarticH1Density { alpha: 0.1, beta: 20.0, g: 0.0 };
    for scheme in SCHEMES {
        let lag = DensityLagrangian::new(&grid, dens, DensityParams::default()).unwrap();
        assert!(!lag.uses_density());
        let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
        let mut integ =
            Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), tight(SolverKind::Newton)).unwrap();
        let mut s = random_state(&grid, 20, 0.02, 5).with_deformation();
        let pj0 = s.p_dot_j().unwrap();
        for _ in 0..20 {
            integ.step(&mut s, 1e-2).unwrap();
        }
        let pj = s.p_dot_j().unwrap();
        let dpj = max_abs_diff(&pj, &pj0) / pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        println!("quartic {scheme:20}: P·J drift {dpj:.1e}");
        assert!(dpj <= 1e-13, "{scheme}: {dpj:e}");
    }
}

/// A density that is NaN where ρ > 1.5 (ln of a negative number).
struct Bad;
impl Density<1> for Bad {
    fn parts(&self) -> Parts {
        Parts::NODE
    }
    fn node<T: Real>(&self, p: &Point<T, 1>) -> T {
        (p.u[0] * p.u[0]).scale(0.5) + (T::cst(1.5) - p.rho).ln()
    }
}

#[test]
fn typed_failures() {
    let grid = Grid::new([8], [1.0]).unwrap();
    let circ = DensityParams { legendre: LegendreMap::Circulant, ..Default::default() };
    let e =
        DensityLagrangian::new(&grid, QuarticH1Density { alpha: 0.1, beta: 1.0, g: 1.0 }, circ).unwrap_err();
    assert!(matches!(e, DensityError::NotCirculant { .. }), "{e}");
    let small = Grid::new([2], [1.0]).unwrap();
    assert!(matches!(
        DensityLagrangian::new(&small, Bad, DensityParams::default()),
        Err(DensityError::GridTooSmall { axis: 0, cells: 2 })
    ));
    let lag = DensityLagrangian::new(&grid, Bad, DensityParams::default()).unwrap();
    let mut rho = vec![1.0; 8];
    rho[5] = 2.0;
    let u = GridField::<1>::zeros(8);
    assert!(matches!(lag.try_value(&u, &rho), Err(LagrangianError::NonFiniteAt { node: 5, .. })));
    // A Newton iteration budget too small for the quartic map: NotConverged with the residual.
    let mut p = DensityParams::default();
    p.newton.max_newton = 1;
    let g16 = Grid::new([16], [1.0]).unwrap();
    let mut lag =
        DensityLagrangian::new(&g16, QuarticH1Density { alpha: 0.1, beta: 50.0, g: 1.0 }, p).unwrap();
    let b = field::<1>(16, 0.05, 2);
    let mut v = GridField::zeros(16);
    let e = lag.velocity(&b, &[1.0; 16], &mut v).unwrap_err();
    println!("{e}");
    assert!(matches!(e, LagrangianError::NotConvergedAt { iterations: 1, residual, .. } if residual > 1e-13));
}

/// The grid passes are parallel with a fixed reduction order: the quartic model's operators
/// and ten Störmer–Verlet steps (shallow water's lumped path too) give the same bits on one
/// thread and on two.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    // More nodes than one rayon task (256) holds, so that two threads split every pass.
    let grid = Grid::new([40, 36], [1.0, 1.0]).unwrap();
    let n = grid.nodes();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut lag = quartic(&grid, 4.0);
            let u = field::<2>(n, 0.5, 3);
            let du = field::<2>(n, 0.5, 4);
            let rho: Vec<f64> = field::<1>(n, 0.3, 5).as_slice().iter().map(|r| 1.0 + r).collect();
            let mut out = vec![lag.value(&u, &rho)];
            let (mut b, mut v, mut dv) = (GridField::zeros(n), GridField::zeros(n), GridField::zeros(n));
            lag.momentum(&u, &rho, &mut b);
            lag.velocity(&b, &rho, &mut v).unwrap();
            lag.velocity_derivative(&v, &rho, &du, &rho, &mut dv).unwrap();
            let mut f = vec![0.0; n];
            lag.density_derivative_derivative(&u, &rho, &du, &rho, &mut f);
            out.extend(b.as_slice().iter().chain(v.as_slice()).chain(dv.as_slice()).chain(&f));
            let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
            let mut integ = Integrator::new(
                quartic(&grid, 4.0),
                dist,
                Scheme::stormer_verlet(),
                tight(SolverKind::Newton),
            )
            .unwrap();
            let mut s = massive_state(&grid, 1500, 0.01);
            for _ in 0..10 {
                integ.step(&mut s, 5e-3).unwrap();
            }
            out.extend(s.q().iter().chain(s.p()));
            let swe = vpm::density::models::ShallowWaterDensity { g: 2.0 };
            let mut lag = DensityLagrangian::new(&grid, swe, DensityParams::default()).unwrap();
            assert!(lag.is_lumped());
            lag.velocity(&b, &rho, &mut v).unwrap();
            lag.velocity_derivative(&v, &rho, &du, &rho, &mut dv).unwrap();
            out.extend(v.as_slice().iter().chain(dv.as_slice()));
            out
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.len(), two.len());
    let differ = one.iter().zip(&two).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
    assert_eq!(differ, 0, "{differ} of {} values differ between 1 and 2 threads", one.len());
}

/// The lumped and preconditioned paths are chosen: shallow water is solved node by node
/// (one Newton step, exact for a quadratic density), the quartic model is preconditioned by
/// its circulant Hessian at rest, which needs fewer Hessian–vector products than Jacobi.
#[test]
fn fast_paths_are_taken() {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let n = grid.nodes();
    let swe = vpm::density::models::ShallowWaterDensity { g: 2.0 };
    let mut lag = DensityLagrangian::new(&grid, swe, DensityParams::default()).unwrap();
    assert!(lag.is_lumped() && lag.circulant_operator().is_none());
    let rho: Vec<f64> = field::<1>(n, 0.3, 5).as_slice().iter().map(|r| 1.0 + r).collect();
    let u_true = field::<2>(n, 0.5, 3);
    let mut b = GridField::zeros(n);
    lag.momentum(&u_true, &rho, &mut b);
    let mut u = GridField::zeros(n);
    lag.velocity(&b, &rho, &mut u).unwrap();
    assert_eq!(lag.last_solve().newton, 1, "{:?}", lag.last_solve());
    assert!(rel(u.as_slice(), u_true.as_slice()) <= 1e-15);
    let mut matvecs = |pre: Preconditioner| {
        let mut p = DensityParams::default();
        p.newton.preconditioner = pre;
        let mut lag =
            DensityLagrangian::new(&grid, QuarticH1Density { alpha: 0.1, beta: 4.0, g: 1.0 }, p).unwrap();
        assert_eq!(lag.rest_preconditioner().is_some(), pre == Preconditioner::RestCirculant);
        lag.momentum(&u_true, &rho, &mut b);
        let mut u = GridField::zeros(n);
        lag.velocity(&b, &rho, &mut u).unwrap();
        assert!(rel(u.as_slice(), u_true.as_slice()) <= 1e-12);
        lag.last_solve().matvecs
    };
    let (rest, jacobi) = (matvecs(Preconditioner::RestCirculant), matvecs(Preconditioner::Jacobi));
    println!("quartic 16², |u| ≤ 0.5: {rest} Hessian–vector products (circulant at rest), {jacobi} (Jacobi)");
    assert!(2 * rest < jacobi, "{rest} vs {jacobi}");
}

/// The README's density model is `examples/density_gas.rs` verbatim (less its `//!` header).
#[test]
fn readme_quotes_the_density_example() {
    let root = env!("CARGO_MANIFEST_DIR");
    let read = |f: &str| std::fs::read_to_string(format!("{root}/{f}")).unwrap();
    let example: String = read("examples/density_gas.rs")
        .lines()
        .filter(|l| !l.starts_with("//!"))
        .map(|l| format!("{l}\n"))
        .collect();
    let readme = read("README.md");
    assert!(
        readme.contains(&format!("```rust\n{example}```\n")),
        "README.md no longer quotes examples/density_gas.rs"
    );
    let code = example.lines().filter(|l| !(l.trim().is_empty() || l.trim_start().starts_with("//"))).count();
    assert!(code <= 30, "{code} lines");
}
