//! Time of the distributed 3D solve of $H = M + \alpha^2 K$ (all 3 components) over MPI,
//! against the serial [`CirculantOperator`] solve on one thread:
//!
//! ```text
//! cargo build --release -p vpm-distributed --features mpi --example mpi_solve_timing
//! RAYON_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -np 2 \
//!     target/release/examples/mpi_solve_timing 64
//! ```
//!
//! Rank 0 prints the median of 7 solves (after one warm-up) and the serial time.

use std::time::Instant;

use vpm::grid::{Grid, GridField};
use vpm::linalg::circulant::CirculantOperator;
use vpm::linalg::fe;
use vpm_distributed::{reduce, Communicator, DistributedCirculant, Halo, MpiComm, Slab};

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(64);
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("mpi_solve_timing: {e}");
            std::process::exit(2);
        }
    };
    let fail = |e: String| -> ! {
        comm.abort(1, &e);
        std::process::exit(1)
    };
    let grid = Grid::new([n, n, n], [1.0, 1.0, 1.0]).unwrap_or_else(|e| fail(e.to_string()));
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, 0.04));
    let slab =
        Slab::for_comm(grid.clone(), &comm, Halo { lo: 0, hi: 0 }).unwrap_or_else(|e| fail(e.to_string()));
    let owned = slab.owned_nodes();
    let b: Vec<f64> = (0..3 * owned).map(|k| ((k as f64) * 0.37).sin()).collect();
    let mut u = vec![0.0; b.len()];
    let mut solver = DistributedCirculant::new(slab, terms.clone()).unwrap_or_else(|e| fail(e.to_string()));
    let mut times = Vec::new();
    for it in 0..8 {
        comm.barrier().unwrap_or_else(|e| fail(e.to_string()));
        let t0 = Instant::now();
        solver.solve(&comm, &b, &mut u, 3).unwrap_or_else(|e| fail(e.to_string()));
        let dt = reduce::max(&comm, t0.elapsed().as_secs_f64()).unwrap_or_else(|e| fail(e.to_string()));
        if it > 0 {
            times.push(dt);
        }
    }
    if comm.rank() == 0 {
        let nodes = grid.nodes();
        let mut op = CirculantOperator::new(grid, terms).unwrap_or_else(|e| fail(e.to_string()));
        let bf = GridField::<3>::from_vec(nodes, (0..3 * nodes).map(|k| ((k as f64) * 0.37).sin()).collect());
        let mut uf = GridField::<3>::zeros(nodes);
        let mut serial = Vec::new();
        for it in 0..8 {
            let t0 = Instant::now();
            op.solve(&bf, &mut uf);
            if it > 0 {
                serial.push(t0.elapsed().as_secs_f64());
            }
        }
        println!(
            "{n}^3, 3 components, {} ranks: distributed solve {:.2} ms (median of 7, slowest rank); serial solve on rank 0 {:.2} ms",
            comm.size(),
            1e3 * median(times),
            1e3 * median(serial)
        );
    }
}
