//! A mutation fuzzer for the `vpm` program: hostile scenes and damaged NPY files, run through
//! the real binary, each outcome classified.
//!
//! Shared by the bounded CI test (`cli/tests/cli_fuzz.rs`) and the long campaign
//! (`cargo run --release -p vpm-cli --example fuzz -- N_SCENES N_NPY`). The hostile classes
//! beyond scene text and NPY files (paths, special files in run folders, simultaneous
//! starts, forged checkpoints, environment variables) are in [`hostile`]. Everything is driven
//! by a fixed-seed SplitMix64, so a finding is reproduced by its case number.
//!
//! Outcomes that are findings: a panic (exit 101 or "panicked" on stderr), a signal (no exit
//! code, e.g. SIGSEGV or SIGABRT from a failed allocation under the memory limit), a hang
//! (`check` or a run whose cost estimate is small passing its time limit), an exit code other
//! than 0, 2 (bad input) and 3 (solver or numerical failure), and an exit-0 run whose
//! `final/q.npy` lies outside the box `[0, L)` or whose final arrays or diagnostics hold a
//! non-finite number.
#![allow(dead_code)]

mod damage;
mod hostile;
mod mutate;
mod outcome;

#[allow(unused_imports)]
pub use hostile::{hostile_campaign, CLASSES};
pub use mutate::*;
pub use outcome::*;

use std::path::{Path, PathBuf};
use std::time::Duration;

/// The tally of a campaign.
#[derive(Debug, Default)]
pub struct Tally {
    pub cases: usize,
    pub checked_ok: usize,
    pub refused: usize,
    pub runs: usize,
    pub runs_ok: usize,
    pub runs_failed_typed: usize,
    pub findings: Vec<(usize, String, Outcome)>,
}

impl Tally {
    pub fn summary(&self, what: &str) -> String {
        format!(
            "{what}: {} cases; check: {} valid, {} refused (exit 2); run: {} started, {} exit 0 with checked outputs, {} typed failures (exit 2/3); findings: {}",
            self.cases,
            self.checked_ok,
            self.refused,
            self.runs,
            self.runs_ok,
            self.runs_failed_typed,
            self.findings.len()
        )
    }
}

impl Tally {
    /// The line of a hostile class (its cases run commands, not `check`).
    pub fn summary_class(&self, what: &str) -> String {
        format!(
            "{what}: {} cases, {} processes: {} exit 0 with checked outputs, {} typed refusals or failures (exit 2/3); findings: {}",
            self.cases,
            self.runs,
            self.runs_ok,
            self.runs_failed_typed,
            self.findings.len()
        )
    }
}

/// Limits of one case.
pub struct Limits {
    pub check: Duration,
    pub run: Duration,
    /// Runs only when `check`'s particle-steps estimate is at most this (so that a time-out
    /// is a hang, not a legitimately long run).
    pub max_particle_steps: f64,
}

/// One case: write the scene (and its particle files), `check` it, and `run` it when valid
/// and small. Adds the outcome to `tally`.
pub fn one_case(
    bin: &Path,
    dir: &Path,
    case: usize,
    scene: &str,
    files: Option<&[Vec<u8>; 3]>,
    lim: &Limits,
    tally: &mut Tally,
) {
    let cdir = dir.join(format!("case{case}"));
    let _ = std::fs::remove_dir_all(&cdir);
    std::fs::create_dir_all(&cdir).expect("case folder");
    let mut text = scene.to_owned();
    if let Some(f) = files {
        for (k, name) in ["q.npy", "p.npy", "m.npy"].iter().enumerate() {
            std::fs::write(cdir.join(name), &f[k]).expect("write npy");
        }
        text = text.replace("{Q}", "q.npy").replace("{P}", "p.npy").replace("{M}", "m.npy");
    }
    std::fs::write(cdir.join("scene.toml"), &text).expect("write scene");
    tally.cases += 1;
    let (outcome, echo, err) = run_limited(bin, &["check", "scene.toml"], &cdir, lim.check);
    match outcome {
        Outcome::Fine(0) => tally.checked_ok += 1,
        Outcome::Fine(_) => {
            tally.refused += 1;
            let _ = std::fs::remove_dir_all(&cdir);
            return;
        }
        o => {
            tally.findings.push((case, format!("check: {err}"), o));
            return;
        }
    }
    let small = particle_steps(&echo).is_some_and(|c| c <= lim.max_particle_steps);
    if small {
        tally.runs += 1;
        let (outcome, _, err) =
            run_limited(bin, &["run", "scene.toml", "--out", "out", "--quiet"], &cdir, lim.run);
        match outcome {
            Outcome::Fine(0) => match lengths(&echo).map(|l| check_outputs(&cdir.join("out"), &l)) {
                Some(Ok(())) => tally.runs_ok += 1,
                Some(Err(e)) => tally.findings.push((case, e.clone(), Outcome::BadOutput(e))),
                None => tally.findings.push((
                    case,
                    "no domain.length in check output".into(),
                    Outcome::BadOutput(String::new()),
                )),
            },
            Outcome::Fine(_) => tally.runs_failed_typed += 1,
            o => tally.findings.push((case, format!("run: {err}"), o)),
        }
    }
    if !tally.findings.last().is_some_and(|f| f.0 == case) {
        let _ = std::fs::remove_dir_all(&cdir);
    }
}

/// A campaign of `n_scenes` mutated scenes and `n_npy` damaged particle-file sets, seed
/// `seed`, in `dir`.
pub fn campaign(
    bin: &Path,
    dir: &Path,
    seed: u64,
    n_scenes: usize,
    n_npy: usize,
    lim: &Limits,
) -> (Tally, Tally) {
    let mut rng = Rng::new(seed);
    let mut scenes = Tally::default();
    for case in 0..n_scenes {
        let base = BASES[case % (BASES.len() - 1)];
        let s = mutate_scene(&mut rng, base);
        one_case(bin, dir, case, &s, None, lim, &mut scenes);
    }
    let mut npy = Tally::default();
    let file_base = BASES[BASES.len() - 1];
    for case in 0..n_npy {
        let files = mutate_npy(&mut rng);
        let s = if rng.chance(0.2) { mutate_scene(&mut rng, file_base) } else { file_base.to_owned() };
        one_case(bin, dir, n_scenes + case, &s, Some(&files), lim, &mut npy);
    }
    (scenes, npy)
}

/// A scratch folder for a campaign.
pub fn scratch(tag: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("vpm-fuzz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).expect("scratch folder");
    p
}
