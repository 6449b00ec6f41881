//! Time per step of the distributed EPDiff-H¹ symplectic Euler A step ([`EulerA`]) over MPI
//! on the 3D benchmark case (`benches/sheet3d_step.rs` at `n³`): the unit box, `(2n)³`
//! lattice particles, cubic B-splines, α = 0.2, Δt = 1e-3, the top hat of momentum
//! m = (1, 0, 0) on 0.25 < x < 0.5, 0.25 < y, z < 0.75 (1/16 of the particles carry it, the
//! rest are tracers), fixed point at tol 1e-12 from the guess P' = P, every particle moved.
//!
//! ```text
//! cargo build --release -p vpm-distributed --features mpi --example mpi_euler_a_timing
//! RAYON_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -np 2 \
//!     target/release/examples/mpi_euler_a_timing 32 10
//! ```
//!
//! Arguments: cells per axis (32), timed steps (10), and `serial` to also time the serial
//! `vpm::Integrator` (same scheme, solver and guess) on rank 0 of a one-rank run and compare
//! its final state. Rank 0 prints the median ms per step (slowest rank, after 2 warm-up steps).

use std::time::Instant;

use vpm::basis::BSpline3;
use vpm::grid::Grid;
use vpm::linalg::fe;
use vpm::{
    BSplineDistribution, CirculantLagrangian, Integrator, ParticleState, Predictor, Scheme, SolverParams,
};
use vpm_distributed::migrate::{gather, owner};
use vpm_distributed::{reduce, Communicator, EulerA, EulerAParams, MpiComm, Particles};

const ALPHA: f64 = 0.2;
const DT: f64 = 1e-3;

fn inside(x: [f64; 3]) -> bool {
    x[0] > 0.25 && x[0] < 0.5 && (0.25..0.75).contains(&x[1]) && (0.25..0.75).contains(&x[2])
}

/// The particles of the case (all of them, or those `keep` accepts by their last coordinate).
fn scene(cells: usize, keep: impl Fn(f64) -> bool) -> Particles<3> {
    let per = 2 * cells;
    let d = 1.0 / per as f64;
    let mut out = Particles::<3>::default();
    for k in 0..per {
        let z = (k as f64 + 0.5) * d;
        for j in 0..per {
            for i in 0..per {
                let x = [(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, z];
                if keep(z) {
                    out.index.push(i + per * (j + per * k));
                    out.q.extend(x);
                    out.p.extend([if inside(x) { d * d * d } else { 0.0 }, 0.0, 0.0]);
                }
            }
        }
    }
    out
}

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The serial integrator's median ms per step and its final particles.
fn serial(cells: usize, steps: usize) -> (f64, Particles<3>) {
    let all = scene(cells, |_| true);
    let grid = Grid::new([cells; 3], [1.0; 3]).expect("grid");
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, ALPHA * ALPHA));
    let lag = CirculantLagrangian::new(grid.clone(), terms).expect("lagrangian");
    let dist = BSplineDistribution::<3, BSpline3>::new(grid);
    let solver = SolverParams { tol: 1e-12, predictor: Predictor::None, ..SolverParams::default() };
    let mut integ = Integrator::new(lag, dist, Scheme::symplectic_euler_a(), solver).expect("integrator");
    let mut st = ParticleState::new(all.q.clone(), all.p.clone());
    let mut times = Vec::new();
    for s in 0..steps + 2 {
        let t0 = Instant::now();
        integ.step(&mut st, DT).expect("serial step");
        if s >= 2 {
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    (median(times), Particles { q: st.q().to_vec(), p: st.p().to_vec(), ..all })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cells: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(32);
    let steps: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(10);
    let with_serial = args.iter().any(|a| a == "serial");
    let comm = MpiComm::init().unwrap_or_else(|e| {
        eprintln!("mpi_euler_a_timing: {e}");
        std::process::exit(2)
    });
    let fail = |e: String| -> ! {
        comm.abort(1, &e);
        std::process::exit(1)
    };
    let grid = Grid::new([cells; 3], [1.0; 3]).unwrap_or_else(|e| fail(e.to_string()));
    let mut e = EulerA::<3, BSpline3>::new(&comm, grid, ALPHA, EulerAParams::default())
        .unwrap_or_else(|e| fail(e.to_string()));
    let slab = e.slab().clone();
    let mut mine = scene(cells, |z| owner(&slab, z) == Some(comm.rank()));
    let (mut times, mut iters, mut moved) = (Vec::new(), 0, 0);
    for s in 0..steps + 2 {
        comm.barrier().unwrap_or_else(|e| fail(e.to_string()));
        let t0 = Instant::now();
        let info = e.step(&comm, &mut mine, DT).unwrap_or_else(|e| fail(e.to_string()));
        let t = reduce::max(&comm, t0.elapsed().as_secs_f64() * 1e3).unwrap_or_else(|e| fail(e.to_string()));
        if s >= 2 {
            times.push(t);
            iters += info.iterations;
        }
        moved += info.migrated;
    }
    let moved = reduce::sum(&comm, moved as f64).unwrap_or_else(|e| fail(e.to_string()));
    let total = (2 * cells).pow(3);
    let (min, max) =
        (times.iter().copied().fold(f64::INFINITY, f64::min), times.iter().copied().fold(0.0, f64::max));
    let med = median(times);
    if comm.rank() == 0 {
        println!(
            "euler-a {cells}³, {total} particles, {} ranks: median {med:.1} ms/step (min {min:.1}, max {max:.1}) over \
             {steps} steps, {:.1} ns/particle/step, {:.2} iterations/step, {moved} migrations",
            comm.size(),
            med * 1e6 / total as f64,
            iters as f64 / steps as f64
        );
    }
    if with_serial && comm.size() == 1 {
        let (ms, s) = serial(cells, steps);
        let back = gather(&comm, &mine, total).unwrap_or_else(|e| fail(e.to_string()));
        let dq = back.q.iter().zip(&s.q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let dp = back.p.iter().zip(&s.p).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("serial vpm::Integrator, same scheme and guess: median {ms:.1} ms/step; max |ΔQ| {dq:.1e}, max |ΔP| {dp:.1e}");
    }
}
