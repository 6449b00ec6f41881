//! Throughput in 3D (issue #23): the unit box [0,1)³, `n³` grid (default 64³), `(2n)³`
//! particles (2 per cell per axis, default 2,097,152), cubic B-splines, Q1 H¹ metric with
//! α = 0.2, Δt = 1e-3, a top hat of momentum m = (1, 0, 0) on 0.25 < x < 0.5,
//! 0.25 < y, z < 0.75 (1/16 of the particles carry momentum: the 2D Fig 8 benchmark's hat,
//! extruded), symplectic Euler A with fixed point at tol 1e-12. Every particle is moved: the
//! integrator solves for the carriers and moves the others as passive tracers.
//!
//! Prints the median ms per step (every particle moved, then the carriers alone, as `vpm run`
//! integrates them when no output needs the tracers), ns per particle per step, the fixed-point iterations, the
//! thread count, then the median cost of each pass of an iteration timed on its own.
//!
//! Run: `cargo bench -p vpm --bench sheet3d_step` (`-- --cells 32` for 32³ with 262,144
//! particles, `-- --steps 10`; `RAYON_NUM_THREADS=1` for one thread).

mod common;

use std::time::Instant;

use common::median_ms;
use vpm::prelude::*;

const ALPHA: f64 = 0.2;
const DT: f64 = 1e-3;

fn inside(x: [f64; 3]) -> bool {
    x[0] > 0.25 && x[0] < 0.5 && (0.25..0.75).contains(&x[1]) && (0.25..0.75).contains(&x[2])
}

fn scene(cells: usize, active_only: bool) -> (Grid<3>, ParticleState<3>) {
    let grid = Grid::new([cells; 3], [1.0; 3]).unwrap();
    let per = 2 * cells;
    let d = 1.0 / per as f64;
    let vol = d * d * d;
    let n = per * per * per;
    let (mut q, mut p) = (Vec::with_capacity(3 * n), Vec::with_capacity(3 * n));
    for k in 0..per {
        for j in 0..per {
            for i in 0..per {
                let x = [(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, (k as f64 + 0.5) * d];
                if active_only && !inside(x) {
                    continue;
                }
                q.extend(x);
                p.extend([if inside(x) { vol } else { 0.0 }, 0.0, 0.0]);
            }
        }
    }
    (grid, ParticleState::new(q, p))
}

fn lagrangian(grid: &Grid<3>) -> CirculantLagrangian<3> {
    let mut terms = vpm::linalg::fe::mass(grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(grid, ALPHA * ALPHA));
    CirculantLagrangian::new(grid.clone(), terms).unwrap()
}

fn measure(cells: usize, steps: usize, active_only: bool) {
    let (grid, mut state) = scene(cells, active_only);
    let lag = lagrangian(&grid);
    let dist = BSplineDistribution::<3, BSpline3>::new(grid);
    let params = SolverParams { tol: 1e-12, ..SolverParams::default() };
    let mut integ =
        Integrator::new(lag, dist, Scheme::symplectic_euler_a(), params).expect("valid integrator");
    for _ in 0..3 {
        integ.step(&mut state, DT).unwrap();
    }
    let mut times = Vec::with_capacity(steps);
    let mut iters = 0;
    for _ in 0..steps {
        let t0 = Instant::now();
        let info = integ.step(&mut state, DT).unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        iters += info.iterations;
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = times[steps / 2];
    println!(
        "sheet3d {cells}³ grid: {} particles ({}), median {median:.1} ms/step \
         (min {:.1}, max {:.1}) over {steps} steps, {:.1} ns/particle/step, \
         {:.2} fixed-point iterations/step, threads {}",
        state.len(),
        if active_only { "the carriers only" } else { "every one moved" },
        times[0],
        times[steps - 1],
        median * 1e6 / state.len() as f64,
        iters as f64 / steps as f64,
        rayon::current_num_threads()
    );
}

/// Cost of each pass of one Euler-A fixed-point iteration on the carriers, timed separately,
/// and the tracers' interpolation.
fn breakdown(cells: usize, reps: usize) {
    let (grid, state) = scene(cells, false);
    let (cq, cp): (Vec<f64>, Vec<f64>) = {
        let (mut cq, mut cp) = (Vec::new(), Vec::new());
        for (q, p) in state.q().chunks_exact(3).zip(state.p().chunks_exact(3)) {
            if p.iter().any(|&x| x != 0.0) {
                cq.extend_from_slice(q);
                cp.extend_from_slice(p);
            }
        }
        (cq, cp)
    };
    let tq: Vec<f64> = state
        .q()
        .chunks_exact(3)
        .zip(state.p().chunks_exact(3))
        .filter(|(_, p)| p.iter().all(|&x| x == 0.0))
        .flat_map(|(q, _)| q.to_vec())
        .collect();
    let mut lag = lagrangian(&grid);
    let mut dist = BSplineDistribution::<3, BSpline3>::new(grid.clone());
    let nodes = grid.nodes();
    let (mut b, mut u) = (GridField::<3>::zeros(nodes), GridField::<3>::zeros(nodes));
    let mut c = cp.clone();
    let mut v = vec![0.0; cp.len()];
    let mut a = vec![0.0; 3 * cp.len()];
    let locate = median_ms(reps, || dist.locate(&cq));
    let spread = median_ms(reps, || dist.spread(&cp, &mut b));
    let solve = median_ms(reps, || lag.velocity(&b, &mut u).unwrap());
    let gather = median_ms(reps, || dist.gather(&u, Some(&mut v), Some(&mut a)));
    let fused = median_ms(reps, || {
        dist.gradient_map_spread(
            &u,
            |beta, v, a, out, vb| {
                vb.copy_from_slice(v);
                vpm::linalg::small::row_solve_shifted::<3>(&cp[3 * beta..3 * beta + 3], a, DT, out);
            },
            &mut c,
            &mut v,
            3,
            &mut b,
        )
    });
    let mut tv = vec![0.0; tq.len()];
    let tracers = median_ms(reps, || dist.interpolate(&u, &tq, &mut tv, None));
    let nc = cp.len() / 3;
    let per = |ms: f64, n: usize| ms * 1e6 / n as f64;
    println!(
        "  passes ({nc} carriers, ms, median of {reps}; ns per particle): locate {locate:.2} ({:.1}), \
         spread {spread:.2} ({:.1}), H solve {solve:.2}, gather v+A {gather:.2} ({:.1}), \
         fused gradient-update-spread {fused:.2} ({:.1}), interpolate v at the {} tracers \
         {tracers:.2} ({:.1})",
        per(locate, nc),
        per(spread, nc),
        per(gather, nc),
        per(fused, nc),
        tq.len() / 3,
        per(tracers, tq.len() / 3),
    );
}

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps = arg(&args, "--steps", 7);
    let cells = arg(&args, "--cells", 64);
    let run = || {
        measure(cells, steps, false);
        measure(cells, steps, true);
        breakdown(cells, 5);
    };
    rayon::ThreadPoolBuilder::new().build().expect("thread pool").install(run);
}
