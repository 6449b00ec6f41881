//! Wave and balance tests of the density models: linear dispersion of shallow water and of
//! EPDiff with potential energy against the exact relations, the lake at rest, total mass,
//! and Stoker's dam break.

use std::f64::consts::PI;
use std::fmt::Write;
use std::time::Instant;

use swe::exact::{dispersion, Stoker};
use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;
use vpm::FluidLagrangian;

fn solver(kind: SolverKind) -> SolverParams {
    SolverParams { kind, tol: 1e-12, max_iter: 200, ..Default::default() }
}

fn integrator<const D: usize, L: FluidLagrangian<D>>(
    lag: L,
    grid: &Grid<D>,
    scheme: &str,
    kind: SolverKind,
) -> Integrator<D, L, BSplineDistribution<D, BSpline3>> {
    Integrator::new(
        lag,
        BSplineDistribution::<D, BSpline3>::new(grid.clone()),
        Scheme::by_name(scheme).unwrap(),
        solver(kind),
    )
    .expect("valid integrator")
}

// ---------------------------------------------------------------------------------------
// Linear dispersion
// ---------------------------------------------------------------------------------------

/// Least-squares fit of `a cos(ωt) + b sin(ωt) + c` at fixed ω: the residual sum of squares.
fn residual_at(omega: f64, t: &[f64], y: &[f64]) -> f64 {
    // Normal equations of the 3×3 linear problem.
    let mut ata = [[0.0; 3]; 3];
    let mut aty = [0.0; 3];
    for (&ti, &yi) in t.iter().zip(y) {
        let row = [(omega * ti).cos(), (omega * ti).sin(), 1.0];
        for r in 0..3 {
            aty[r] += row[r] * yi;
            for c in 0..3 {
                ata[r][c] += row[r] * row[c];
            }
        }
    }
    let coef = solve3(ata, aty);
    t.iter()
        .zip(y)
        .map(|(&ti, &yi)| {
            let f = coef[0] * (omega * ti).cos() + coef[1] * (omega * ti).sin() + coef[2];
            (yi - f).powi(2)
        })
        .sum()
}

/// Gaussian elimination with partial pivoting for a 3×3 system.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for col in 0..3 {
        let piv = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap();
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..3 {
            let f = a[r][col] / a[col][col];
            let pivot_row = a[col];
            for (arc, apc) in a[r].iter_mut().zip(pivot_row).skip(col) {
                *arc -= f * apc;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// The frequency minimising the least-squares residual, by golden section on `[lo, hi]`.
fn fit_frequency(t: &[f64], y: &[f64], lo: f64, hi: f64) -> f64 {
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - gr * (b - a);
    let mut d = a + gr * (b - a);
    let (mut fc, mut fd) = (residual_at(c, t, y), residual_at(d, t, y));
    while b - a > 1e-12 * (a.abs() + b.abs()) {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - gr * (b - a);
            fc = residual_at(c, t, y);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + gr * (b - a);
            fd = residual_at(d, t, y);
        }
    }
    0.5 * (a + b)
}

/// Run a standing wave ρ = ρ₀(1 + ε cos kx), at rest, on `cells` cells of [0, 2π) for
/// `periods` exact periods and return the fitted frequency of the cos(kx) mode of ρ_k.
fn measured_frequency<L: FluidLagrangian<1>>(
    lag: L,
    grid: &Grid<1>,
    k: f64,
    omega_exact: f64,
    periods: f64,
    rho0: f64,
    g: f64,
) -> f64 {
    let eps = 1e-3;
    let h = grid.spacing()[0];
    let mut state = lattice_state(grid, 2, |x| rho0 * (1.0 + eps * (k * x[0]).cos()), |_, _| [0.0]).unwrap();
    let mut integ = integrator(lag, grid, "stormer-verlet", SolverKind::FixedPoint);
    let dt0 = 0.05 * h / (g * rho0).sqrt();
    let t_end = periods * 2.0 * PI / omega_exact;
    let steps = (t_end / dt0).ceil() as usize;
    let dt = t_end / steps as f64;
    let cosk: Vec<f64> = (0..grid.nodes()).map(|i| (k * grid.node_position(i)[0]).cos()).collect();
    let mode = |rho: &[f64]| 2.0 / rho.len() as f64 * rho.iter().zip(&cosk).map(|(r, c)| r * c).sum::<f64>();
    let (mut ts, mut ys) = (vec![0.0], vec![mode(integ.grid_density(&state))]);
    for _ in 0..steps {
        integ.step(&mut state, dt).unwrap();
        ts.push(state.t());
        ys.push(mode(integ.grid_density(&state)));
    }
    fit_frequency(&ts, &ys, 0.8 * omega_exact, 1.2 * omega_exact)
}

/// Relative errors at 16, 32, 64 nodes per wavelength, printed with the observed orders;
/// returns the orders.
fn dispersion_table<L: FluidLagrangian<1>>(
    label: &str,
    make: impl Fn(&Grid<1>) -> L,
    omega_exact: f64,
    g: f64,
    rho0: f64,
    k: f64,
) -> Vec<f64> {
    let start = Instant::now();
    // One print per table: the tests run in parallel.
    let mut out = String::new();
    writeln!(out, "{label}: exact ω = {omega_exact:.10}").unwrap();
    writeln!(
        out,
        "{:>6} {:>14} {:>14} {:>11} {:>6}",
        "cells", "ω measured", "ω exact", "rel. error", "order"
    )
    .unwrap();
    let mut errs = Vec::new();
    let mut orders = Vec::new();
    for cells in [32usize, 64, 128] {
        let grid = Grid::new([cells], [2.0 * PI]).unwrap();
        let w = measured_frequency(make(&grid), &grid, k, omega_exact, 2.0, rho0, g);
        let e = (w - omega_exact).abs() / omega_exact;
        let order = errs.last().map(|&prev: &f64| (prev / e).log2());
        errs.push(e);
        if let Some(o) = order {
            orders.push(o);
        }
        writeln!(
            out,
            "{cells:>6} {w:>14.10} {omega_exact:>14.10} {e:>11.3e} {:>6}",
            order.map_or("-".to_string(), |o| format!("{o:.2}"))
        )
        .unwrap();
    }
    writeln!(out, "{label}: {:.1} s", start.elapsed().as_secs_f64()).unwrap();
    print!("{out}");
    orders
}

#[test]
fn shallow_water_linear_dispersion_converges_at_second_order() {
    let (g, rho0, ell, k) = (1.0, 1.0, 0.05, 2.0);
    let omega = dispersion(g, rho0, ell, k);
    let orders =
        dispersion_table("shallow water", |grid| ShallowWater::new(grid, g, ell).unwrap(), omega, g, rho0, k);
    for o in orders {
        assert!(o >= 1.8, "order {o:.2} < 1.8");
    }
}

#[test]
fn epdiff_potential_linear_dispersion_converges_at_second_order() {
    let (g, rho0, ell, k, alpha): (f64, f64, f64, f64, f64) = (1.0, 1.0, 0.05, 2.0, 0.2);
    // ω² = g ρ₀² k² / ((1 + ℓ²k²)(1 + α²k²)).
    let omega =
        (g * rho0 * rho0 * k * k / ((1.0 + ell * ell * k * k) * (1.0 + alpha * alpha * k * k))).sqrt();
    let orders = dispersion_table(
        "EPDiff-H¹ + potential",
        |grid| epdiff::H1Potential::new(grid, alpha, g, ell).unwrap(),
        omega,
        g,
        rho0,
        k,
    );
    for o in orders {
        assert!(o >= 1.8, "order {o:.2} < 1.8");
    }
}

// ---------------------------------------------------------------------------------------
// Lake at rest, total mass
// ---------------------------------------------------------------------------------------

/// SplitMix64: a small deterministic generator for the jitter (uniform in [0, 1)).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A uniform lake at rest (depth 1, P = 0) stays exactly at rest: the lattice spreads to a
/// uniform ρ_k (partition of unity), so Sρ is constant and the force Σ_k (Sρ)_k ∇ψ_k(Q)
/// vanishes up to round-off. Returns (max |P| / (m c), max |Q − Q₀| / h).
fn lake_at_rest<const D: usize>(cells: [usize; D], ell: f64) -> (f64, f64) {
    let g: f64 = 1.0;
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let mut state = lattice_state(&grid, 2, |_| 1.0, |_, _| [0.0; D]).unwrap();
    let q0 = state.q().to_vec();
    let m = state.m().unwrap()[0];
    let h = grid.min_spacing();
    let mut integ = integrator(
        ShallowWater::new(&grid, g, ell).unwrap(),
        &grid,
        "stormer-verlet",
        SolverKind::FixedPoint,
    );
    let dt = 0.2 * h / g.sqrt();
    for _ in 0..200 {
        integ.step(&mut state, dt).unwrap();
    }
    let pmax = state.p().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let qmax = state.q().iter().zip(&q0).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    (pmax / (m * g.sqrt()), qmax / h)
}

#[test]
fn lake_at_rest_stays_at_rest() {
    for (label, (p, q)) in [
        ("1D 64 cells, ℓ = 0   ", lake_at_rest([64], 0.0)),
        ("1D 64 cells, ℓ = 0.05", lake_at_rest([64], 0.05)),
        ("2D 16×16,    ℓ = 0   ", lake_at_rest([16, 16], 0.0)),
        ("2D 16×16,    ℓ = 0.05", lake_at_rest([16, 16], 0.05)),
    ] {
        println!("lake at rest {label}: 200 SV steps, max|P|/(m√g) = {p:.2e}, max|Q−Q₀|/h = {q:.2e}");
        assert!(p <= 1e-12 && q <= 1e-12, "{label}: the lake moved: {p:.2e} {q:.2e}");
    }
}

/// A jittered lake: a uniform lattice with each position moved by up to 0.2 of the particle
/// spacing per axis, masses unchanged, P = 0. The density is then rough at the grid scale
/// and the fluid sloshes; Störmer–Verlet is symplectic, so the energy error oscillates at
/// O(Δt²) without a drift.
#[test]
fn jittered_lake_energy_stays_bounded() {
    let start = Instant::now();
    let (g, ell): (f64, f64) = (1.0, 0.05);
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let mut state = lattice_state(&grid, 2, |_| 1.0, |_, _| [0.0; 2]).unwrap();
    let spacing = grid.min_spacing() / 2.0;
    let mut rng = SplitMix(12345);
    for q in state.q_mut().iter_mut() {
        *q += 0.2 * spacing * (2.0 * rng.next() - 1.0);
    }
    let h = grid.min_spacing();
    let dt = 0.2 * h / g.sqrt();
    let mut integ = integrator(
        ShallowWater::new(&grid, g, ell).unwrap(),
        &grid,
        "stormer-verlet",
        SolverKind::FixedPoint,
    );
    let e0 = integ.energy(&state).unwrap();
    // The energy of the same mass at rest and uniform: what the jitter adds above it is the
    // available energy, the natural scale of the error.
    let total = state.total_mass();
    let rest = 0.5 * g * total * total / 1.0;
    let available = e0 - rest;
    let steps = 2000;
    let mut err = Vec::with_capacity(steps);
    for _ in 0..steps {
        integ.step(&mut state, dt).unwrap();
        err.push((integ.energy(&state).unwrap() - e0) / available);
    }
    let max = err.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let half = steps / 2;
    let first = err[..half].iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let second = err[half..].iter().fold(0.0f64, |a, x| a.max(x.abs()));
    // Least-squares slope of the error over the run, times the run length.
    let n = steps as f64;
    let tm = (n + 1.0) / 2.0;
    let em = err.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, e) in err.iter().enumerate() {
        let x = i as f64 + 1.0 - tm;
        sxy += x * (e - em);
        sxx += x * x;
    }
    let trend = sxy / sxx * n;
    println!(
        "jittered lake 16×16, ℓ = {ell}, {steps} SV steps (Δt = {dt:.4}): E₀ = {e0:.10}, available = {available:.3e}, \
         max|ΔE|/available = {max:.3e} (first half {first:.3e}, second half {second:.3e}), \
         LS trend over the run {trend:.2e}, |ΔE|/E₀ max {:.2e}; {:.1} s",
        max * available / e0,
        start.elapsed().as_secs_f64()
    );
    // Measured (16×16, ℓ = 0.05, seed 12345, Δt = 0.2 h): max|ΔE|/available = 1.33e-3,
    // scaling as Δt² (5.32e-3, 1.33e-3, 3.33e-4, 8.33e-5 at Δt = 0.4h, 0.2h, 0.1h, 0.05h),
    // the same maximum over 20 000 steps, and a trend of 4e-6. The bounds below leave a
    // factor of about 2 on the amplitude and 25 on the trend; a drifting (non-symplectic)
    // step would break the last two.
    assert!(max < 2.5e-3, "energy error {max:.3e} of the available energy");
    assert!(second <= 1.2 * first, "the energy error grows: {first:.3e} then {second:.3e}");
    assert!(trend.abs() < 1e-4, "energy trend {trend:.3e}");
}

/// Σ_k ρ_k V = Σ_β m_β at every step of a 2D run with motion (partition of unity).
#[test]
fn total_mass_is_exact_on_the_grid() {
    let grid = Grid::new([12, 12], [1.0, 1.0]).unwrap();
    let mut state = lattice_state(
        &grid,
        2,
        |x| 1.0 + 0.3 * (2.0 * PI * x[0]).sin() * (2.0 * PI * x[1]).cos(),
        |x, m| [m * 0.2 * (2.0 * PI * x[1]).sin(), -m * 0.2 * (2.0 * PI * x[0]).sin()],
    )
    .unwrap();
    let total = state.total_mass();
    let vol = grid.cell_volume();
    let mut integ = integrator(
        ShallowWater::new(&grid, 1.0, 0.05).unwrap(),
        &grid,
        "stormer-verlet",
        SolverKind::FixedPoint,
    );
    let q0 = state.q().to_vec();
    let mut worst = 0.0f64;
    for _ in 0..100 {
        integ.step(&mut state, 0.01).unwrap();
        let on_grid: f64 = integ.grid_density(&state).iter().sum::<f64>() * vol;
        let rel = (on_grid - total).abs() / total;
        worst = worst.max(rel);
        assert!(rel <= 1e-13, "t = {}: Σρ V = {on_grid}, Σm = {total}", state.t());
    }
    let moved = state.q().iter().zip(&q0).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!("total mass 12×12: max relative |ΣρV − Σm|/Σm = {worst:.2e} over 100 steps; max displacement {moved:.3}");
    assert!(moved > 0.05 * grid.min_spacing(), "the fluid did not move: {moved}");
}

// ---------------------------------------------------------------------------------------
// Dam break
// ---------------------------------------------------------------------------------------

/// Depth 1 on 1 < x < 3, 0.5 elsewhere on periodic [0, 4), at rest, g = 1: at t = 0.8 the
/// mean |ρ_k − h_Stoker| over the nodes inside the rarefaction fan of the dam at x = 3.
fn dam_break_fan_error(cells: usize, ell: f64) -> f64 {
    let (g, t_end): (f64, f64) = (1.0, 0.8);
    let grid = Grid::new([cells], [4.0]).unwrap();
    let depth = |x: [f64; 1]| if x[0] > 1.0 && x[0] < 3.0 { 1.0 } else { 0.5 };
    let mut state = lattice_state(&grid, 2, depth, |_, _| [0.0]).unwrap();
    let h = grid.spacing()[0];
    let steps = (t_end / (0.2 * h / g.sqrt())).ceil() as usize;
    let dt = t_end / steps as f64;
    let mut integ = integrator(
        ShallowWater::new(&grid, g, ell).unwrap(),
        &grid,
        "stormer-verlet",
        SolverKind::FixedPoint,
    );
    for _ in 0..steps {
        integ.step(&mut state, dt).unwrap_or_else(|e| panic!("{cells} cells: {e}"));
    }
    let exact = Stoker::new(g, 1.0, 0.5);
    let (a, b) = exact.fan(t_end);
    let rho = integ.grid_density(&state);
    let (mut sum, mut count) = (0.0, 0);
    for (k, r) in rho.iter().enumerate() {
        let xi = grid.node_position(k)[0] - 3.0;
        if xi >= a && xi <= b {
            sum += (r - exact.at(xi, t_end).0).abs();
            count += 1;
        }
    }
    sum / count as f64
}

/// The error converges at about first order once the fan spans some 40 nodes: the
/// independent implementation measured 1.2e-2 at 256 cells and 3.5e-3 at 1024; here
/// 64/128/256 cells give the orders 0.53 and 0.72 (pre-asymptotic: the fan holds 5, 11, 23
/// nodes and the cubic spline's smoothing of the two kinks spans several of them), so the
/// test runs 128/256/512 and asserts the order between the finest two (0.88 measured;
/// `examples/dam_break.rs` continues to 2048 cells: 0.91, 0.92).
#[test]
fn dam_break_rarefaction_converges() {
    let start = Instant::now();
    let mut out = String::new();
    writeln!(out, "{:>6} {:>11} {:>6}", "cells", "L1 fan", "order").unwrap();
    let mut errs: Vec<f64> = Vec::new();
    for cells in [128usize, 256, 512] {
        let e = dam_break_fan_error(cells, 0.0);
        let order = errs.last().map(|prev| (prev / e).log2());
        writeln!(out, "{cells:>6} {e:>11.3e} {:>6}", order.map_or("-".to_string(), |o| format!("{o:.2}")))
            .unwrap();
        errs.push(e);
    }
    writeln!(out, "dam break: {:.1} s", start.elapsed().as_secs_f64()).unwrap();
    print!("{out}");
    // Agreement with the independent implementation at 256 cells (1.2e-2).
    assert!(errs[1] > 0.8e-2 && errs[1] < 1.6e-2, "L1 error at 256 cells {:.3e}", errs[1]);
    let order = (errs[1] / errs[2]).log2();
    assert!(order >= 0.8, "order {order:.2} < 0.8 between 256 and 512 cells");
}
