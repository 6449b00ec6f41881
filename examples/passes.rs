//! One particle–grid pass of the Fig 8 scene repeated, for profilers (callgrind, perf):
//! `cargo run --release --example passes -- PASS [REPS] [all|active] [SCALE] [shuffled]` with PASS one
//! of `locate`, `spread`, `gather`, `fused`, `interpolate`, `solve`, or `step` (one Euler-A
//! step of the whole integrator; with `all` the zero-momentum particles are its tracers).
//! SCALE multiplies the grid (128²) and the lattice (256²) per axis: 4 gives the million
//! particles on 512² of BENCHMARKS §2. `shuffled` stores the same particles in a random
//! order (what sorting by cell would undo once the flow has scrambled the storage order).
//! Prints the median ms.

use std::time::Instant;

use vpm::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let pass = args.get(1).map(String::as_str).unwrap_or("fused").to_string();
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let active = args.get(3).map(String::as_str) == Some("active");
    let scale: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1).clamp(1, 16);
    let shuffled = args.get(5).map(String::as_str) == Some("shuffled");
    let grid = Grid::new([128 * scale, 128 * scale], [1.0, 1.0]).unwrap();
    let h = grid.spacing();
    let (mut q, mut p) = (Vec::new(), Vec::new());
    let side = 256 * scale;
    for j in 0..side {
        for i in 0..side {
            let x = (i as f64 + 0.5) * h[0] / 2.0;
            let y = (j as f64 + 0.5) * h[1] / 2.0;
            let inside = x > 0.25 && x < 0.5 && y > 0.25 && y < 0.75;
            if active && !inside {
                continue;
            }
            q.extend([x, y]);
            p.extend([if inside { 1.0 / (side * side) as f64 } else { 0.0 }, 0.0]);
        }
    }
    if shuffled {
        shuffle_pairs(&mut q, &mut p);
    }
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.04));
    let mut lag = CirculantLagrangian::new(grid.clone(), terms.clone()).unwrap();
    let mut dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let nodes = grid.nodes();
    let (mut b, mut u) = (GridField::<2>::zeros(nodes), GridField::<2>::zeros(nodes));
    dist.locate(&q);
    dist.spread(&p, &mut b);
    lag.velocity(&b, &mut u).unwrap();
    if pass == "step" {
        let mut state = ParticleState::new(q.clone(), p.clone());
        let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
        let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
        let mut integ =
            Integrator::new(lag, dist, Scheme::symplectic_euler_a(), SolverParams::default()).unwrap();
        for _ in 0..5 {
            integ.step(&mut state, 1e-3).unwrap();
        }
        let mut evals = 0;
        let ms = median_ms(reps, || evals += integ.step(&mut state, 1e-3).unwrap().map_evals);
        println!(
            "step: {} particles{}, median {ms:.4} ms over {reps}, {:.1} evaluations of G per step, threads {}",
            q.len() / 2,
            if shuffled { " (shuffled)" } else { "" },
            evals as f64 / reps as f64,
            rayon::current_num_threads()
        );
        return;
    }
    let mut c = p.clone();
    let mut v = vec![0.0; p.len()];
    let mut a = vec![0.0; 2 * p.len()];
    let run = || match pass.as_str() {
        "locate" => dist.locate(&q),
        "spread" => dist.spread(&p, &mut b),
        "gather" => dist.gather(&u, Some(&mut v), Some(&mut a)),
        "interpolate" => dist.interpolate(&u, &q, &mut v, None),
        "solve" => lag.velocity(&b, &mut u).unwrap(),
        _ => dist.gradient_map_spread(
            &u,
            |beta, v, a, out, vb| {
                vb.copy_from_slice(v);
                vpm::linalg::small::row_solve_shifted::<2>(&p[2 * beta..2 * beta + 2], a, 1e-3, out);
            },
            &mut c,
            &mut v,
            2,
            &mut b,
        ),
    };
    let ms = median_ms(reps, run);
    println!(
        "{pass}: {} particles{}, median {ms:.4} ms over {reps}, threads {}",
        q.len() / 2,
        if shuffled { " (shuffled)" } else { "" },
        rayon::current_num_threads()
    );
}

/// Fisher–Yates over the particles (pairs of `q` and `p` move together), fixed seed.
fn shuffle_pairs(q: &mut [f64], p: &mut [f64]) {
    let mut rng = vpm::init::SplitMix64::new(7);
    for i in (1..q.len() / 2).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        for k in 0..2 {
            q.swap(2 * i + k, 2 * j + k);
            p.swap(2 * i + k, 2 * j + k);
        }
    }
}

/// Median milliseconds of `f` over `reps` calls.
fn median_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}
