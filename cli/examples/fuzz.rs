//! The mutation-fuzz campaign of issue #14: hostile scenes and damaged NPY particle files
//! through the real `vpm` binary, with a fixed seed.
//!
//! ```sh
//! cargo build --release -p vpm-cli
//! cargo run --release -p vpm-cli --example fuzz -- [N_SCENES] [N_NPY] [SEED] [BIN] [PER_CLASS]
//! ```
//! Defaults: 10 000 scenes, 1 000 NPY sets, seed 14, `target/release/vpm`, and 200 cases of
//! each hostile class of issue #22 (paths, special files in run folders, simultaneous starts,
//! forged checkpoints, environment variables). Prints the tallies and every finding (case
//! number, outcome, message); the folders of findings are kept under the printed scratch
//! folder. Exit 1 when there is any finding.

#[path = "../tests/fuzz_gen/mod.rs"]
mod fuzz_gen;

use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().is_some_and(|a| a == "bases") {
        // Write the unmutated base scenes to the current folder (to check them by hand).
        for (i, b) in fuzz_gen::BASES.iter().enumerate() {
            let _ = std::fs::write(format!("base{i}.toml"), b);
        }
        return;
    }
    let num = |i: usize, d: u64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (n_scenes, n_npy, seed) = (num(0, 10_000) as usize, num(1, 1_000) as usize, num(2, 14));
    let per_class = num(4, 200) as usize;
    let bin = std::path::PathBuf::from(args.get(3).cloned().unwrap_or_else(|| "target/release/vpm".into()));
    let bin = match bin.canonicalize() {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{}: {e} (build it first: cargo build --release -p vpm-cli)", bin.display());
            std::process::exit(2);
        }
    };
    let dir = fuzz_gen::scratch("campaign");
    let lim = fuzz_gen::Limits {
        check: Duration::from_secs(20),
        run: Duration::from_secs(60),
        max_particle_steps: 2e6,
    };
    println!(
        "fuzz: {n_scenes} scenes, {n_npy} NPY sets, seed {seed}, binary {}, memory limit {} MiB, scratch {}",
        bin.display(),
        fuzz_gen::MEMORY_LIMIT_KIB / 1024,
        dir.display()
    );
    let start = Instant::now();
    let (scenes, npy) = fuzz_gen::campaign(&bin, &dir, seed, n_scenes, n_npy, &lim);
    println!("{}", scenes.summary("scenes"));
    println!("{}", npy.summary("npy files"));
    println!("wall time {:.0} s", start.elapsed().as_secs_f64());
    let hostile = fuzz_gen::hostile_campaign(&bin, &dir, seed, per_class, Duration::from_secs(60));
    for (t, name) in hostile.iter().zip(fuzz_gen::CLASSES) {
        println!("{}", t.summary_class(name));
    }
    println!("wall time {:.0} s", start.elapsed().as_secs_f64());
    let findings: Vec<_> =
        scenes.findings.iter().chain(&npy.findings).chain(hostile.iter().flat_map(|t| &t.findings)).collect();
    for (case, msg, outcome) in &findings {
        println!("finding case {case}: {outcome:?}: {}", msg.lines().next().unwrap_or(""));
    }
    if !findings.is_empty() {
        std::process::exit(1);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
