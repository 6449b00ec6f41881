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

/// The hostile classes of issue #22, a few cases each: paths, special files inside run
/// folders, simultaneous starts, forged checkpoints, environment variables.
#[test]
fn hostile_paths_files_starts_checkpoints_and_environments_never_panic_hang_or_lose_data() {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_vpm"));
    let dir = fuzz_gen::scratch("ci-hostile");
    let tallies = fuzz_gen::hostile_campaign(bin, &dir, 2026, 8, Duration::from_secs(60));
    let mut findings = Vec::new();
    for (t, name) in tallies.iter().zip(fuzz_gen::CLASSES) {
        eprintln!("{}", t.summary_class(name));
        assert_eq!(t.cases, 8, "{name}");
        findings.extend(t.findings.iter().map(|f| (name, f)));
    }
    assert!(findings.is_empty(), "findings (folders kept in {}): {findings:#?}", dir.display());
    let _ = std::fs::remove_dir_all(&dir);
}
