//! Kill-and-resume: a run killed with SIGKILL at arbitrary moments and resumed ends
//! bit-identical to an uninterrupted run; resuming a finished run is a no-op; a changed
//! scene is refused.

mod cli_support;
use cli_support::*;

/// A 2D scene with J, P·J, circulation and every field, long enough (~1–2 s) to be killed.
fn scene() -> String {
    SCENE_2D
        .replace("steps = 20", "steps = 400")
        .replace("every = 5", "every = 7\ncheckpoint_every = 11")
        .replace("fields = [\"u\"]", "fields = [\"q\", \"p\", \"u\", \"j\"]")
        .replace(
            "plots = [\"speed\", \"pj\", \"circulation\", \"loop\", \"line-elements\", \"energy\"]",
            "plots = []",
        )
}

#[test]
fn killed_and_resumed_is_bit_identical() {
    let t = Tmp::new("resume");
    let sp = t.write("scene.toml", &scene());
    let (a, b) = kill_resume_and_compare(&t, &sp, 3);
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "finished");
    assert!(!info["resumed_from_step"].is_null());

    // Resuming a finished run changes nothing and says so (issue #22: it printed "0 steps").
    let said = ok(&vpm(&["resume", b.to_str().unwrap()]));
    assert!(said.contains("the run was already finished (step 400 of 400"), "{said}");
    assert!(!said.contains("0 steps in"), "{said}");
    assert!(std::fs::read(a.join("final/q.npy")).unwrap() == std::fs::read(b.join("final/q.npy")).unwrap());

    // A changed scene.toml is refused.
    let s = std::fs::read_to_string(b.join("scene.toml")).unwrap().replace("dt = 0.01", "dt = 0.02");
    std::fs::write(b.join("scene.toml"), s).unwrap();
    let o = vpm(&["resume", b.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("different scene"), "{}", stderr(&o));
}

/// FNV-1a 64-bit, the checkpoint's checksum (driver/src/checkpoint.rs).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100000001b3))
}

/// Rewrite a checkpoint's step and time (bytes 24..40 after the magic, scene hash and
/// dimension) with a valid checksum: a forgery only the header's meaning can expose.
fn forge(path: &std::path::Path, step: u64, t: f64) {
    let mut b = std::fs::read(path).unwrap();
    b[24..32].copy_from_slice(&step.to_le_bytes());
    b[32..40].copy_from_slice(&t.to_bits().to_le_bytes());
    let n = b.len() - 8;
    let sum = fnv1a(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
    std::fs::write(path, b).unwrap();
}

/// Issue #22: `resume` checks a checkpoint's header against its run: a time that is not
/// step · Δt (NaN here), a step beyond the scene's, or a header step that disagrees with the
/// file's name is refused (exit 2) or passed over for the older checkpoint, never resumed
/// from (it used to exit 0 with NaN times or missing rows).
#[test]
fn a_forged_checkpoint_header_is_refused() {
    let t = Tmp::new("forged");
    let sp = t.write("scene.toml", SCENE_1D);
    let out = t.path("out");
    let o = out.to_str().unwrap();
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", o, "--quiet", "--set", "output.checkpoint_every=5"]));
    let ck = out.join("checkpoints");
    let mut names: Vec<String> = std::fs::read_dir(&ck)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.len() >= 2, "{names:?}");
    let newest = ck.join(names.last().unwrap());
    let step: u64 = names.last().unwrap()["ckpt_".len()..].trim_end_matches(".bin").parse().unwrap();
    let original = std::fs::read(&newest).unwrap();
    let dt = 0.05; // SCENE_1D's time.dt
    let refused = |needle: &str| {
        let o = vpm(&["resume", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    };
    forge(&newest, step, f64::NAN);
    refused("it says t = NaN");
    forge(&newest, step, step as f64 * dt * (1.0 + 1e-15));
    refused("where this run's time is step · time.dt");
    // A header step that disagrees with the name: the older checkpoint is used instead.
    forge(&newest, 1_000_000_000_000_000_000, step as f64 * dt);
    let o = vpm(&["resume", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("its header says step 1000000000000000000"), "{}", stderr(&o));
    // Beyond the scene's steps, under a matching name.
    let far = ck.join("ckpt_1000000000000000000.bin");
    std::fs::write(&far, &original).unwrap();
    forge(&far, 1_000_000_000_000_000_000, 1e17);
    refused("but the scene has 20 steps");
}

/// Issue #22: `vpm resume DIR --set time.steps=N` (or `time.t_end`) extends a finished run
/// from its newest checkpoint, bit-identical to a run that had the longer end from the
/// start; any other key, or an earlier end, is refused.
#[test]
fn resume_extends_a_finished_run() {
    let t = Tmp::new("extend");
    let sp = t.write("scene.toml", SCENE_1D);
    let (short, long) = (t.path("short"), t.path("long"));
    let every = ["--set", "output.checkpoint_every=5"];
    let run = |out: &std::path::Path, steps: &str| {
        let mut a = vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
        a.extend(every);
        a.extend(["--set", steps]);
        ok(&vpm(&a));
    };
    run(&short, "time.steps=20");
    run(&long, "time.steps=33");
    let s = short.to_str().unwrap();
    for (set, needle) in [
        ("output.every=2", "only time.t_end or time.steps can change"),
        ("time.steps=10", "cannot shorten it"),
    ] {
        let o = vpm(&["resume", s, "--quiet", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{set}: {}", stderr(&o));
    }
    ok(&vpm(&["resume", s, "--quiet", "--set", "time.steps=33"]));
    for f in ["diagnostics.csv", "final/q.npy", "final/p.npy", "final/u.npy"] {
        let (a, b) = (std::fs::read(short.join(f)), std::fs::read(long.join(f)));
        assert!(
            a.is_ok() && a.as_ref().ok() == b.as_ref().ok(),
            "{f} differs from the run made 33 steps long"
        );
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(short.join("run.json")).unwrap()).unwrap();
    assert_eq!((info["status"].as_str(), info["steps"].as_u64()), (Some("finished"), Some(33)), "{info}");
    assert!(std::fs::read_to_string(short.join("scene.toml")).unwrap().contains("steps = 33"));
    // By time as well: t_end replaces steps.
    ok(&vpm(&["resume", s, "--quiet", "--set", "time.t_end=2.0"]));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(short.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["steps"].as_u64(), Some(40), "{info}");
}
