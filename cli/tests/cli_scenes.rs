//! Every scene in `scenes/` validates, and runs shrunk (small grid, few steps) producing
//! its plots.

mod cli_support;
use cli_support::*;

fn scenes() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    assert!(v.len() >= 11, "one scene per figure 4-13 plus the demo: {v:?}");
    v
}

#[test]
fn every_scene_checks_and_runs_shrunk() {
    let t = Tmp::new("scenes");
    for sp in scenes() {
        let s = sp.to_str().unwrap();
        ok(&vpm(&["check", s]));
        let text = std::fs::read_to_string(&sp).unwrap();
        let name = sp.file_stem().unwrap().to_string_lossy().into_owned();
        if text.contains("\n[matching]") {
            // A matching scene: a few iterations on a coarser grid.
            let out = t.path(&name);
            let cells = if text.contains("length = [1.0, 1.0, 1.0]") { "[16, 16, 16]" } else { "[24, 24]" };
            let cells = format!("domain.cells={cells}");
            let mut args =
                vec!["match", s, "--out", out.to_str().unwrap(), "--quiet", "--set", "matching.max_iter=3"];
            // A fluid with masses keeps its grid: a finer one would leave nodes without mass.
            if !text.contains("\nmass_file = ") {
                args.extend(["--set", cells.as_str()]);
            }
            ok(&vpm(&args));
            for p in ["matching", "convergence"] {
                assert!(out.join(format!("plots/{p}.png")).exists(), "{name}: plot {p} missing");
            }
            continue;
        }
        let two_d = text.contains("cells = [128, 128]");
        let three_d = text.contains("length = [3.2, 3.2, 3.2]") || text.contains("length = [2.0, 2.0, 2.0]");
        let mut sets: Vec<&str> = vec!["time.t_end=0.04", "output.every=2"];
        if two_d {
            sets.extend(["domain.cells=[16, 16]", "particles.per_axis=[32, 32]", "time.dt=0.01"]);
        } else if three_d {
            // Fine enough a lattice that the 3D loop (radius 0.08) holds a dozen particles.
            sets.extend(["domain.cells=[16, 16, 16]", "particles.per_axis=[64, 64, 64]", "time.dt=0.01"]);
        } else {
            sets.extend(["time.dt=0.01"]);
        }
        let out = t.path(&name);
        let mut args = vec!["run", s, "--out", out.to_str().unwrap(), "--quiet"];
        for x in &sets {
            args.push("--set");
            args.push(x);
        }
        ok(&vpm(&args));
        let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
        let plots_line =
            scene.lines().find(|l| l.starts_with("plots = ")).unwrap_or("plots = []").to_string();
        for p in plots_line.split('"').skip(1).step_by(2) {
            assert!(out.join(format!("plots/{p}.png")).exists(), "{name}: plot {p} missing");
        }
    }
}
