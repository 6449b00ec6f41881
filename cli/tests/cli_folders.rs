//! The run folder is the user's: one process at a time (a lock naming the holder), a folder
//! counts as a run only by vpm's own marker, a re-run removes only vpm's files, `resume`
//! recreates deleted sub-folders and reports a fallback to an older checkpoint, and time
//! is t = n·Δt to the last digit.

mod cli_support;
use cli_support::*;
use std::process::{Command, Stdio};

fn scene_path(t: &Tmp, steps: usize) -> std::path::PathBuf {
    t.write("scene.toml", &SCENE_1D.replace("steps = 20", &format!("steps = {steps}")))
}

#[test]
fn a_second_process_on_the_same_folder_is_refused_naming_the_holder() {
    let t = Tmp::new("lock");
    let sp = scene_path(&t, 200_000);
    let out = t.path("out");
    let mut first = Command::new(BIN)
        .args(["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first run to hold the lock.
    let lock = out.join(".vpm.lock");
    for _ in 0..200 {
        if lock.exists() && std::fs::read_to_string(&lock).is_ok_and(|s| s.contains(' ')) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(lock.exists(), "the first run never took the lock");
    for args in [
        vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"],
        vec!["resume", out.to_str().unwrap(), "--quiet"],
        vec!["plot", out.to_str().unwrap()],
    ] {
        let o = vpm(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("in use by vpm process {}", first.id())), "{args:?}: {err}");
    }
    first.kill().unwrap(); // SIGKILL: the lock stays behind, stale
    first.wait().unwrap();
    assert!(lock.exists());
    // A stale lock (its process is gone) is taken over, and released.
    ok(&vpm(&["plot", out.to_str().unwrap()]));
    assert!(!lock.exists());
}

#[test]
fn only_vpm_run_folders_are_reused_and_only_vpm_files_removed() {
    let t = Tmp::new("marker");
    let sp = scene_path(&t, 20);
    // A folder of the user's with a scene.toml and plots/ is not a run folder: refused, untouched.
    let user = t.path("user");
    std::fs::create_dir_all(user.join("plots")).unwrap();
    std::fs::write(user.join("scene.toml"), "title = \"mine\"\n").unwrap();
    std::fs::write(user.join("plots/figure.png"), b"user data").unwrap();
    let o = vpm(&["run", sp.to_str().unwrap(), "--out", user.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a vpm run folder"), "{}", stderr(&o));
    assert_eq!(std::fs::read(user.join("plots/figure.png")).unwrap(), b"user data");
    assert_eq!(std::fs::read_to_string(user.join("scene.toml")).unwrap(), "title = \"mine\"\n");

    // A vpm run folder is reused; the user's own files in it survive a re-run.
    let out = t.path("out");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    std::fs::write(out.join("notes.txt"), b"keep").unwrap();
    std::fs::write(out.join("snapshots/analysis.py"), b"keep").unwrap();
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"keep");
    assert_eq!(std::fs::read(out.join("snapshots/analysis.py")).unwrap(), b"keep");
    assert!(!out.join(".vpm.lock").exists(), "lock released");

    // A run killed before it wrote anything but its marker is still a run folder.
    let early = t.path("early");
    std::fs::create_dir_all(&early).unwrap();
    std::fs::write(early.join("run.json"), "{\n  \"program\": \"vpm\",\n  \"status\": \"starting\"\n}\n")
        .unwrap();
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", early.to_str().unwrap(), "--quiet"]));
}

/// The run-folder contract (README, "The run folder"): a fresh run removes exactly the files
/// the earlier run listed in `manifest.txt`, never a file of the user's (in vpm's own
/// sub-folders too), never through a symbolic link, and a refused run changes nothing.
#[test]
fn a_fresh_run_removes_only_the_files_the_earlier_run_listed() {
    let t = Tmp::new("contract");
    let long = scene_path(&t, 20);
    let short = t.write("short.toml", &SCENE_1D.replace("steps = 20", "steps = 5"));
    let out = t.path("out");
    let o = out.to_str().unwrap();
    ok(&vpm(&["run", long.to_str().unwrap(), "--out", o, "--quiet"]));
    let manifest = std::fs::read_to_string(out.join("manifest.txt")).unwrap();
    let listed: Vec<&str> = manifest.lines().collect();
    assert!(listed.contains(&"final/q.npy") && listed.contains(&"diagnostics.csv"), "{manifest}");
    // Every file vpm wrote is listed (the manifest itself, run.json and the lock aside).
    for f in files_under(&out) {
        assert!(f == "manifest.txt" || f == "run.json" || listed.contains(&f.as_str()), "{f} not listed");
    }
    let late = listed.iter().copied().rfind(|f| f.starts_with("snapshots/")).unwrap().to_string();
    // A sub-folder replaced by a link to the user's folder: nothing behind it is removed.
    let theirs = t.path("theirs");
    std::fs::create_dir_all(&theirs).unwrap();
    std::fs::write(theirs.join("measurements.npy"), b"mine").unwrap();
    std::fs::write(theirs.join("ckpt_999999999.bin"), b"mine").unwrap();
    // Named like a checkpoint the rotation would drop (it keeps the two newest).
    std::fs::write(theirs.join("ckpt_000001.bin"), b"mine").unwrap();
    std::fs::rename(out.join("checkpoints"), t.path("old-checkpoints")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&theirs, out.join("checkpoints")).unwrap();
    // The user's own files, with names vpm's sub-folders might hold by pattern.
    let mine = [
        "final/my_analysis.npy",
        "snapshots/my_field.npy",
        "plots/annotated_by_hand.png",
        "checkpoints/ckpt_notes.bin",
    ];
    for f in mine {
        std::fs::create_dir_all(out.join(f).parent().unwrap()).unwrap();
        std::fs::write(out.join(f), b"mine").unwrap();
    }
    // vpm writes only into real sub-folders: the run is refused and nothing behind the link
    // is touched; with the folder back, the run removes only what the earlier run listed.
    let r = vpm(&["run", short.to_str().unwrap(), "--out", o, "--quiet"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("checkpoints is a symbolic link, not a folder"), "{}", stderr(&r));
    let notes = std::fs::read(theirs.join("ckpt_notes.bin")).unwrap();
    std::fs::remove_file(out.join("checkpoints")).unwrap();
    std::fs::rename(t.path("old-checkpoints"), out.join("checkpoints")).unwrap();
    std::fs::write(out.join("checkpoints/ckpt_notes.bin"), &notes).unwrap();
    // Named like a checkpoint the rotation would drop, but the user's (not listed).
    std::fs::write(out.join("checkpoints/ckpt_000001.bin"), b"mine").unwrap();
    ok(&vpm(&["run", short.to_str().unwrap(), "--out", o, "--quiet"]));
    assert_eq!(
        std::fs::read(out.join("checkpoints/ckpt_000001.bin")).unwrap(),
        b"mine",
        "rotation removed a user's file"
    );
    for f in mine {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), b"mine", "{f} was touched");
    }
    assert_eq!(std::fs::read(theirs.join("measurements.npy")).unwrap(), b"mine");
    assert_eq!(std::fs::read(theirs.join("ckpt_999999999.bin")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(theirs.join("ckpt_000001.bin")).unwrap(),
        b"mine",
        "rotation removed a user's file"
    );
    assert!(!out.join(&late).exists(), "the earlier run's {late} is left behind");

    // A run refused for a folder it cannot use changes nothing: `final` made a file.
    let before = files_under(&out);
    let status = std::fs::read_to_string(out.join("run.json")).unwrap();
    std::fs::rename(out.join("final"), t.path("final-away")).unwrap();
    std::fs::write(out.join("final"), b"not a folder").unwrap();
    let r = vpm(&["run", long.to_str().unwrap(), "--out", o, "--quiet"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("final is a file, not a folder") && stderr(&r).contains("nothing was changed"),
        "{}",
        stderr(&r)
    );
    let mut after = files_under(&out);
    after.retain(|f| f != "final");
    let mut expected = before.clone();
    expected.retain(|f| !f.starts_with("final/"));
    assert_eq!(after, expected);
    assert_eq!(std::fs::read_to_string(out.join("run.json")).unwrap(), status);

    // A run folder of a vpm before the manifest: refused, nothing removed.
    let old = t.path("old");
    std::fs::create_dir_all(old.join("final")).unwrap();
    std::fs::write(old.join("final/q.npy"), b"old").unwrap();
    let info = r#"{"program": "vpm", "status": "finished", "command_line": [], "steps": 5}"#;
    std::fs::write(old.join("run.json"), info).unwrap();
    let r = vpm(&["run", short.to_str().unwrap(), "--out", old.to_str().unwrap(), "--quiet"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("without a manifest.txt"), "{}", stderr(&r));
    assert_eq!(std::fs::read(old.join("final/q.npy")).unwrap(), b"old");
}

#[test]
fn resume_recreates_folders_and_reports_a_checkpoint_fallback() {
    let t = Tmp::new("resume-folders");
    let sp = t.write(
        "scene.toml",
        &SCENE_1D
            .replace("steps = 20", "steps = 40")
            .replace("every = 5", "every = 5\ncheckpoint_every = 10"),
    );
    let a = t.path("a");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", a.to_str().unwrap(), "--quiet"]));
    // A damaged newest checkpoint: the fallback to the older one is reported.
    let c = t.path("c");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", c.to_str().unwrap(), "--quiet"]));
    let ckpts = files_under(&c.join("checkpoints"));
    assert_eq!(ckpts.len(), 2, "{ckpts:?}");
    let newest = c.join("checkpoints").join(&ckpts[1]);
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0xff;
    std::fs::write(&newest, bytes).unwrap();
    std::fs::remove_dir_all(c.join("snapshots")).unwrap();
    std::fs::remove_dir_all(c.join("final")).unwrap();
    let o = vpm(&["resume", c.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming from the older checkpoint"), "{}", stderr(&o));
    // The folders were recreated and the run ends as the uninterrupted one.
    assert!(std::fs::read(c.join("final/q.npy")).unwrap() == std::fs::read(a.join("final/q.npy")).unwrap());
}

#[test]
fn time_is_n_times_dt_to_the_last_digit() {
    let t = Tmp::new("time");
    let sp = t.write(
        "scene.toml",
        &SCENE_1D
            .replace("steps = 20", "steps = 3000")
            .replace("dt = 0.05", "dt = 0.1")
            .replace("every = 5", "every = 1000"),
    );
    let out = t.path("out");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    for line in diag.lines().skip(1) {
        let mut cells = line.split(',');
        let n: u64 = cells.next().unwrap().parse().unwrap();
        let time: f64 = cells.next().unwrap().parse().unwrap();
        assert_eq!(time, n as f64 * 0.1, "step {n}: t = {time}");
    }
    // 3000 sums of 0.1 would give 299.99999999996…; the product is 300 exactly.
    assert!(diag.lines().last().unwrap().starts_with("3000,300,"), "{}", diag.lines().last().unwrap());
}

#[test]
fn positions_stay_in_the_box_with_their_image_counts() {
    let t = Tmp::new("wrap");
    let sp = t.write(
        "scene.toml",
        &SCENE_1D.replace("steps = 20", "steps = 1200").replace("every = 5", "every = 100"),
    );
    let out = t.path("out");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let q = npy_f64(&out.join("final/q.npy"));
    assert!(q.iter().all(|&x| (0.0..10.0).contains(&x)), "positions outside [0, 10)");
    let b = std::fs::read(out.join("final/images.npy")).unwrap();
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    let images: Vec<i64> =
        b[10 + hl..].chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(images.len(), q.len());
    // The emitted peakon travels ~0.5 per unit time for t = 60 on a box of 10: it wraps.
    let most = images.iter().copied().max().unwrap();
    assert!(most >= 2, "the leading particles should have wrapped at least twice: {most}");
    // Snapshots of every output step are in the box too.
    for f in files_under(&out.join("snapshots")) {
        if f.starts_with("q_") {
            assert!(
                npy_f64(&out.join("snapshots").join(&f)).iter().all(|&x| (0.0..10.0).contains(&x)),
                "{f}"
            );
        }
    }
}

/// Issue #22: SIGINT or SIGTERM during a run stops it as an interruption: a checkpoint,
/// `run.json` at "interrupted" with its end time, the lock released, a message, exit status
/// 128 + the signal; `resume` then continues from the checkpoint.
#[test]
fn a_signal_stops_a_run_with_a_checkpoint_a_record_and_the_lock_released() {
    let t = Tmp::new("signal");
    let sp = scene_path(&t, 200_000);
    for (sig, code, name) in [("-INT", 130, "SIGINT"), ("-TERM", 143, "SIGTERM")] {
        let out = t.path(&format!("out{sig}"));
        let child = Command::new(BIN)
            .args(["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait until the run is stepping (its diagnostics have rows beyond the header).
        let diag = out.join("diagnostics.csv");
        for _ in 0..500 {
            if std::fs::read_to_string(&diag).is_ok_and(|d| d.lines().count() > 3) {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let k = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(code), "{name}: {err}");
        assert!(
            err.contains(&format!("interrupted by {name}")) && err.contains("vpm resume continues"),
            "{err}"
        );
        let info = std::fs::read_to_string(out.join("run.json")).unwrap();
        assert!(info.contains("\"status\": \"interrupted\""), "{info}");
        assert!(!info.contains("\"end_time\": null"), "{info}");
        assert!(!out.join(".vpm.lock").exists(), "{name}: the lock is released");
        let ckpts = std::fs::read_dir(out.join("checkpoints")).unwrap().count();
        assert!(ckpts >= 1, "{name}: a checkpoint is written");
    }
}

#[test]
fn a_step_size_that_destroys_the_solution_fails_typed_never_panics_or_accepts() {
    // Iterates at 1e100 used to index outside the grid (panic) or be accepted at a
    // "round-off floor" of 1e28 (exit 0 with garbage). Issue #22: symplectic Euler B at
    // Δt = 1e100 then exited 0 with meaningless positions; a step that carries a particle
    // across half the box is now refused before the run (exit 2, naming time.dt), and a
    // step just inside that bound (8 here: max |u₀| = 0.566, half the box 5) fails typed.
    let t = Tmp::new("huge-dt");
    let sp = scene_path(&t, 3);
    for (scheme, solver) in
        [("stormer-verlet", "newton"), ("symplectic-euler-b", "fixed-point"), ("stormer-verlet", "auto")]
    {
        for dt in ["1e100", "8"] {
            let out = t.path(&format!("{scheme}-{solver}-{dt}"));
            let args = |cmd: &'static str| {
                let mut a = vec![cmd.to_string(), sp.to_str().unwrap().to_string()];
                if cmd == "run" {
                    a.extend(["--out".into(), out.to_str().unwrap().into(), "--quiet".into()]);
                }
                for s in [
                    format!("time.scheme={scheme}"),
                    format!("solver.kind={solver}"),
                    format!("time.dt={dt}"),
                ] {
                    a.extend(["--set".into(), s]);
                }
                a.extend(["--set".into(), "output.every=1".into()]);
                a
            };
            let run_args = args("run");
            let o = vpm(&run_args.iter().map(String::as_str).collect::<Vec<_>>());
            let err = stderr(&o);
            assert!(!err.contains("panicked"), "{scheme}/{solver}: {err}");
            assert!(!err.contains("0000000000"), "numbers in short form: {err}");
            if dt == "1e100" {
                assert_eq!(o.status.code(), Some(2), "{scheme}/{solver}: {err}");
                assert!(err.contains("time.dt = 1e100") && err.contains("more than half the box"), "{err}");
                let check_args = args("check");
                let c = vpm(&check_args.iter().map(String::as_str).collect::<Vec<_>>());
                assert_eq!(c.status.code(), Some(2), "check refuses what run refuses: {}", stderr(&c));
                continue;
            }
            assert_eq!(o.status.code(), Some(3), "{scheme}/{solver}: {err}");
            // The reason is recorded with the status, not on stderr alone.
            let info = std::fs::read_to_string(out.join("run.json")).unwrap();
            assert!(
                info.contains("\"status\": \"failed\"") && info.contains("\"error\": \"solver failure at"),
                "{info}"
            );
            let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
            let col = diag.lines().next().unwrap().split(',').position(|h| h == "residual").unwrap();
            assert!(diag.lines().count() >= 2, "{diag}");
            for line in diag.lines().skip(1) {
                let residual: f64 = line.split(',').nth(col).unwrap().parse().unwrap();
                // At most the round-off floor cap, 1e6 × tol (vpm::solver::FLOOR_CAP).
                assert!(residual <= 1e-6, "{scheme}/{solver}: a step was accepted at residual {residual}");
            }
        }
    }
}

/// Issue #22: an initial condition that overflows double precision, or masses below its
/// normal range, are the scene's fault: `check` and `run` refuse them (exit 2) naming the
/// keys, instead of `run` failing at the first step (exit 3) blaming the time step.
#[test]
fn an_initial_condition_out_of_double_precision_is_refused_naming_its_keys() {
    let t = Tmp::new("overflow");
    let sp = scene_path(&t, 3);
    let swe = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/swe-dam-break.toml");
    let cases: [(&std::path::Path, &[&str], &str); 4] = [
        (&sp, &["initial.momentum[0].amplitude=[1e200]"], "scale down initial.momentum[].amplitude"),
        (&swe, &["initial.density[0].amplitude=1e300"], "scale down initial.density[].amplitude"),
        (
            &swe,
            &["initial.density[0].amplitude=1e-310", "initial.density[1].amplitude=1e-310"],
            "below double precision's normal range",
        ),
        (&swe, &["initial.density[1].amplitude=1e300"], "the initial energy is inf"),
    ];
    for (k, (scene, sets, needle)) in cases.iter().enumerate() {
        for cmd in ["check", "run"] {
            let out = t.path(&format!("o{k}-{cmd}"));
            let mut a = vec![cmd, scene.to_str().unwrap()];
            if cmd == "run" {
                a.extend(["--out", out.to_str().unwrap(), "--quiet"]);
            }
            for s in sets.iter() {
                a.extend(["--set", s]);
            }
            let o = vpm(&a);
            assert_eq!(o.status.code(), Some(2), "{cmd} {sets:?}: {}", stderr(&o));
            assert!(stderr(&o).contains(needle), "{cmd} {sets:?}: {}", stderr(&o));
            assert!(!out.exists() || !out.join("diagnostics.csv").exists(), "nothing run");
        }
    }
}

/// Issue #22: special files inside a run folder, huge inputs and a huge thread count are
/// refused at once (exit 2, the file or variable named) instead of hanging or reading
/// gigabytes. Each command runs under a 60 s limit: a hang fails the test instead of hanging it.
#[test]
fn special_files_huge_files_and_huge_thread_counts_are_refused_without_hanging() {
    use std::os::unix::fs::symlink;
    let t = Tmp::new("special");
    let sp = scene_path(&t, 20);
    let bounded = |args: &[&str], env: Option<(&str, &str)>| {
        let mut c = Command::new("timeout");
        c.arg("60").arg(BIN).args(args);
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        c.output().unwrap()
    };
    // A finished run, then its run.json replaced by a FIFO, by a link to /dev/zero.
    let out = t.path("out");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let info = out.join("run.json");
    std::fs::remove_file(&info).unwrap();
    assert!(Command::new("mkfifo").arg(&info).status().unwrap().success());
    for args in [
        vec!["resume", out.to_str().unwrap()],
        vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap()],
    ] {
        let o = bounded(&args, None);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a vpm run folder"), "{args:?}: {}", stderr(&o));
    }
    std::fs::remove_file(&info).unwrap();
    symlink("/dev/zero", &info).unwrap();
    let o = bounded(&["resume", out.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A checkpoint that is a FIFO or a link to /dev/zero is unreadable, never read.
    let out2 = t.path("out2");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out2.to_str().unwrap(), "--quiet"]));
    let ckpts: Vec<_> =
        std::fs::read_dir(out2.join("checkpoints")).unwrap().flatten().map(|e| e.path()).collect();
    assert!(!ckpts.is_empty());
    for (k, c) in ckpts.iter().enumerate() {
        std::fs::remove_file(c).unwrap();
        if k % 2 == 0 {
            assert!(Command::new("mkfifo").arg(c).status().unwrap().success());
        } else {
            symlink("/dev/zero", c).unwrap();
        }
    }
    let o = bounded(&["resume", out2.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no readable checkpoint") && stderr(&o).contains("not a regular file"),
        "{}",
        stderr(&o)
    );
    // A 2 GiB sparse scene file is refused from its size.
    let big = t.path("big.toml");
    std::fs::File::create(&big).unwrap().set_len(2 << 30).unwrap();
    let o = bounded(&["check", big.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("2147483648 bytes"), "{}", stderr(&o));
    // RAYON_NUM_THREADS beyond the pool's bound, or not a number.
    for v in ["30000", "many"] {
        let o = bounded(&["list"], Some(("RAYON_NUM_THREADS", v)));
        assert_eq!(o.status.code(), Some(2), "{v}: {}", stderr(&o));
        assert!(stderr(&o).contains("RAYON_NUM_THREADS"), "{v}: {}", stderr(&o));
    }
    ok(&bounded(&["list"], Some(("RAYON_NUM_THREADS", "3"))));
}

/// Issue #22: a scene in a folder whose name is not UTF-8 runs (no panic on the argument),
/// and its relative NPY paths are found or refused by name, never silently replaced.
#[test]
fn paths_that_are_not_utf8_run_or_are_refused_by_name() {
    use std::ffi::OsStr;
    use std::os::unix::ffi::OsStrExt;
    let t = Tmp::new("non-utf8");
    let odd = t.path("").join(OsStr::from_bytes(b"sc\xffenes"));
    std::fs::create_dir_all(&odd).unwrap();
    let sp = odd.join("scene.toml");
    std::fs::write(&sp, SCENE_1D).unwrap();
    let out = odd.join(OsStr::from_bytes(b"out\xfe"));
    let o = Command::new(BIN).arg("run").arg(&sp).arg("--out").arg(&out).arg("--quiet").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = Command::new(BIN).arg("resume").arg(&out).arg("--quiet").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // A relative particle file next to it cannot be written as a TOML path: refused, named.
    let files = "[initial]\nq_file = \"q.npy\"\np_file = \"p.npy\"\n";
    let block = "[[initial.momentum]]\nprofile = \"sech2\"\ncenter = [3.0]\nwidth = 1.0\namplitude = [1.0]\n";
    assert!(SCENE_1D.contains(block));
    let with_files = SCENE_1D.replace(block, files);
    std::fs::write(&sp, with_files).unwrap();
    let o = Command::new(BIN).arg("check").arg(&sp).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("initial.q_file") && stderr(&o).contains("not UTF-8"), "{}", stderr(&o));
}

/// `vpm ARGS` in `cwd` with `env`, killed after 30 s: (exit code, stderr); `None` is a hang.
fn within_30s(args: &[&str], env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut cmd = Command::new(BIN);
    cmd.args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().expect("vpm starts");
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > std::time::Duration::from_secs(30) {
            let _ = child.kill();
            let _ = child.wait();
            return (None, "hang".into());
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let o = child.wait_with_output().expect("output");
    (o.status.code(), stderr(&o))
}

/// Found by the hostile fuzz classes (issue #22): a run folder's sub-folder or manifest that
/// links out of the folder was written through by `resume` and `plot`; a FIFO as a log hung
/// a fresh run; a tiny `RUST_MIN_STACK` crashed every command. Each is now exit 0 or a
/// refusal naming the entry, with nothing outside the run changed.
#[test]
fn links_out_of_a_run_folder_fifo_logs_and_tiny_stacks_are_refused_or_harmless() {
    let t = Tmp::new("hostile-found");
    let sp = scene_path(&t, 20);
    let (s, out) = (sp.to_str().unwrap(), t.path("out"));
    let o = out.to_str().unwrap();
    ok(&vpm(&["run", s, "--out", o, "--quiet", "--set", "output.checkpoint_every=5"]));
    let victim = t.path("victim");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("keep.txt"), "mine\n").unwrap();
    let untouched = || {
        let names: Vec<_> = std::fs::read_dir(&victim).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
        assert_eq!(std::fs::read_to_string(victim.join("keep.txt")).unwrap(), "mine\n");
    };
    for sub in ["snapshots", "final", "plots"] {
        let kept = t.path(&format!("kept-{sub}"));
        std::fs::create_dir_all(out.join(sub)).unwrap();
        std::fs::rename(out.join(sub), &kept).unwrap();
        std::os::unix::fs::symlink(&victim, out.join(sub)).unwrap();
        for args in [vec!["resume", o, "--quiet", "--set", "time.steps=30"], vec!["plot", o]] {
            let (code, err) = within_30s(&args, &[]);
            assert_eq!(code, Some(2), "{sub} linked out, {args:?}: {err}");
            assert!(err.contains(&format!("{sub} is a symbolic link, not a folder")), "{err}");
            untouched();
        }
        std::fs::remove_file(out.join(sub)).unwrap();
        std::fs::rename(&kept, out.join(sub)).unwrap();
    }
    let manifest = out.join("manifest.txt");
    let listed = std::fs::read(&manifest).unwrap();
    std::fs::remove_file(&manifest).unwrap();
    std::os::unix::fs::symlink(victim.join("keep.txt"), &manifest).unwrap();
    let (code, err) = within_30s(&["resume", o, "--quiet", "--set", "time.steps=30"], &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("manifest.txt: it is a symbolic link"), "{err}");
    untouched();
    std::fs::remove_file(&manifest).unwrap();
    std::fs::write(&manifest, listed).unwrap();
    // A log overwritten with other bytes of its length: not appended to as if it were whole.
    let log = out.join("diagnostics.csv");
    let rows = std::fs::read(&log).unwrap();
    // Every digit of the rows (not the header) made a 7: steps 0, 77, 777, ….
    let body = rows.iter().position(|&b| b == b'\n').unwrap() + 1;
    let other: Vec<u8> = rows
        .iter()
        .enumerate()
        .map(|(i, b)| if i >= body && b.is_ascii_digit() { b'7' } else { *b })
        .collect();
    for (forged, why) in [(vec![0xffu8; rows.len()], "not UTF-8 text"), (other, "is not a row of this run")] {
        std::fs::write(&log, &forged).unwrap();
        let (code, err) = within_30s(&["resume", o, "--quiet", "--set", "time.steps=30"], &[]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(why) && err.contains("modified since the checkpoint"), "{err}");
    }
    std::fs::write(&log, &rows).unwrap();
    // A FIFO where the next fresh run writes its log: refused, never opened.
    std::fs::remove_file(&log).unwrap();
    assert!(Command::new("mkfifo").arg(&log).status().unwrap().success());
    let (code, err) = within_30s(&["run", s, "--out", o, "--quiet"], &[]);
    assert_eq!(code, Some(2), "a FIFO as diagnostics.csv: {err}");
    assert!(err.contains("diagnostics.csv: it is a FIFO"), "{err}");
    // A tiny RUST_MIN_STACK: the program's threads keep their 8 MiB.
    for stack in ["1", "4096"] {
        let (code, err) = within_30s(&["check", s], &[("RUST_MIN_STACK", stack)]);
        assert_eq!(code, Some(0), "RUST_MIN_STACK={stack}: {err}");
    }
}
