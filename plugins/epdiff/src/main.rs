//! `vpm`: the command-line program of the vpm framework and its EPDiff-H¹ plugin.
//! Run `vpm --help`, or `cargo run --release` for the demo.

mod cli;

fn main() {
    // Run on a worker of a rayon pool (sized by RAYON_NUM_THREADS, default: all cores), so
    // the particle passes fork their parallel regions from inside the pool (work stealing)
    // instead of injecting them from an outside thread that then blocks on each one.
    let code = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(cli::main),
        Err(_) => cli::main(),
    };
    std::process::exit(code);
}
