//! Shallow water and EPDiff-H¹ with potential energy written as densities
//! (`vpm::density::models`) against the hand-written `ShallowWater` and `H1Potential`
//! (no smoothing): every Lagrangian method, every scheme in 1D, 2D and 3D, and the
//! discrete-action check. The cost per step: `cargo run --release -p swe --example
//! density_cost`.

use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::density::models::{H1PotentialDensity, ShallowWaterDensity};
use vpm::density::{DensityLagrangian, DensityParams};
use vpm::prelude::*;
use vpm::{check_discrete_action, FluidLagrangian};

const SCHEMES: [&str; 5] =
    ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"];

fn solver() -> SolverParams {
    SolverParams { kind: SolverKind::Newton, tol: 1e-14, max_iter: 200, ..Default::default() }
}

fn wavy<const D: usize>(grid: &Grid<D>) -> ParticleState<D> {
    let len = grid.length();
    let tau = 2.0 * std::f64::consts::PI;
    lattice_state(
        grid,
        2,
        |x| 1.0 + 0.2 * (tau * x[0] / len[0]).sin(),
        |x, m| std::array::from_fn(|a| m * 0.1 * (tau * x[D - 1 - a] / len[a] + a as f64).cos()),
    )
    .unwrap()
    .with_deformation()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Pseudo-random values in `[lo, lo + amp)`.
fn values(len: usize, lo: f64, amp: f64, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + amp * ((s >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

/// The largest relative difference over value, momentum, velocity, its derivative, ∂L/∂ρ
/// and its derivative at a random (u, ρ, δu, δρ, δb).
fn operators<const D: usize>(a: &mut impl FluidLagrangian<D>, b: &mut impl FluidLagrangian<D>) -> f64 {
    let n = a.grid().nodes();
    let u = GridField::<D>::from_vec(n, values(D * n, -0.5, 1.0, 1));
    let du = GridField::<D>::from_vec(n, values(D * n, -0.5, 1.0, 2));
    let (rho, drho) = (values(n, 0.5, 1.0, 3), values(n, -0.5, 1.0, 4));
    let mut worst = (a.value(&u, &rho) - b.value(&u, &rho)).abs() / b.value(&u, &rho).abs();
    let z = || GridField::<D>::zeros(n);
    let (mut ma, mut mb) = (z(), z());
    a.momentum(&u, &rho, &mut ma);
    b.momentum(&u, &rho, &mut mb);
    worst = worst.max(rel(ma.as_slice(), mb.as_slice()));
    let (mut va, mut vb) = (z(), z());
    a.velocity(&mb, &rho, &mut va).unwrap();
    b.velocity(&mb, &rho, &mut vb).unwrap();
    worst = worst.max(rel(va.as_slice(), vb.as_slice()));
    let (mut da, mut db) = (z(), z());
    a.velocity_derivative(&u, &rho, &du, &drho, &mut da).unwrap();
    b.velocity_derivative(&u, &rho, &du, &drho, &mut db).unwrap();
    worst = worst.max(rel(da.as_slice(), db.as_slice()));
    let (mut fa, mut fb) = (vec![0.0; n], vec![0.0; n]);
    a.density_derivative(&u, &rho, &mut fa);
    b.density_derivative(&u, &rho, &mut fb);
    worst = worst.max(rel(&fa, &fb));
    a.density_derivative_derivative(&u, &rho, &du, &drho, &mut fa);
    b.density_derivative_derivative(&u, &rho, &du, &drho, &mut fb);
    worst.max(rel(&fa, &fb))
}

/// `steps` steps of every scheme with both Lagrangians: the largest relative difference of
/// Q, P and J.
fn trajectories<const D: usize, A: FluidLagrangian<D>, B: FluidLagrangian<D>>(
    grid: &Grid<D>,
    make_a: impl Fn() -> A,
    make_b: impl Fn() -> B,
    steps: usize,
    label: &str,
) -> f64 {
    let mut worst = 0.0f64;
    for scheme in SCHEMES {
        let dist = || BSplineDistribution::<D, BSpline3>::new(grid.clone());
        let sch = || Scheme::by_name(scheme).unwrap();
        let mut ia = Integrator::new(make_a(), dist(), sch(), solver()).unwrap();
        let mut ib = Integrator::new(make_b(), dist(), sch(), solver()).unwrap();
        let (mut sa, mut sb) = (wavy(grid), wavy(grid));
        for _ in 0..steps {
            ia.step(&mut sa, 5e-3).unwrap_or_else(|e| panic!("{label} {scheme}: {e}"));
            ib.step(&mut sb, 5e-3).unwrap_or_else(|e| panic!("{label} {scheme}: {e}"));
        }
        let (ea, eb) = (ia.energy(&sa).unwrap(), ib.energy(&sb).unwrap());
        let d = [
            rel(sa.q(), sb.q()),
            rel(sa.p(), sb.p()),
            rel(sa.j().unwrap(), sb.j().unwrap()),
            (ea - eb).abs() / eb.abs(),
        ];
        println!(
            "{label} D={D} {scheme:20} {steps} steps: Q {:.1e} P {:.1e} J {:.1e} energy {:.1e}",
            d[0], d[1], d[2], d[3]
        );
        worst = d.iter().fold(worst, |m, x| m.max(*x));
    }
    worst
}

fn swe_pair<const D: usize>(cells: [usize; D], steps: usize) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let dens =
        || DensityLagrangian::new(&grid, ShallowWaterDensity { g: 2.0 }, DensityParams::default()).unwrap();
    let hand = || ShallowWater::new(&grid, 2.0, 0.0).unwrap();
    let ops = operators(&mut dens(), &mut hand());
    println!("swe D={D}: operators {ops:.1e}");
    assert!(ops <= 1e-13, "{ops:e}");
    let t = trajectories(&grid, dens, hand, steps, "swe");
    assert!(t <= 1e-12, "{t:e}");
}

fn h1_pair<const D: usize>(cells: [usize; D], steps: usize) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let d = H1PotentialDensity { alpha: 0.1, g: 2.0 };
    let dens = || DensityLagrangian::new(&grid, d, DensityParams::default()).unwrap();
    assert!(dens().circulant_operator().is_some(), "the H¹ density takes the FFT path");
    let hand = || epdiff::H1Potential::new(&grid, 0.1, 2.0, 0.0).unwrap();
    let ops = operators(&mut dens(), &mut hand());
    println!("epdiff-potential D={D}: operators {ops:.1e}");
    assert!(ops <= 1e-13, "{ops:e}");
    let t = trajectories(&grid, dens, hand, steps, "epdiff-potential");
    assert!(t <= 1e-12, "{t:e}");
}

#[test]
fn shallow_water_density_matches_hand_written_1d() {
    swe_pair::<1>([16], 100);
}

#[test]
fn shallow_water_density_matches_hand_written_2d() {
    swe_pair::<2>([8, 8], 100);
}

#[test]
fn h1_potential_density_matches_hand_written_1d() {
    h1_pair::<1>([16], 100);
}

#[test]
fn h1_potential_density_matches_hand_written_2d() {
    h1_pair::<2>([8, 8], 100);
}

/// 3D (the framework's generic 3D path; 6³ grid, 2³ particles per cell): the operators
/// and 10 steps of every scheme.
#[test]
fn shallow_water_density_matches_hand_written_3d() {
    swe_pair::<3>([6, 6, 6], 10);
}

#[test]
fn h1_potential_density_matches_hand_written_3d() {
    h1_pair::<3>([6, 6, 6], 10);
}

/// The discrete action is stationary along the densities' trajectories, every scheme.
#[test]
fn density_actions_are_stationary() {
    let g1 = Grid::new([16], [1.0]).unwrap();
    let g2 = Grid::new([6, 6], [1.0, 1.0]).unwrap();
    let p = DensityParams::default();
    let h1 = H1PotentialDensity { alpha: 0.1, g: 2.0 };
    for (label, worst) in [
        ("swe 1D", action(&g1, || DensityLagrangian::new(&g1, ShallowWaterDensity { g: 2.0 }, p).unwrap())),
        ("swe 2D", action(&g2, || DensityLagrangian::new(&g2, ShallowWaterDensity { g: 2.0 }, p).unwrap())),
        ("epdiff-potential 1D", action(&g1, || DensityLagrangian::new(&g1, h1, p).unwrap())),
        ("epdiff-potential 2D", action(&g2, || DensityLagrangian::new(&g2, h1, p).unwrap())),
    ] {
        println!("{label}: worst {worst:.1e}");
        assert!(worst <= 1e-7, "{label}: {worst:e}");
    }
}

fn action<const D: usize, L: FluidLagrangian<D>>(grid: &Grid<D>, make: impl Fn() -> L) -> f64 {
    let state = wavy(grid);
    SCHEMES
        .iter()
        .map(|scheme| {
            let dist = BSplineDistribution::<D, BSpline3>::new(grid.clone());
            let mut integ =
                Integrator::new(make(), dist, Scheme::by_name(scheme).unwrap(), solver()).unwrap();
            check_discrete_action(&mut integ, &state, 5e-3, 3).unwrap().worst()
        })
        .fold(0.0, f64::max)
}
