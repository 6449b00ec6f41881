//! Kill-and-resume: a run killed with SIGKILL at arbitrary moments and resumed ends
//! bit-identical to an uninterrupted run; resuming a finished run is a no-op; a changed
//! scene is refused.

mod cli_support;
use cli_support::*;
use std::process::{Command, Stdio};
use std::time::Duration;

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
    let a = t.path("a");
    let b = t.path("b");
    let start = std::time::Instant::now();
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", a.to_str().unwrap(), "--quiet"]));
    let full = start.elapsed();

    // Kill the run at several moments, resuming in between.
    let fractions = [0.25, 0.3, 0.2];
    let mut first = true;
    let mut kills = 0;
    for f in fractions {
        let mut cmd = Command::new(BIN);
        if first {
            cmd.args(["run", sp.to_str().unwrap(), "--out", b.to_str().unwrap(), "--quiet"]);
        } else {
            cmd.args(["resume", b.to_str().unwrap(), "--quiet"]);
        }
        first = false;
        let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(full.mul_f64(f).max(Duration::from_millis(30)));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        // Whatever moment it died at, only whole files are left.
        for f in files_under(&b) {
            if f.ends_with(".npy") && !f.contains(".tmp") {
                npy_header(&b.join(&f));
            }
        }
    }
    assert!(kills >= 1, "the run finished before it could be killed");
    ok(&vpm(&["resume", b.to_str().unwrap(), "--quiet"]));
    let fa: Vec<String> =
        files_under(&a).into_iter().filter(|f| !f.starts_with("checkpoints") && f != "run.json").collect();
    let fb: Vec<String> =
        files_under(&b).into_iter().filter(|f| !f.starts_with("checkpoints") && f != "run.json").collect();
    assert_eq!(fa, fb, "same files");
    for f in &fa {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs after kill/resume"
        );
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "finished");
    assert!(!info["resumed_from_step"].is_null());

    // Resuming a finished run changes nothing.
    ok(&vpm(&["resume", b.to_str().unwrap(), "--quiet"]));
    assert!(std::fs::read(a.join("final/q.npy")).unwrap() == std::fs::read(b.join("final/q.npy")).unwrap());

    // A changed scene.toml is refused.
    let s = std::fs::read_to_string(b.join("scene.toml")).unwrap().replace("dt = 0.01", "dt = 0.02");
    std::fs::write(b.join("scene.toml"), s).unwrap();
    let o = vpm(&["resume", b.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("different scene"), "{}", stderr(&o));
}
