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
