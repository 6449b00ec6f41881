//! The program in 3D (issue #23) through the real binary: every output of a 3D run with its
//! documented shape, the ParaView collection, the slice and projection figures, one thread
//! against two bit for bit, SIGKILL and resume bit for bit, a sweep, EPDiff with potential
//! energy, and bad 3D input refused with exit 2 naming the key.

mod cli_support;
use cli_support::*;

use std::process::Command;

const SCENE: &str = r#"
title = "3D test"
[model]
name = "epdiff-h1"
alpha = 0.25
[domain]
length = [1.0, 1.0, 1.0]
cells = [12, 12, 12]
[particles]
per_axis = [24, 24, 24]
[[initial.momentum]]
profile = "tophat"
lower = [0.3, 0.3, 0.3]
upper = [0.5, 0.7, 0.7]
amplitude = [0.5, 0.0, 0.0]
[time]
dt = 0.01
steps = 20
[output]
every = 5
fields = ["q", "p", "u", "j"]
diagnostics = ["energy", "momentum", "pj", "circulation"]
plots = ["speed", "energy", "pj", "circulation"]
vtk = true
[[output.loops]]
center = [0.4, 0.7, 0.5]
radius = 0.08
normal = [0.0, 1.0, 1.0]
points = 48
"#;

/// Column `name` of a CSV file.
fn column(path: &std::path::Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {head:?}"));
    lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect()
}

fn run_with_threads(scene: &std::path::Path, out: &std::path::Path, threads: &str, sets: &[&str]) {
    let mut args = vec!["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = Command::new(BIN).args(&args).env("RAYON_NUM_THREADS", threads).output().unwrap();
    ok(&o);
}

#[test]
fn a_3d_run_writes_every_output_in_its_3d_shape() {
    let t = Tmp::new("3d-run");
    let sp = t.write("s.toml", SCENE);
    let out = t.path("o");
    run_with_threads(&sp, &out, "2", &[]);
    let integrated = npy_header(&out.join("final/q.npy")).1[0];
    assert_eq!(npy_header(&out.join("final/q.npy")).1, [integrated, 3]);
    assert_eq!(npy_header(&out.join("final/j.npy")).1, [integrated, 3, 3]);
    assert_eq!(npy_header(&out.join("snapshots/u_000005.npy")).1, [12, 12, 12, 3]);
    assert_eq!(npy_header(&out.join("snapshots/q_000010.npy")).1, [integrated, 3]);
    assert_eq!(npy_header(&out.join("snapshots/j_000020.npy")).1, [integrated, 3, 3]);
    // 5 × 10 × 10 lattice points under the hat carry momentum (the loop's tracers besides).
    assert!(integrated >= 500, "{integrated} integrated");
    let csv = out.join("diagnostics.csv");
    assert!(column(&csv, "pj_drift").iter().all(|&d| d <= 1e-13), "P·J drift {:?}", column(&csv, "pj_drift"));
    let c = column(&csv, "circulation");
    // The loop's half with y < 0.7 lies in the hat: I = P (0.48 - 0.32) / V per unit P.
    assert!(c[0].abs() > 1e-6, "the tilted loop crosses the hat's face y = 0.7: circulation {}", c[0]);
    for x in &c {
        assert!((x - c[0]).abs() <= 1e-12 * c[0].abs(), "circulation {x} against {} at t = 0", c[0]);
    }
    let m = column(&csv, "momentum_0");
    assert!(column(&csv, "momentum_2").iter().all(|x| x.abs() <= 1e-12 * m[0]), "no z momentum appears");
    // Figures: the three mid-planes and the projection, PNG and SVG.
    for f in ["speed", "speed_xz", "speed_yz", "speed_max_z", "energy", "pj", "circulation"] {
        for ext in ["png", "svg"] {
            let p = out.join(format!("plots/{f}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{}", p.display());
        }
    }
    let svg = std::fs::read_to_string(out.join("plots/speed_xz.svg")).unwrap();
    assert!(svg.contains("mid-plane y = 0.5"), "the x–z figure's title names its plane");
    // ParaView: one collection, two parts per output step, each file present.
    let pvd = std::fs::read_to_string(out.join("vtk/run.pvd")).unwrap();
    for step in ["000000", "000005", "000010", "000015", "000020"] {
        for f in [format!("u_{step}.vti"), format!("particles_{step}.vtp")] {
            assert!(pvd.contains(&format!("file=\"{f}\"")), "{f} not in run.pvd");
            assert!(out.join("vtk").join(&f).exists(), "{f}");
        }
    }
    let vti = std::fs::read(out.join("vtk/u_000010.vti")).unwrap();
    let head = String::from_utf8_lossy(&vti[..600]);
    assert!(head.contains("WholeExtent=\"0 12 0 12 0 12\"") && head.contains("Name=\"speed\""), "{head}");
    let vtp = std::fs::read(out.join("vtk/particles_000010.vtp")).unwrap();
    let head = String::from_utf8_lossy(&vtp[..1500]);
    assert!(
        head.contains(&format!("NumberOfPoints=\"{integrated}\""))
            && head.contains("ComponentName8=\"J_zz\"")
    );
    // `vpm plot` redraws the same figures from the folder.
    ok(&vpm(&["plot", out.to_str().unwrap()]));
}

#[test]
fn one_and_two_threads_write_the_same_bytes_in_3d() {
    let t = Tmp::new("3d-threads");
    let sp = t.write("s.toml", SCENE);
    let sets = ["output.tracers=true", "output.vtk=false", "output.plots=[]"];
    let (a, b) = (t.path("one"), t.path("two"));
    run_with_threads(&sp, &a, "1", &sets);
    run_with_threads(&sp, &b, "2", &sets);
    assert_eq!(npy_header(&a.join("final/q.npy")).1, [13824, 3], "tracers: every particle moved");
    for f in ["final/q.npy", "final/p.npy", "final/j.npy", "snapshots/u_000020.npy", "diagnostics.csv"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
}

#[test]
fn a_killed_3d_run_resumes_to_the_same_bytes() {
    let t = Tmp::new("3d-resume");
    let scene = SCENE
        .replace("cells = [12, 12, 12]", "cells = [16, 16, 16]")
        .replace("per_axis = [16, 16, 16]", "per_axis = [32, 32, 32]")
        .replace("steps = 20", "steps = 300")
        .replace("every = 5", "every = 20")
        .replace("vtk = true", "vtk = false")
        .replace("plots = [\"speed\", \"energy\", \"pj\", \"circulation\"]", "plots = []");
    let sp = t.write("s.toml", &scene);
    kill_resume_and_compare(&t, &sp, 2);
}

#[test]
fn a_3d_sweep_measures_the_schemes_orders() {
    // The energy error of a symplectic scheme is O(dt^order): Euler A 1, Störmer–Verlet 2.
    let t = Tmp::new("3d-sweep");
    for (scheme, lo, hi) in [("symplectic-euler-a", 0.8, 1.2), ("stormer-verlet", 1.8, 2.2)] {
        let scene = format!(
            "{}\n[sweep]\nresult = \"energy-drift\"\nx = \"time.dt\"\n[sweep.vary]\n\"time.dt\" = [0.04, 0.02, 0.01]\n\"time.steps\" = [5, 10, 20]\n",
            SCENE
                .replace("[time]", &format!("[time]\nscheme = \"{scheme}\""))
                .replace("plots = [\"speed\", \"energy\", \"pj\", \"circulation\"]", "plots = []")
                .replace("vtk = true", "vtk = false")
        );
        let sp = t.write("sweep.toml", &scene);
        let out = t.path(scheme);
        let text = ok(&vpm(&["sweep", sp.to_str().unwrap(), "--out", out.to_str().unwrap()]));
        let slope: f64 = text
            .split("fitted slope")
            .nth(1)
            .and_then(|r| r.split_once(": "))
            .and_then(|(_, r)| r.split_whitespace().next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no slope in {text}"));
        assert!((lo..hi).contains(&slope), "{scheme}: energy error slope {slope} in 3D ({text})");
    }
}

#[test]
fn epdiff_with_potential_energy_runs_in_3d_and_keeps_its_mass() {
    let t = Tmp::new("3d-potential");
    let scene = SCENE
        .replace("name = \"epdiff-h1\"", "name = \"epdiff-h1-potential\"\ng = 0.2\nsmoothing = 0.05")
        .replace(
            "[[initial.momentum]]",
            "[[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n[[initial.momentum]]",
        )
        .replace("fields = [\"q\", \"p\", \"u\", \"j\"]", "fields = [\"u\", \"rho\"]")
        .replace(
            "diagnostics = [\"energy\", \"momentum\", \"pj\", \"circulation\"]",
            "diagnostics = [\"energy\", \"mass\", \"pj\", \"circulation\"]",
        )
        .replace(
            "plots = [\"speed\", \"energy\", \"pj\", \"circulation\"]",
            "plots = [\"density\", \"speed\"]",
        );
    let sp = t.write("s.toml", &scene);
    let out = t.path("o");
    run_with_threads(&sp, &out, "2", &[]);
    assert_eq!(npy_header(&out.join("snapshots/rho_000020.npy")).1, [12, 12, 12]);
    let mass = column(&out.join("diagnostics.csv"), "mass");
    assert!(mass.iter().all(|m| (m - mass[0]).abs() <= 1e-13 * mass[0]), "mass {mass:?}");
    // With a density Kelvin's theorem holds for the continuum, not to round-off (as in 2D:
    // cli_models.rs): C₀ = (P/m)(0.48 − 0.32) = 0.08 for P/m = 0.5 inside the hat; its drift
    // is small.
    let c = column(&out.join("diagnostics.csv"), "circulation");
    assert!((c[0] - 0.08).abs() < 0.01, "C0 = {}", c[0]);
    let drift = c.iter().map(|x| (x - c[0]).abs()).fold(0.0, f64::max) / c[0].abs();
    assert!(drift < 1e-3, "circulation drift {drift}: {c:?}");
    for f in ["density", "density_xz", "density_yz", "density_max_z"] {
        assert!(out.join(format!("plots/{f}.png")).exists(), "{f}");
    }
    let vti = std::fs::read(out.join("vtk/u_000020.vti")).unwrap();
    assert!(String::from_utf8_lossy(&vti[..800]).contains("Name=\"rho\""));
}

/// `vpm check` of `scene` with `sets` exits 2 with one message containing every needle.
fn bad(t: &Tmp, scene: &str, sets: &[&str], needles: &[&str]) {
    let sp = t.write("bad.toml", scene);
    let mut args = vec!["check", sp.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = vpm(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "sets {sets:?}: stderr {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "sets {sets:?}: message lacks {n:?}: {err}");
    }
}

#[test]
fn bad_3d_input_exits_2_naming_the_key() {
    let t = Tmp::new("3d-bad");
    let swe =
        SCENE.replace("name = \"epdiff-h1\"\nalpha = 0.25", "name = \"shallow-water\"\ng = 1.0").replace(
            "[[initial.momentum]]",
            "[[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n[[initial.momentum]]",
        );
    bad(&t, &swe, &[], &["domain.length has 3 entries", "depth-averaged", "1D or 2D"]);
    bad(
        &t,
        SCENE,
        &["output.loops[0].normal=[0.0, 0.0, 0.0]"],
        &["output.loops[0].normal", "non-zero length"],
    );
    bad(
        &t,
        SCENE,
        &["output.loops[0].normal=[1.0, 0.0]"],
        &["output.loops[0].normal", "2 entries", "give 3"],
    );
    bad(&t, SCENE, &["output.loops[0].center=[0.5, 0.5]"], &["output.loops[0].center"]);
    bad(&t, SCENE, &["output.plots=[\"loop\"]"], &["output.plots", "loop", "2D", "3D"]);
    bad(&t, SCENE, &["domain.cells=[12, 12, 3]"], &["domain.cells", "bspline3"]);
    bad(&t, SCENE, &["initial.momentum[0].amplitude=[1.0, 0.0]"], &["initial.momentum[0].amplitude", "3"]);
    // A 3D run that cannot fit is refused before anything is allocated (a lattice of 7.3e8
    // particles, ≈ 80 GB): under a 4 GB address-space limit an allocation would abort, not
    // exit 2 with the key.
    bad(&t, SCENE, &["particles.per_axis=[900, 900, 900]"], &["particles.per_axis", "memory"]);
    let sp = t.write("big.toml", SCENE);
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 4000000; exec {BIN} check {} --set 'particles.per_axis=[900, 900, 900]'",
            sp.display()
        ))
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("particles.per_axis") && !err.contains("panicked"), "{err}");
    // A 2D scene may not give a loop normal.
    let two = "[model]\nname = \"epdiff-h1\"\n[domain]\nlength = [1.0, 1.0]\ncells = [16, 16]\n[[initial.momentum]]\nprofile = \"tophat\"\nlower = [0.3, 0.3]\nupper = [0.5, 0.7]\namplitude = [1.0, 0.0]\n[time]\ndt = 0.01\nsteps = 2\n[output]\ndiagnostics = [\"circulation\"]\n[[output.loops]]\ncenter = [0.5, 0.5]\nradius = 0.2\nnormal = [0.0, 0.0, 1.0]\n";
    bad(&t, two, &[], &["output.loops[0].normal", "only for 3D"]);
}
