//! `vpm`: the command-line program of the vpm framework, with every model plugin registered.
//! Run `vpm --help`, or `cargo run --release` for the demo.

/// The models of the program: adding a model is one line here (and its plugin crate).
static MODELS: &[&dyn vpm_driver::Model] =
    &[&epdiff::program::EPDIFF_H1, &epdiff::program::EPDIFF_H1_POTENTIAL, &swe::program::SHALLOW_WATER];

fn main() {
    let models = vpm_driver::Models(MODELS);
    // Run on a worker of a rayon pool (sized by RAYON_NUM_THREADS, default: all cores), so
    // the particle passes fork their parallel regions from inside the pool (work stealing)
    // instead of injecting them from an outside thread that then blocks on each one.
    let code = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| vpm_driver::main(models)),
        Err(_) => vpm_driver::main(models),
    };
    std::process::exit(code);
}
