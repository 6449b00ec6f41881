//! A bounded mutation fuzz of the scene parser and the NPY reader through the real binary
//! (the long campaign is `cargo run --release -p vpm-cli --example fuzz`): 0 panics, 0
//! signals, 0 hangs, and every exit-0 run's outputs finite and inside the box.

mod fuzz_gen;

use std::time::Duration;

#[test]
fn mutated_scenes_and_npy_files_never_panic_hang_or_give_bad_outputs() {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_vpm"));
    let dir = fuzz_gen::scratch("ci");
    let lim = fuzz_gen::Limits {
        check: Duration::from_secs(30),
        run: Duration::from_secs(90),
        max_particle_steps: 2e5,
    };
    let (scenes, npy) = fuzz_gen::campaign(bin, &dir, 2026, 300, 100, &lim);
    eprintln!("{}\n{}", scenes.summary("scenes"), npy.summary("npy files"));
    let findings: Vec<_> = scenes.findings.iter().chain(&npy.findings).collect();
    assert!(findings.is_empty(), "fuzz findings (folders kept in {}): {findings:#?}", dir.display());
    // The generator reaches every outcome: valid scenes, refusals and runs.
    assert!(scenes.checked_ok > 10 && scenes.refused > 100 && scenes.runs_ok > 10, "{scenes:?}");
    assert!(npy.refused > 10 && npy.runs_ok > 5, "{npy:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
