//! The decomposition's checks ([`vpm_distributed::selftest`]) over MPI:
//!
//! ```text
//! cargo build --release -p vpm-distributed --features mpi --example mpi_selftest
//! mpirun --allow-run-as-root --oversubscribe -np 3 target/release/examples/mpi_selftest
//! ```
//!
//! Rank 0 prints one line per check; a failed check aborts every rank with a non-zero exit.

use vpm_distributed::{Communicator, MpiComm};

fn main() {
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("mpi_selftest: {e}");
            std::process::exit(2);
        }
    };
    match vpm_distributed::selftest::run_all(&comm) {
        Ok(lines) => {
            if comm.rank() == 0 {
                println!("mpi_selftest on {} MPI ranks:", comm.size());
                for l in lines {
                    println!("  ok  {l}");
                }
            }
        }
        Err(e) => {
            comm.abort(1, &format!("mpi_selftest failed: {e}"));
        }
    }
}
