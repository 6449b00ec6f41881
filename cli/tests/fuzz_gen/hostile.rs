//! The hostile classes beyond scene text and NPY files (issue #22), each case run through the
//! real binary and checked for more than its exit:
//!
//! - **paths**: scene and output paths with spaces, non-UTF-8 bytes, 255-byte and over-long
//!   names, `..`, a file where a folder should be, a link to a folder, a dangling link, the
//!   scene's own folder as the output;
//! - **special files** inside a finished run folder: a FIFO, a link to `/dev/zero`, to a
//!   folder or a file outside the run, a dangling link, a folder, an empty, truncated or
//!   random file in place of `run.json`, `manifest.txt`, `scene.toml`, `diagnostics.csv`,
//!   the newest checkpoint, the lock or a sub-folder; then `run`, `resume` or `plot`;
//! - **simultaneous starts**: two to four `run`, `resume` and `plot` of one folder at once;
//! - **forged checkpoints**: bytes flipped, header words replaced with the checksum made
//!   valid again, truncated, extended, another scene's checkpoint; then `resume` to a later
//!   end;
//! - **environment variables**: `RAYON_NUM_THREADS`, `RUST_MIN_STACK`, `HOME`, `TMPDIR`,
//!   `LC_ALL`, `COLUMNS`, `TERM` set to hostile values or removed.
//!
//! Beyond the outcome (no panic, signal, hang or odd exit), every case checks that nothing of
//! the user's changed (a file in the scene's folder, a file in a run sub-folder, a folder
//! outside the run that links point to) and that an exit-0 run left whole outputs: final
//! arrays finite and inside the box, `diagnostics.csv` with one header and its steps
//! increasing to the end.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::damage::{damage, forge, hostile_path, USER_FILE};
use super::{check_outputs, start, Outcome, Rng, Tally, BASES};

/// The run every class starts from: 1D EPDiff, 20 steps, a checkpoint every 5.
fn base_scene() -> String {
    BASES[0].replace("[output]\n", "[output]\ncheckpoint_every = 5\n")
}
const STEPS: u64 = 20;
const EVERY: u64 = 5;
const LENGTH: f64 = 10.0;

/// One process: its arguments (OS strings: paths need not be UTF-8) and environment.
struct Call {
    args: Vec<OsString>,
    env: Vec<(OsString, Option<OsString>)>,
}

impl Call {
    fn new(args: &[&std::ffi::OsStr]) -> Self {
        Self { args: args.iter().map(|a| a.to_os_string()).collect(), env: Vec::new() }
    }
}

/// `vpm run scene.toml --out out -q`: the base run, or a fresh run into it.
fn fresh_run() -> Call {
    Call::new(&["run", "scene.toml", "--out", "out", "-q"].map(std::ffi::OsStr::new))
}

/// Run `calls` at once in `cwd`; their outcomes, stdout and stderr.
fn run_all(bin: &Path, cwd: &Path, calls: &[Call], limit: Duration) -> Vec<(Outcome, String, String)> {
    let started: Vec<_> = calls
        .iter()
        .enumerate()
        .map(|(k, c)| start(bin, &c.args, cwd, &c.env, &format!("call{k}")))
        .collect();
    started
        .into_iter()
        .map(|s| match s {
            Ok(s) => s.finish(limit),
            Err(e) => (Outcome::OddExit(-1), String::new(), e),
        })
        .collect()
}

/// A finished run folder's logs: `diagnostics.csv` has one header and rows whose steps
/// increase by `EVERY` from 0 to `steps`.
fn check_log(out: &Path, steps: u64) -> Result<(), String> {
    let csv =
        std::fs::read_to_string(out.join("diagnostics.csv")).map_err(|e| format!("diagnostics.csv: {e}"))?;
    let mut lines = csv.lines();
    let header = lines.next().unwrap_or("");
    if !header.starts_with("step,t,") {
        return Err(format!("diagnostics.csv header {header:?}"));
    }
    let rows: Vec<u64> =
        lines.map(|l| l.split(',').next().unwrap_or("").parse().unwrap_or(u64::MAX)).collect();
    let want: Vec<u64> = (0..=steps / EVERY).map(|k| k * EVERY).collect();
    if rows != want {
        return Err(format!("diagnostics.csv steps {rows:?}, expected {want:?}"));
    }
    check_outputs(out, &[LENGTH])
}

/// A fresh case folder with the base scene and a file of the user's beside it.
fn case_dir(dir: &Path, class: &str, case: usize) -> PathBuf {
    let c = dir.join(format!("{class}{case}"));
    let _ = std::fs::remove_dir_all(&c);
    std::fs::create_dir_all(&c).expect("case folder");
    std::fs::write(c.join("scene.toml"), base_scene()).expect("scene");
    std::fs::write(c.join("keep.txt"), USER_FILE).expect("user file");
    c
}

/// The user's files that must not change.
fn user_files_intact(files: &[PathBuf]) -> Result<(), String> {
    for f in files {
        match std::fs::read(f) {
            Ok(b) if b == USER_FILE => {}
            Ok(_) => return Err(format!("{}: the user's file was changed", f.display())),
            Err(e) => return Err(format!("{}: the user's file is gone ({e})", f.display())),
        }
    }
    Ok(())
}

/// Record one case: outcomes first, then `check` (the folder's invariants).
fn record(
    tally: &mut Tally,
    case: usize,
    what: &str,
    results: &[(Outcome, String, String)],
    check: impl FnOnce(&[(Outcome, String, String)]) -> Result<(), String>,
) -> bool {
    tally.cases += 1;
    tally.runs += results.len();
    for (o, _, err) in results {
        match o {
            Outcome::Fine(0) => tally.runs_ok += 1,
            Outcome::Fine(_) => tally.runs_failed_typed += 1,
            o => {
                tally.findings.push((
                    case,
                    format!("{what}: {}", err.lines().next().unwrap_or("")),
                    o.clone(),
                ));
                return false;
            }
        }
    }
    if let Err(e) = check(results) {
        tally.findings.push((case, format!("{what}: {e}"), Outcome::BadOutput(e)));
        return false;
    }
    true
}

/// A finished base run in `c/out` (the start of the folder classes).
fn base_run(bin: &Path, c: &Path, limit: Duration) -> Result<PathBuf, String> {
    let r = run_all(bin, c, &[fresh_run()], limit);
    match &r[0] {
        (Outcome::Fine(0), _, _) => Ok(c.join("out")),
        (o, _, e) => Err(format!("the base run: {o:?} {e}")),
    }
}

/// [`base_run`], or `None` with its failure recorded as a finding of `case`.
fn base_run_or_record(
    bin: &Path,
    c: &Path,
    limit: Duration,
    case: usize,
    tally: &mut Tally,
) -> Option<PathBuf> {
    base_run(bin, c, limit).map_err(|e| tally.findings.push((case, e.clone(), Outcome::BadOutput(e)))).ok()
}

/// Paths: a run with a hostile scene path and a hostile output path.
fn paths_case(bin: &Path, dir: &Path, rng: &mut Rng, case: usize, limit: Duration, tally: &mut Tally) {
    let c = case_dir(dir, "paths", case);
    let scene = if rng.chance(0.5) {
        let p = hostile_path(rng, &c, "scene");
        let target = c.join(&p);
        if let Some(parent) = target.parent() {
            let _ = std::fs::create_dir_all(parent);
        }
        let _ = std::fs::write(&target, base_scene());
        p
    } else {
        OsString::from("scene.toml")
    };
    let out = hostile_path(rng, &c, "out");
    let scene_text = std::fs::read(c.join(&scene)).ok();
    let call =
        Call::new(&["run".as_ref(), scene.as_os_str(), "--out".as_ref(), out.as_os_str(), "-q".as_ref()]);
    let results = run_all(bin, &c, &[call], limit);
    let out_dir = c.join(&out);
    let ok = record(tally, case, &format!("paths {scene:?} --out {out:?}"), &results, |r| {
        user_files_intact(&[c.join("keep.txt")])?;
        if std::fs::read(c.join(&scene)).ok() != scene_text {
            return Err("the scene file changed".into());
        }
        if r[0].0 == Outcome::Fine(0) {
            check_log(&out_dir, STEPS)?;
        }
        Ok(())
    });
    if ok {
        let _ = std::fs::remove_dir_all(&c);
    }
}

/// The newest checkpoint file of a run folder.
fn newest_checkpoint(out: &Path) -> Option<PathBuf> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "bin"))
        .collect();
    names.sort();
    names.pop()
}

/// The three commands that open a run folder.
fn folder_call(rng: &mut Rng) -> (Call, &'static str) {
    match rng.below(4) {
        0 => (fresh_run(), "run"),
        1 => (Call::new(&["resume".as_ref(), "out".as_ref(), "-q".as_ref()]), "resume"),
        2 => (
            Call::new(&[
                "resume".as_ref(),
                "out".as_ref(),
                "-q".as_ref(),
                "--set".as_ref(),
                "time.steps=30".as_ref(),
            ]),
            "resume to 30",
        ),
        _ => (Call::new(&["plot".as_ref(), "out".as_ref()]), "plot"),
    }
}

/// Special files: one entry of a finished run replaced, then a command on the folder.
fn special_case(bin: &Path, dir: &Path, rng: &mut Rng, case: usize, limit: Duration, tally: &mut Tally) {
    let c = case_dir(dir, "special", case);
    let Some(out) = base_run_or_record(bin, &c, limit, case, tally) else { return };
    let victim = c.join("victim");
    std::fs::create_dir_all(&victim).expect("victim folder");
    std::fs::write(victim.join("keep.txt"), USER_FILE).expect("victim file");
    let mine = out.join("final/mine.txt");
    std::fs::write(&mine, USER_FILE).expect("user file in final/");
    let entries = [
        "run.json",
        "manifest.txt",
        "scene.toml",
        "diagnostics.csv",
        "CKPT",
        ".vpm.lock",
        "final",
        "snapshots",
        "plots",
        "checkpoints",
    ];
    let entry = *rng.pick(&entries);
    let target = match entry {
        "CKPT" => newest_checkpoint(&out).unwrap_or_else(|| out.join("checkpoints/ckpt_000020.bin")),
        e => out.join(e),
    };
    let how = damage(rng, &target, &victim);
    let (call, what) = folder_call(rng);
    let results = run_all(bin, &c, &[call], limit);
    let mut keep = vec![c.join("keep.txt"), victim.join("keep.txt")];
    if entry != "final" {
        keep.push(mine);
    }
    let ok = record(tally, case, &format!("{entry} as {how}, then {what}"), &results, |r| {
        user_files_intact(&keep)?;
        let names: Vec<_> = std::fs::read_dir(&victim).map_err(|e| e.to_string())?.flatten().collect();
        if names.len() != 1 {
            return Err(format!("the folder outside the run now holds {} entries", names.len()));
        }
        if r[0].0 == Outcome::Fine(0) && what != "plot" {
            check_log(&out, if what == "resume to 30" { 30 } else { STEPS })?;
        }
        Ok(())
    });
    if ok {
        let _ = std::fs::remove_dir_all(&c);
    }
}

/// Simultaneous starts: two to four commands on one folder at once (fresh or finished).
fn simultaneous_case(bin: &Path, dir: &Path, rng: &mut Rng, case: usize, limit: Duration, tally: &mut Tally) {
    let c = case_dir(dir, "together", case);
    let finished = rng.chance(0.5);
    if finished && base_run_or_record(bin, &c, limit, case, tally).is_none() {
        return;
    }
    let n = 2 + rng.below(3);
    let (calls, names): (Vec<Call>, Vec<&str>) =
        (0..n).map(|_| if finished { folder_call(rng) } else { (fresh_run(), "run") }).unzip();
    let results = run_all(bin, &c, &calls, limit);
    let out = c.join("out");
    let ok = record(tally, case, &format!("at once: {names:?}"), &results, |r| {
        user_files_intact(&[c.join("keep.txt")])?;
        let extended = names.iter().zip(r).any(|(n, r)| *n == "resume to 30" && r.0 == Outcome::Fine(0));
        if r.iter().any(|x| x.0 == Outcome::Fine(0)) && out.join("diagnostics.csv").exists() {
            let record = std::fs::read_to_string(out.join("run.json")).unwrap_or_default();
            if record.contains("\"finished\"") {
                check_log(&out, if extended { 30 } else { STEPS })?;
            }
        }
        Ok(())
    });
    if ok {
        let _ = std::fs::remove_dir_all(&c);
    }
}

/// Forged checkpoints: the newest (or an older) checkpoint forged, then resume to step 30.
fn forged_case(
    bin: &Path,
    dir: &Path,
    rng: &mut Rng,
    case: usize,
    limit: Duration,
    tally: &mut Tally,
    other: &[u8],
) {
    let c = case_dir(dir, "forged", case);
    let Some(out) = base_run_or_record(bin, &c, limit, case, tally) else { return };
    let mut all: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    all.sort();
    let Some(target) = (if rng.chance(0.7) { all.last() } else { all.first() }).cloned() else {
        tally.findings.push((case, "no checkpoint".into(), Outcome::BadOutput(String::new())));
        return;
    };
    let mut b = std::fs::read(&target).unwrap_or_default();
    let how = forge(rng, &mut b, other);
    std::fs::write(&target, &b).expect("forged checkpoint");
    let call = Call::new(&[
        "resume".as_ref(),
        "out".as_ref(),
        "-q".as_ref(),
        "--set".as_ref(),
        "time.steps=30".as_ref(),
    ]);
    let results = run_all(bin, &c, &[call], limit);
    let ok = record(tally, case, &format!("checkpoint {}: {how}", target.display()), &results, |r| {
        user_files_intact(&[c.join("keep.txt")])?;
        if r[0].0 == Outcome::Fine(0) {
            check_log(&out, 30)?;
        }
        Ok(())
    });
    if ok {
        let _ = std::fs::remove_dir_all(&c);
    }
}

/// Environment variables: hostile values (or none) for the variables vpm and its runtime read.
fn environment_case(bin: &Path, dir: &Path, rng: &mut Rng, case: usize, limit: Duration, tally: &mut Tally) {
    let c = case_dir(dir, "env", case);
    let vars: [(&str, &[&[u8]]); 7] = [
        (
            "RAYON_NUM_THREADS",
            &[
                b"",
                b"0",
                b"1",
                b"3",
                b"-1",
                b"abc",
                b"1e3",
                b"99999",
                b"1024",
                b" 2 ",
                b"\xff",
                b"18446744073709551617",
            ],
        ),
        ("RUST_MIN_STACK", &[b"1", b"0", b"4096", b"-5", b"huge", b"99999999999999999999"]),
        ("HOME", &[b"", b"/nonexistent", b"\xff"]),
        ("TMPDIR", &[b"/nonexistent", b"", b"/dev/null"]),
        ("LC_ALL", &[b"C", b"tr_TR.UTF-8", b"\xff\xfe", b"POSIX"]),
        ("COLUMNS", &[b"0", b"-1", b"100000000", b"x"]),
        ("TERM", &[b"dumb", b"", b"xterm-256color"]),
    ];
    let mut env = Vec::new();
    for (k, values) in &vars {
        if rng.chance(0.5) {
            let v = if rng.chance(0.15) { None } else { Some(OsString::from_vec(rng.pick(values).to_vec())) };
            env.push((OsString::from(k), v));
        }
    }
    let (mut call, what) = match rng.below(4) {
        0 => (Call::new(&["check".as_ref(), "scene.toml".as_ref()]), "check"),
        1 => (Call::new(&["list".as_ref()]), "list"),
        _ => (Call::new(&["run".as_ref(), "scene.toml".as_ref(), "--out".as_ref(), "out".as_ref()]), "run"),
    };
    call.env = env.clone();
    let results = run_all(bin, &c, &[call], limit);
    let shown: Vec<String> = env.iter().map(|(k, v)| format!("{}={:?}", k.to_string_lossy(), v)).collect();
    let ok = record(tally, case, &format!("{what} with {}", shown.join(" ")), &results, |r| {
        user_files_intact(&[c.join("keep.txt")])?;
        if r[0].0 == Outcome::Fine(0) && what == "run" {
            check_log(&c.join("out"), STEPS)?;
        }
        Ok(())
    });
    if ok {
        let _ = std::fs::remove_dir_all(&c);
    }
}

/// The names of the classes, in the order [`hostile_campaign`] tallies them.
pub const CLASSES: [&str; 5] =
    ["paths", "special files", "simultaneous starts", "forged checkpoints", "environment"];

/// `per_class` cases of each class (seed `seed`) in `dir`, each process limited to `limit`.
pub fn hostile_campaign(bin: &Path, dir: &Path, seed: u64, per_class: usize, limit: Duration) -> Vec<Tally> {
    let mut rng = Rng::new(seed ^ 0x22);
    let mut tallies: Vec<Tally> = CLASSES.iter().map(|_| Tally::default()).collect();
    // Another scene's checkpoint (a different scene hash), for the forgeries.
    let other_dir = dir.join("other");
    let _ = std::fs::create_dir_all(&other_dir);
    let _ = std::fs::write(other_dir.join("scene.toml"), base_scene().replace("steps = 20", "steps = 25"));
    let other = base_run(bin, &other_dir, limit)
        .ok()
        .and_then(|o| newest_checkpoint(&o))
        .and_then(|p| std::fs::read(p).ok())
        .unwrap_or_default();
    for case in 0..per_class {
        paths_case(bin, dir, &mut rng, case, limit, &mut tallies[0]);
        special_case(bin, dir, &mut rng, case, limit, &mut tallies[1]);
        simultaneous_case(bin, dir, &mut rng, case, limit, &mut tallies[2]);
        forged_case(bin, dir, &mut rng, case, limit, &mut tallies[3], &other);
        environment_case(bin, dir, &mut rng, case, limit, &mut tallies[4]);
    }
    let _ = std::fs::remove_dir_all(&other_dir);
    tallies
}
