//! `vpm`: the command-line program of the vpm framework, with every plugin's models and
//! commands ([`vpm_registry::PROGRAM`]). Run `vpm --help`, or `cargo run --release` for the demo.
#![forbid(unsafe_code)]

fn main() {
    let program = vpm_registry::PROGRAM;
    // Run on a worker of a rayon pool (sized by RAYON_NUM_THREADS, default: all cores), so
    // the particle passes fork their parallel regions from inside the pool (work stealing)
    // instead of injecting them from an outside thread that then blocks on each one.
    let code = match vpm_driver::limits::build_pool() {
        Ok(pool) => pool.install(|| vpm_driver::main(program)),
        Err(e) => {
            eprintln!("error: {e}");
            e.code
        }
    };
    std::process::exit(code);
}
