//! Throughput on the paper's Fig 8 scene: [0,1)², 128² grid, 65536 particles (2×2 per cell),
//! cubic B-splines, Q1 H¹ metric with α = 0.2, Δt = 1e-3, top-hat momentum m = (1, 0) on
//! 0.25 < x < 0.5, 0.25 < y < 0.75, symplectic Euler A with fixed point (the paper's method).
//!
//! Prints the median ms per step over the measured steps, the cost per fixed-point
//! iteration and per particle, the thread count, and the median cost of each pass of an
//! iteration timed on its own. Two variants: all 65536 particles stepped (the integrator
//! solves for the 8192 with non-zero momentum and moves the others as passive tracers after
//! the solve), and only the particles with non-zero momentum (what `vpm run` integrates when
//! no output needs the tracers' positions); then the latter for the smaller top hat of the
//! shipped scene `scenes/fig08-tophat-2d.toml` (0.3 < x < 0.5, 0.3 < y < 0.7: 5202 particles).
//! All with the default quadratic predictor (stage guesses extrapolated from the last steps),
//! then the two active-only cases again with the stage's own guess (`Predictor::None`), for
//! the ratio in one run.
//!
//! Run: `cargo bench -p vpm --bench fig8_step` (`-- --steps 100` to change the count;
//! `RAYON_NUM_THREADS=1` for one thread).

mod common;

use std::time::Instant;

use common::median_ms;
use vpm::prelude::*;

/// The momentum-carrying box: the benchmark's (as `throughput` and the NumPy peer) or the one
/// of the shipped scene `scenes/fig08-tophat-2d.toml`.
#[derive(Clone, Copy, PartialEq)]
enum Hat {
    Bench,
    Scene,
}

impl Hat {
    fn contains(self, x: f64, y: f64) -> bool {
        match self {
            Hat::Bench => x > 0.25 && x < 0.5 && y > 0.25 && y < 0.75,
            Hat::Scene => x > 0.3 && x < 0.5 && y > 0.3 && y < 0.7,
        }
    }
}

fn scene(active_only: bool, hat: Hat) -> (Grid<2>, ParticleState<2>) {
    let grid = Grid::new([128, 128], [1.0, 1.0]).unwrap();
    let h = grid.spacing();
    let (mut q, mut p) = (Vec::new(), Vec::new());
    let vol = h[0] * h[1] / 4.0;
    for j in 0..256 {
        for i in 0..256 {
            let x = (i as f64 + 0.5) * h[0] / 2.0;
            let y = (j as f64 + 0.5) * h[1] / 2.0;
            let inside = hat.contains(x, y);
            if active_only && !inside {
                continue;
            }
            q.extend([x, y]);
            p.extend([if inside { vol } else { 0.0 }, 0.0]);
        }
    }
    (grid, ParticleState::new(q, p))
}

fn measure(active_only: bool, hat: Hat, predictor: Predictor, steps: usize) {
    let (grid, mut state) = scene(active_only, hat);
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.04));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<2, BSpline3>::new(grid);
    let params = SolverParams { predictor, ..SolverParams::default() };
    let mut integ =
        Integrator::new(lag, dist, Scheme::symplectic_euler_a(), params).expect("valid integrator");
    for _ in 0..5 {
        integ.step(&mut state, 1e-3).unwrap();
    }
    let mut times = Vec::with_capacity(steps);
    let mut first = Vec::with_capacity(steps);
    let mut iters = 0;
    for _ in 0..steps {
        let t0 = Instant::now();
        let info = integ.step(&mut state, 1e-3).unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        iters += info.iterations;
        first.push(info.initial_residual);
    }
    first.sort_by(|a, b| a.partial_cmp(b).unwrap());
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = times[steps / 2];
    let it = iters as f64 / steps as f64;
    let per_iter = median / it;
    println!(
        "fig8 {:>16} (predictor {:>9}): {:6} particles, median {:7.3} ms/step (min {:.3}, max {:.3}) over {} steps, \
         {:.2} fixed-point iterations/step (first residual {:.1e}), {:.3} ms/iteration, \
         {:.1} ns/particle/iteration, threads {}",
        match (active_only, hat) {
            (false, _) => "all particles",
            (true, Hat::Bench) => "active particles",
            (true, Hat::Scene) => "scene's top hat",
        },
        predictor.name(),
        state.len(),
        median,
        times[0],
        times[steps - 1],
        steps,
        it,
        first[steps / 2],
        per_iter,
        per_iter * 1e6 / state.len() as f64,
        rayon::current_num_threads()
    );
}

/// Cost of each pass of one Euler-A fixed-point iteration, timed separately.
fn breakdown(active_only: bool) {
    let (grid, state) = scene(active_only, Hat::Bench);
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.04));
    let mut lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let mut dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let nodes = grid.nodes();
    let (mut b, mut u) = (GridField::<2>::zeros(nodes), GridField::<2>::zeros(nodes));
    let mut c = state.p().to_vec();
    let mut v = vec![0.0; state.p().len()];
    let mut a = vec![0.0; 2 * state.p().len()];
    let reps = 30;
    let locate = median_ms(reps, || dist.locate(state.q()));
    let spread = median_ms(reps, || dist.spread(state.p(), &mut b));
    let solve = median_ms(reps, || lag.velocity(&b, &mut u).unwrap());
    let gather = median_ms(reps, || dist.gather(&u, Some(&mut v), Some(&mut a)));
    let fused = median_ms(reps, || {
        dist.gradient_map_spread(
            &u,
            |beta, v, a, out, vb| {
                // The Euler-A update P' = P (I + Δt A)⁻¹, keeping the velocity, as the stage.
                vb.copy_from_slice(v);
                vpm::linalg::small::row_solve_shifted::<2>(&state.p()[2 * beta..2 * beta + 2], a, 1e-3, out);
            },
            &mut c,
            &mut v,
            2,
            &mut b,
        )
    });
    // Moving the zero-momentum particles after the solve: one interpolation of v at each.
    let tq: Vec<f64> = state
        .q()
        .chunks_exact(2)
        .zip(state.p().chunks_exact(2))
        .filter(|(_, p)| p.iter().all(|&x| x == 0.0))
        .flat_map(|(q, _)| q.to_vec())
        .collect();
    let mut tv = vec![0.0; tq.len()];
    let tracers = median_ms(reps, || dist.interpolate(&u, &tq, &mut tv, None));
    println!(
        "  passes ({} particles, ms, median of {reps}): locate {locate:.3}, spread {spread:.3}, \
         H solve {solve:.3}, gather v+A {gather:.3}, fused gradient-update-spread {fused:.3}, \
         interpolate v at the {} tracers {tracers:.3}",
        state.len(),
        tq.len() / 2
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let run = || {
        let quad = Predictor::Quadratic;
        measure(false, Hat::Bench, quad, steps);
        breakdown(false);
        measure(true, Hat::Bench, quad, steps);
        breakdown(true);
        measure(true, Hat::Scene, quad, steps);
        // The stage's own starting guess (P' = P), as in session 2 and the paper.
        measure(true, Hat::Bench, Predictor::None, steps);
        measure(true, Hat::Scene, Predictor::None, steps);
    };
    // On a pool worker, as `vpm run` does: parallel regions are forked inside the pool.
    rayon::ThreadPoolBuilder::new().build().expect("thread pool").install(run);
}
