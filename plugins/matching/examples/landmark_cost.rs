//! Cost of one objective-and-gradient evaluation (a forward shot plus the reverse sweep)
//! against the number of landmarks N on a fixed 2D grid, and one L-BFGS matching run.
//!
//! `cargo run --release -p vpm-matching --example landmark_cost [-- GRID STEPS]`
//! (defaults 64 and 10): landmarks on a circle, Störmer–Verlet, H¹ metric with α = 0.1.

use std::time::Instant;

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_matching::{match_landmarks, Landmarks, MatchParams};

type Lm = Landmarks<2, CirculantLagrangian<2>, BSplineDistribution<2, BSpline3>>;

fn problem(cells: usize, steps: usize, n: usize, sigma: f64) -> (Lm, Vec<f64>) {
    let grid = Grid::new([cells, cells], [1.0, 1.0]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.01));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<2, BSpline3>::new(grid);
    let solver = SolverParams { tol: 1e-12, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams::default()).unwrap();
    let (mut q, mut p) = (Vec::new(), Vec::new());
    for i in 0..n {
        let th = std::f64::consts::TAU * i as f64 / n as f64;
        q.extend([0.5 + 0.25 * th.cos(), 0.5 + 0.25 * th.sin()]);
        // An outward push with a three-fold modulation, total momentum of order 0.02.
        let a = 0.02 / n as f64 * (1.0 + 0.5 * (3.0 * th).cos());
        p.extend([a * th.cos(), a * th.sin()]);
    }
    let mut lm = Landmarks::new(shooting, q.clone(), q.clone(), sigma, 1.0, steps).unwrap();
    let y = lm.shoot(&p).unwrap();
    (Landmarks::new(into_shooting(lm), q, y, sigma, 1.0, steps).unwrap(), p)
}

/// Take the shooting map back out of a problem (rebuilt around its target).
fn into_shooting(mut lm: Lm) -> Shooting<2, CirculantLagrangian<2>, BSplineDistribution<2, BSpline3>> {
    let grid = Grid::new([8, 8], [1.0, 1.0]).unwrap();
    let lag = CirculantLagrangian::new(grid.clone(), vpm::linalg::fe::mass(&grid, 1.0)).unwrap();
    let integ = Integrator::new(
        lag,
        BSplineDistribution::new(grid),
        Scheme::symplectic_euler_a(),
        SolverParams::default(),
    )
    .unwrap();
    std::mem::replace(lm.shooting_mut(), Shooting::new(integ, AdjointParams::default()).unwrap())
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let cells = args.first().copied().unwrap_or(64);
    let steps = args.get(1).copied().unwrap_or(10);
    println!("grid {cells}², {steps} steps of Störmer-Verlet, T = 1");
    println!("{:>6} {:>12} {:>14} {:>8}", "N", "shoot (ms)", "J + grad (ms)", "ratio");
    for n in [16, 64, 256, 1024, 4096] {
        let (mut lm, p) = problem(cells, steps, n, 0.05);
        let p0: Vec<f64> = p.iter().map(|v| 0.5 * v).collect();
        let reps = if n <= 256 { 5 } else { 2 };
        let t = Instant::now();
        for _ in 0..reps {
            lm.shoot(&p0).unwrap();
        }
        let shoot = t.elapsed().as_secs_f64() / reps as f64 * 1e3;
        let t = Instant::now();
        for _ in 0..reps {
            lm.evaluate(&p0).unwrap();
        }
        let eval = t.elapsed().as_secs_f64() / reps as f64 * 1e3;
        println!("{n:>6} {shoot:>12.2} {eval:>14.2} {:>8.2}", eval / shoot);
    }
    let n = 64;
    let (lm, p) = problem(cells, steps, n, 0.05);
    let params = MatchParams { gtol: 1e-6, max_iter: 1000, ..Default::default() };
    let (res, _) = match_landmarks(lm, &vec![0.0; p.len()], &params).unwrap();
    println!(
        "L-BFGS, N = {n}, sigma = 0.05, from P0 = 0: {} iterations, {} evaluations, {:.2} s, {} \
         (|grad J| = {:.2e}, J = {:.4e}, E = {:.4e}, data = {:.3e})",
        res.iterations,
        res.evaluations,
        res.wall_s,
        res.reason,
        res.best.gradient.iter().map(|g| g * g).sum::<f64>().sqrt(),
        res.best.objective,
        res.best.energy,
        res.best.data
    );
}
