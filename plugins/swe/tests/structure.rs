//! Structure of the density models, shallow water and EPDiff with potential energy:
//! symplecticity by finite differences, measured orders, bounded energy over 10⁴ steps,
//! total mass, and the EPDiff limits (g = 0, all masses zero) bit for bit.

use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;
use vpm::FluidLagrangian;

const SCHEMES: [(&str, f64); 5] = [
    ("symplectic-euler-a", 1.0),
    ("symplectic-euler-b", 1.0),
    ("stormer-verlet", 2.0),
    ("implicit-midpoint", 2.0),
    ("composition-4", 4.0),
];

fn tight() -> SolverParams {
    SolverParams { kind: SolverKind::Newton, tol: 1e-15, max_iter: 400, ..Default::default() }
}

fn integ<const D: usize, L: FluidLagrangian<D>>(
    lag: L,
    grid: &Grid<D>,
    scheme: &str,
    solver: SolverParams,
) -> Integrator<D, L, BSplineDistribution<D, BSpline3>> {
    Integrator::new(lag, BSplineDistribution::new(grid.clone()), Scheme::by_name(scheme).unwrap(), solver)
        .expect("valid integrator")
}

/// Depth 1 + 0.2 sin, velocity 0.1 cos (a smooth, moving flow).
fn wavy<const D: usize>(grid: &Grid<D>, per_cell: usize) -> ParticleState<D> {
    let len = grid.length();
    let tau = 2.0 * std::f64::consts::PI;
    lattice_state(
        grid,
        per_cell,
        |x| 1.0 + 0.2 * (tau * x[0] / len[0]).sin(),
        |x, m| std::array::from_fn(|a| m * 0.1 * (tau * x[D - 1 - a] / len[a] + a as f64).cos()),
    )
    .unwrap()
}

#[test]
fn density_models_are_symplectic() {
    let g1 = Grid::new([8], [1.0]).unwrap();
    let s1 = wavy(&g1, 1);
    let g2 = Grid::new([4, 4], [1.0, 1.0]).unwrap();
    let s2 = wavy(&g2, 1);
    for (scheme, _) in SCHEMES {
        let mut a = integ(ShallowWater::new(&g1, 1.0, 0.05).unwrap(), &g1, scheme, tight());
        let mut b = integ(epdiff::H1Potential::new(&g1, 0.2, 1.0, 0.05).unwrap(), &g1, scheme, tight());
        let mut c = integ(ShallowWater::new(&g2, 1.0, 0.1).unwrap(), &g2, scheme, tight());
        let da = vpm::symplectic::symplecticity_defect(&mut a, &s1, 0.02, 1e-6).unwrap();
        let db = vpm::symplectic::symplecticity_defect(&mut b, &s1, 0.02, 1e-6).unwrap();
        let dc = vpm::symplectic::symplecticity_defect(&mut c, &s2, 0.02, 1e-6).unwrap();
        println!("{scheme:20} ‖MᵀΩM − Ω‖: swe 1D {da:.2e}, epdiff-potential 1D {db:.2e}, swe 2D {dc:.2e}");
        assert!(da <= 1e-8 && db <= 1e-8 && dc <= 1e-8, "{scheme}: {da:e} {db:e} {dc:e}");
    }
}

/// Error at t = 0.4 against a composition-4 reference at Δt/8, for Δt = 0.04, 0.02, 0.01.
fn orders<L: FluidLagrangian<1>>(make: impl Fn(&Grid<1>) -> L, label: &str) {
    let grid = Grid::new([16], [1.0]).unwrap();
    let s0 = wavy(&grid, 2);
    let t_end = 0.4;
    let run = |scheme: &str, dt: f64| {
        let mut it = integ(make(&grid), &grid, scheme, tight());
        let mut s = s0.clone();
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            it.step(&mut s, dt).unwrap_or_else(|e| panic!("{label} {scheme}: {e}"));
        }
        s
    };
    let reference = run("composition-4", 0.04 / 8.0);
    for (scheme, nominal) in SCHEMES {
        let errs: Vec<f64> = [0.04, 0.02, 0.01]
            .iter()
            .map(|&dt| {
                let s = run(scheme, dt);
                s.q().iter().zip(reference.q()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
            })
            .collect();
        let order = (errs[1] / errs[2]).log2();
        println!(
            "{label} {scheme:20} errors {:.2e} {:.2e} {:.2e}: order {order:.2}",
            errs[0], errs[1], errs[2]
        );
        assert!((order - nominal).abs() < 0.25, "{label} {scheme}: order {order} (nominal {nominal})");
    }
}

#[test]
fn shallow_water_orders() {
    orders(|g| ShallowWater::new(g, 1.0, 0.05).unwrap(), "swe");
}

#[test]
fn epdiff_potential_orders() {
    orders(|g| epdiff::H1Potential::new(g, 0.2, 1.0, 0.05).unwrap(), "epdiff-potential");
}

/// 2D shallow water, Störmer–Verlet, 10⁴ steps: the energy error oscillates without drift
/// (its maximum over the second half is no larger than over the first), and the grid mass
/// equals the particle mass to round-off every step.
#[test]
fn energy_bounded_and_mass_exact_over_ten_thousand_steps() {
    let grid = Grid::new([8, 8], [1.0, 1.0]).unwrap();
    let mut s = wavy(&grid, 1);
    // `auto`: with one particle per cell the grid mass of some node falls as particles move
    // (t ≈ 89), u = [P]^G/[m]^G grows sensitive and plain fixed point contracts too slowly
    // (≈ 150 iterations a stage); Newton, which `auto` switches to, does not mind.
    let solver = SolverParams { kind: SolverKind::Auto, tol: 1e-12, ..Default::default() };
    let mut it = integ(ShallowWater::new(&grid, 1.0, 0.1).unwrap(), &grid, "stormer-verlet", solver);
    let e0 = it.energy(&s).unwrap();
    let mass = s.total_mass();
    let vol = grid.cell_volume();
    let steps = 10_000;
    let mut mass_err = 0.0f64;
    let mut err = Vec::with_capacity(steps);
    for n in 0..steps {
        it.step(&mut s, 0.01).unwrap_or_else(|e| panic!("step {n}: {e}"));
        let grid_mass: f64 = it.grid_density(&s).iter().sum::<f64>() * vol;
        mass_err = mass_err.max((grid_mass - mass).abs() / mass);
        err.push((it.energy(&s).unwrap() - e0) / e0);
    }
    // Drift: the least-squares slope of the relative energy error over the run, times its
    // length, against the size of the oscillation.
    let t: Vec<f64> = (0..steps).map(|n| n as f64).collect();
    let (tm, em) = (t.iter().sum::<f64>() / steps as f64, err.iter().sum::<f64>() / steps as f64);
    let slope = t.iter().zip(&err).map(|(a, b)| (a - tm) * (b - em)).sum::<f64>()
        / t.iter().map(|a| (a - tm) * (a - tm)).sum::<f64>();
    let drift = slope * steps as f64;
    let amplitude = err.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let quarters: Vec<String> = err
        .chunks(steps / 4)
        .map(|c| format!("{:.2e}", c.iter().fold(0.0f64, |m, x| m.max(x.abs()))))
        .collect();
    println!(
        "swe 2D Störmer–Verlet 1e4 steps: max |ΔE/E| per quarter {}, drift over the run {drift:.2e}; mass {mass_err:.1e}", quarters.join(" ")
    );
    assert!(mass_err <= 1e-13, "grid mass differs from particle mass by {mass_err:e}");
    assert!(amplitude < 1e-4, "energy error {amplitude:e}");
    assert!(
        drift.abs() < 0.1 * amplitude,
        "energy drifts by {drift:e} over the run (oscillation {amplitude:e})"
    );
}

/// EPDiff with potential energy at g = 0, or with all masses zero, runs exactly today's
/// EPDiff-H¹ (the same fast stages, bit for bit).
#[test]
fn epdiff_limits_are_bitwise_epdiff() {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let with_mass = wavy(&grid, 2);
    let zero_mass = with_mass.clone().with_masses(vec![0.0; with_mass.len()]).unwrap();
    let no_mass = with_mass.clone().without_masses();
    for scheme in ["symplectic-euler-a", "stormer-verlet", "implicit-midpoint"] {
        let solver = SolverParams::default();
        let mut plain = integ(epdiff::h1_lagrangian(&grid, 0.2).unwrap(), &grid, scheme, solver.clone());
        let mut reference = no_mass.clone();
        for _ in 0..5 {
            plain.step(&mut reference, 1e-2).unwrap();
        }
        let cases = [(0.0, &with_mass), (1.0, &zero_mass)];
        for (g, start) in cases {
            let mut it =
                integ(epdiff::H1Potential::new(&grid, 0.2, g, 0.05).unwrap(), &grid, scheme, solver.clone());
            let mut s = start.clone();
            for _ in 0..5 {
                it.step(&mut s, 1e-2).unwrap();
            }
            assert_eq!(s.q(), reference.q(), "{scheme}, g = {g}: positions differ from EPDiff");
            assert_eq!(s.p(), reference.p(), "{scheme}, g = {g}: momenta differ from EPDiff");
        }
    }
}

/// Shallow water needs mass at every node (u = [P]^G/[m]^G): a dry node is a typed error
/// that names it, and the state is left as it was.
#[test]
fn a_node_without_mass_is_a_typed_error() {
    let grid = Grid::new([16], [1.0]).unwrap();
    // Water on 0.25 < x < 0.75 only: the nodes far from it carry no mass.
    let s0 = lattice_state(&grid, 2, |x| if x[0] > 0.25 && x[0] < 0.75 { 1.0 } else { 0.0 }, |_, _| [0.0])
        .unwrap();
    let mut it = integ(ShallowWater::new(&grid, 1.0, 0.0).unwrap(), &grid, "symplectic-euler-a", tight());
    let mut s = s0.clone();
    let err = it.step(&mut s, 0.01).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("grid node 0 carries no mass"), "{msg}");
    assert_eq!(s, s0, "the failed step changed the state");
}
