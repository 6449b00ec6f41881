//! `vpm`: the command-line program of the vpm framework and its EPDiff-H¹ plugin.
//! Run `vpm --help`, or `cargo run --release` for the demo.

mod cli;

fn main() {
    std::process::exit(cli::main());
}
