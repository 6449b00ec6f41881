//! Throughput and scaling summary (issue #5) on the paper's Fig 8 scene: [0,1)², 128² grid,
//! 65536 particles (2×2 per cell), cubic B-splines, Q1 H¹ metric, α = 0.2, Δt = 1e-3,
//! top-hat momentum m = (1, 0) on 0.25 < x < 0.5, 0.25 < y < 0.75 (as benches/fig8_step.rs
//! and benches/peers/numpy_vpm.py), symplectic Euler A + fixed point (the paper's method).
//!
//! `cargo run --release -p epdiff --example throughput [-- --steps 20] [--out benches/results]`
//!
//! Prints ms per step (median over the measured steps, after 3 warm-up steps) and ns per
//! particle per fixed-point iteration; cost against n_p (grid fixed) and against the grid
//! (particles per cell fixed) with least-squares log-log exponents; 1 vs 2 threads.
//! Writes `throughput.csv`.

#[path = "common/mod.rs"]
mod common;

use std::time::Instant;

use common::{integrator, loglog_slope, machine, median, solver};
use vpm::{ParticleState, SolverKind};

struct Meas {
    particles: usize,
    nodes: usize,
    ms_step: f64,
    iters: f64,
    ns_pp_it: f64,
}

/// k×k particles per cell on an n² grid, top hat as Fig 8.
fn scene(n: usize, k: usize) -> ParticleState<2> {
    let h = 1.0 / n as f64;
    let vol = h * h / (k * k) as f64;
    let m = n * k;
    let (mut q, mut p) = (Vec::with_capacity(2 * m * m), Vec::with_capacity(2 * m * m));
    for j in 0..m {
        for i in 0..m {
            let x = (i as f64 + 0.5) * h / k as f64;
            let y = (j as f64 + 0.5) * h / k as f64;
            let inside = x > 0.25 && x < 0.5 && y > 0.25 && y < 0.75;
            q.extend([x, y]);
            p.extend([if inside { vol } else { 0.0 }, 0.0]);
        }
    }
    ParticleState::new(q, p)
}

fn measure(n: usize, k: usize, steps: usize) -> Meas {
    let mut integ = integrator([n; 2], [1.0; 2], 0.2, "symplectic-euler-a", solver(SolverKind::FixedPoint));
    let mut s = scene(n, k);
    for _ in 0..3 {
        integ.step(&mut s, 1e-3).expect("step");
    }
    let mut times = Vec::with_capacity(steps);
    let mut iters = 0usize;
    for _ in 0..steps {
        let t0 = Instant::now();
        let info = integ.step(&mut s, 1e-3).expect("step");
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        iters += info.iterations;
    }
    let ms = median(&mut times);
    let it = iters as f64 / steps as f64;
    Meas {
        particles: s.len(),
        nodes: n * n,
        ms_step: ms,
        iters: it,
        ns_pp_it: ms / it * 1e6 / s.len() as f64,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: usize = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let out = common::out_dir(&args);
    println!("# throughput — {}; median of {steps} steps after 3 warm-up", machine());
    let mut csv = String::from("series,threads,cells,particles_per_cell,nodes,particles,ms_per_step,iters_per_step,ms_per_iter,ns_per_particle_iter\n");
    let mut row = |series: &str, threads: usize, n: usize, k: usize, m: &Meas| {
        csv += &format!(
            "{series},{threads},{n},{},{},{},{:.4},{:.2},{:.4},{:.2}\n",
            k * k,
            m.nodes,
            m.particles,
            m.ms_step,
            m.iters,
            m.ms_step / m.iters,
            m.ns_pp_it
        );
    };
    let line = |label: &str, m: &Meas| {
        println!(
            "{label:28} {:7} particles {:6} nodes: {:8.3} ms/step, {:.2} it/step, {:7.4} ms/it, {:6.2} ns/particle/it",
            m.particles,
            m.nodes,
            m.ms_step,
            m.iters,
            m.ms_step / m.iters,
            m.ns_pp_it
        )
    };

    let threads = rayon::current_num_threads();
    let fig8 = measure(128, 2, steps);
    line("Fig 8 (default pool)", &fig8);
    row("fig8", threads, 128, 2, &fig8);

    println!("\n# cost against n_p (128² grid fixed)");
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for k in [1usize, 2, 3, 4] {
        let m = measure(128, k, steps);
        line(&format!("{k}x{k} per cell"), &m);
        row("vs_particles", threads, 128, k, &m);
        x.push(m.particles as f64);
        y.push(m.ms_step / m.iters);
    }
    println!("# fitted exponent: ms/iteration ∝ n_p^{:.2}", loglog_slope(&x, &y));

    println!("\n# cost against grid size (2x2 particles per cell fixed)");
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for n in [32usize, 64, 128, 256] {
        let m = measure(n, 2, steps);
        line(&format!("{n}² grid"), &m);
        row("vs_grid", threads, n, 2, &m);
        x.push(m.nodes as f64);
        y.push(m.ms_step / m.iters);
    }
    println!("# fitted exponent: ms/iteration ∝ nodes^{:.2} (n_p ∝ nodes here)", loglog_slope(&x, &y));

    println!("\n# threads (Fig 8 scene)");
    let mut by_threads = Vec::new();
    for k in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(k).build().expect("thread pool");
        let m = pool.install(|| measure(128, 2, steps));
        line(&format!("{k} thread(s)"), &m);
        row("threads", k, 128, 2, &m);
        by_threads.push(m.ms_step);
    }
    println!("# speed-up 2 threads / 1 thread: {:.2}x", by_threads[0] / by_threads[1]);
    let path = out.join("throughput.csv");
    std::fs::write(&path, csv).expect("write CSV");
    println!("# wrote {}", path.display());
}
