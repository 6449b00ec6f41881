//! `cargo run --release` and `./test` share one build (issue #22).
//!
//! Cargo compiles a crate again whenever the feature list it is built with changes.
//! `cargo test --workspace` (what `./test` runs) resolves the features of every member
//! together: vpm-python's numpy and pyo3 add `cgemm` to matrixmultiply and `extra-traits` to
//! syn, and a member's `default` feature is turned on by selecting it. `cargo run --release`
//! resolves vpm-cli alone. Where the two disagree on a crate, that crate and everything above it
//! are compiled again at each switch (≈ 2–3 min on 2 cores). This test asks cargo for both
//! resolutions and requires one feature list per crate.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// `package -> features` as `cargo tree` resolves them with `args`.
fn resolve(args: &[&str]) -> BTreeMap<String, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace root");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(root)
        .args(["tree", "--offline", "--locked", "--prefix", "none", "-f", "{p}|{f}"])
        .args(args)
        .output()
        .expect("cargo runs");
    assert!(out.status.success(), "cargo tree {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .expect("UTF-8")
        .lines()
        .filter_map(|l| {
            let l = l.replace(" (*)", "").replace(" (proc-macro)", "");
            let (p, f) = l.split_once('|')?;
            Some((p.trim().to_string(), f.trim().to_string()))
        })
        .collect()
}

#[test]
fn cargo_run_and_the_test_build_resolve_the_same_features() {
    let run = resolve(&["-p", "vpm-cli", "-e", "no-dev"]);
    let test = resolve(&["--workspace"]);
    assert!(run.len() > 50, "cargo tree listed {} packages", run.len());
    let differ: Vec<String> = run
        .iter()
        .filter_map(|(p, f)| {
            let g = test.get(p)?;
            (g != f).then(|| format!("{p}: [{f}] for cargo run, [{g}] for cargo test --workspace"))
        })
        .collect();
    assert!(differ.is_empty(), "each is compiled again at every switch:\n{}", differ.join("\n"));
}
