//! The advected-density models through the program: shallow water and EPDiff-H¹ with
//! potential energy run from scenes (masses from density profiles or `initial.m_file`),
//! write masses, densities and the mass column, resume bit-identically after SIGKILL, and
//! every bad key or value of their sections exits 2 with a message naming it. `vpm list`
//! shows every model with its keys; `vpm sweep` writes its table and plot.

mod cli_support;
use cli_support::*;

/// Shallow water in 1D: a Gaussian hump on depth 1, at rest.
const SWE_1D: &str = r#"
[model]
name = "shallow-water"
g = 1.0

[domain]
length = [1.0]
cells = [32]

[particles]
per_axis = [64]

[[initial.density]]
profile = "constant"
amplitude = 1.0

[[initial.density]]
profile = "gaussian"
center = [0.5]
width = 0.05
amplitude = 0.2

[time]
scheme = "stormer-verlet"
dt = 0.005
steps = 40

[output]
every = 5
fields = ["rho", "q"]
plots = ["rho"]
"#;

/// EPDiff-H¹ with potential in 2D: a top hat of momentum in a fluid of density 1, a loop.
const POT_2D: &str = r#"
[model]
name = "epdiff-h1-potential"
alpha = 0.2
g = 0.5
smoothing = 0.05

[domain]
length = [2.0, 2.0]
cells = [16, 16]

[particles]
per_axis = [32, 32]

[[initial.density]]
profile = "constant"
amplitude = 1.0

[[initial.momentum]]
profile = "tophat"
lower = [0.5, 0.6]
upper = [1.0, 1.4]
amplitude = [0.5, 0.0]

[time]
scheme = "stormer-verlet"
dt = 0.01
steps = 20

[output]
every = 5
fields = ["rho", "u"]
diagnostics = ["energy", "momentum", "mass", "circulation"]
plots = ["density", "circulation"]

[[output.loops]]
center = [0.75, 1.4]
radius = 0.2
points = 24
"#;

fn run_scene(t: &Tmp, name: &str, scene: &str, sets: &[&str]) -> std::path::PathBuf {
    let sp = t.write(&format!("{name}.toml"), scene);
    let out = t.path(name);
    let mut args = vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    ok(&vpm(&args));
    out
}

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {header:?}"));
    lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect()
}

#[test]
fn shallow_water_runs_with_masses_and_density_outputs() {
    let t = Tmp::new("swe");
    let out = run_scene(&t, "swe", SWE_1D, &[]);
    // m = ρ(Q)·V with V = 1/64: total mass = ∫ρ = 1 + 0.2·√(2π)·0.05 (midpoint rule).
    let m = npy_f64(&out.join("final/m.npy"));
    assert_eq!(npy_header(&out.join("final/m.npy")).1, vec![64]);
    let total: f64 = m.iter().sum();
    let exact = 1.0 + 0.2 * (2.0 * std::f64::consts::PI).sqrt() * 0.05;
    assert!((total - exact).abs() < 1e-9, "total mass {total} vs {exact}");
    let rho = npy_f64(&out.join("final/rho.npy"));
    assert_eq!(rho.len(), 32);
    // The grid density integrates to the total mass (partition of unity).
    let h = 1.0 / 32.0;
    assert!((rho.iter().sum::<f64>() * h - total).abs() < 1e-12);
    assert!(out.join("snapshots/rho_000005.npy").exists());
    assert!(out.join("plots/rho.png").exists());
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let mass = column(&diag, "mass");
    assert!(mass.iter().all(|&x| x == mass[0]), "mass column constant: {mass:?}");
    let e = column(&diag, "energy");
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0].abs();
    assert!(drift < 1e-4, "energy drift {drift}");
    // The hump spreads: the fluid moves although no particle had momentum.
    let p = npy_f64(&out.join("final/p.npy"));
    assert!(p.iter().any(|&x| x.abs() > 1e-6));
}

#[test]
fn masses_from_a_file_match_the_profiles() {
    let t = Tmp::new("mfile");
    let a = run_scene(&t, "a", SWE_1D, &["output.fields=[\"q\", \"p\"]"]);
    // The same particles and masses given as files give the same run, bit for bit.
    let q = npy_f64(&a.join("snapshots/q_000000.npy"));
    let p = npy_f64(&a.join("snapshots/p_000000.npy"));
    let m = npy_f64(&a.join("final/m.npy"));
    write_npy_f64(&t.path("q.npy"), &[64, 1], &q);
    write_npy_f64(&t.path("p.npy"), &[64, 1], &p);
    write_npy_f64(&t.path("m.npy"), &[64], &m);
    let files = SWE_1D.replace(
        "[[initial.density]]\nprofile = \"constant\"\namplitude = 1.0\n\n[[initial.density]]\nprofile = \"gaussian\"\ncenter = [0.5]\nwidth = 0.05\namplitude = 0.2\n",
        "[initial]\nq_file = \"q.npy\"\np_file = \"p.npy\"\nm_file = \"m.npy\"\n",
    );
    assert_ne!(files, SWE_1D);
    let b = run_scene(&t, "b", &files, &["output.fields=[\"q\", \"p\"]"]);
    for f in ["final/q.npy", "final/p.npy", "final/m.npy", "final/rho.npy"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
}

#[test]
fn epdiff_potential_2d_with_circulation_of_p_over_m() {
    let t = Tmp::new("pot");
    let out = run_scene(&t, "pot", POT_2D, &[]);
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    // The loop straddles the hat's upper edge: |C₀| ≈ 0.5·0.4 (P/m = 0.5 below the edge).
    // With a density Kelvin's theorem holds for the continuum, not to round-off: the
    // discrete drift is small (O(h^1.8), plugins/swe/examples/circulation.rs).
    let c = column(&diag, "circulation");
    assert!((c[0].abs() - 0.2).abs() < 0.05, "C0 = {}", c[0]);
    let drift = c.iter().map(|x| (x - c[0]).abs()).fold(0.0, f64::max) / c[0].abs();
    assert!(drift < 1e-2, "circulation drift {drift}: {c:?}");
    assert_eq!(npy_header(&out.join("final/rho.npy")).1, vec![16, 16]);
    assert!(out.join("plots/density.png").exists());
    // Every particle is integrated: masses make the fluid at rest part of the dynamics.
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["particles_integrated"], 1024);
}

#[test]
fn shallow_water_killed_and_resumed_is_bit_identical() {
    let t = Tmp::new("swe-resume");
    let scene = SWE_1D
        .replace("steps = 40", "steps = 1500")
        .replace("every = 5", "every = 7\ncheckpoint_every = 11")
        .replace("plots = [\"rho\"]", "plots = []")
        .replace("cells = [32]", "cells = [64]")
        .replace("per_axis = [64]", "per_axis = [128]");
    let sp = t.write("scene.toml", &scene);
    kill_resume_and_compare(&t, &sp, 2);
}

/// `vpm run` of `scene` with `sets` exits 2 with one message containing every needle.
fn bad(t: &Tmp, scene: &str, sets: &[&str], needles: &[&str]) {
    let sp = t.write("bad.toml", scene);
    let out = t.path("bad-out");
    let mut args = vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = vpm(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "sets {sets:?}: stderr {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    for n in needles {
        assert!(err.contains(n), "sets {sets:?}: message lacks {n:?}: {err}");
    }
}

#[test]
fn bad_model_keys_and_values() {
    let t = Tmp::new("bad-model");
    let no_g = SWE_1D.replace("g = 1.0\n", "");
    bad(&t, &no_g, &[], &["missing required key \"model.g\""]);
    bad(&t, SWE_1D, &["model.g=0"], &["model.g = 0", "positive"]);
    bad(&t, SWE_1D, &["model.g=-2"], &["model.g = -2"]);
    bad(
        &t,
        SWE_1D,
        &["model.g=\"strong\""],
        &["--set model.g=\"strong\"", "model.g\" must be a number, not the string \"strong\""],
    );
    bad(&t, SWE_1D, &["model.smoothing=-0.1"], &["model.smoothing = -0.1", ">= 0"]);
    bad(&t, SWE_1D, &["model.gg=1"], &["unknown key \"model.gg\"", "did you mean \"model.g\""]);
    bad(&t, SWE_1D, &["model.alpha=1"], &["unknown key \"model.alpha\""]);
    bad(&t, SWE_1D, &["model.name=shallow-watr"], &["model.name", "did you mean \"shallow-water\""]);
    bad(&t, SWE_1D, &["model.name=3"], &["model.name = 3", "must be a string"]);
    bad(&t, POT_2D, &["model.alpha=0"], &["model.alpha = 0"]);
    bad(&t, POT_2D, &["model.smoothing=inf"], &["model.smoothing"]);
}

#[test]
fn bad_masses_and_density_profiles() {
    let t = Tmp::new("bad-mass");
    let no_density = SWE_1D
        .replace("[[initial.density]]", "[[initial.momentum]]")
        .replace("amplitude = 1.0", "amplitude = [1.0]")
        .replace("amplitude = 0.2", "amplitude = [0.2]");
    bad(&t, &no_density, &[], &["model \"shallow-water\" needs particle masses", "[[initial.density]]"]);
    let epdiff = SWE_1D.replace("name = \"shallow-water\"\ng = 1.0", "name = \"epdiff-h1\"");
    bad(&t, &epdiff, &[], &["initial.density", "has no advected density"]);
    bad(
        &t,
        &epdiff
            .replace("[[initial.density]]", "[[initial.momentum]]")
            .replace("amplitude = 1.0", "amplitude = [1.0]")
            .replace("amplitude = 0.2", "amplitude = [0.2]"),
        &["output.fields=[\"rho\"]"],
        &["output.fields = \"rho\"", "needs particle masses"],
    );
    bad(
        &t,
        SWE_1D,
        &["initial.density[1].profile=gausian"],
        &["initial.density[1].profile", "did you mean \"gaussian\""],
    );
    bad(&t, SWE_1D, &["initial.density[1].profile=step"], &["initial.density[1].position is missing"]);
    bad(
        &t,
        SWE_1D,
        &["initial.density[1].profile=step", "initial.density[1].position=0.5", "initial.density[1].axis=1"],
        &["initial.density[1].axis = 1"],
    );
    bad(&t, SWE_1D, &["initial.density[1].profile=wave"], &["initial.density[1].mode is missing"]);
    bad(
        &t,
        SWE_1D,
        &["initial.density[1].position=0.5"],
        &["position and axis are keys of profile \"step\""],
    );
    bad(&t, SWE_1D, &["initial.density[0].amplitude=-2.0"], &["[[initial.density]]", "must be >= 0"]);
    bad(&t, SWE_1D, &["initial.density[1].amplitude=nan"], &["initial.density[1].amplitude = NaN", "finite"]);
    let peakon = format!("{SWE_1D}\n[[initial.peakons]]\nposition = [0.3]\nmomentum = [1.0]\n");
    bad(&t, &peakon, &[], &["[[initial.peakons]]", "carry no mass"]);
    bad(&t, SWE_1D, &["output.diagnostics=[\"peakons\"]"], &["output.diagnostics = \"peakons\"", "allowed"]);
    bad(&t, SWE_1D, &["output.plots=[\"density\"]"], &["output.plots = \"density\"", "2D"]);
    // Mass files.
    write_npy_f64(&t.path("q.npy"), &[3, 1], &[0.1, 0.4, 0.7]);
    write_npy_f64(&t.path("p.npy"), &[3, 1], &[0.0, 0.0, 0.0]);
    let files = |m: &str| {
        format!(
            "[model]\nname = \"shallow-water\"\ng = 1.0\n[domain]\nlength = [1.0]\ncells = [8]\n[initial]\nq_file = \"q.npy\"\np_file = \"p.npy\"\n{m}[time]\ndt = 0.01\nsteps = 2\n"
        )
    };
    bad(&t, &files(""), &[], &["initial.q_file is given without initial.m_file"]);
    write_npy_f64(&t.path("m_neg.npy"), &[3], &[1.0, -1.0, 1.0]);
    bad(&t, &files("m_file = \"m_neg.npy\"\n"), &[], &["initial.m_file", "particle 1", "-1", ">= 0"]);
    write_npy_f64(&t.path("m_2d.npy"), &[3, 1], &[1.0, 1.0, 1.0]);
    bad(&t, &files("m_file = \"m_2d.npy\"\n"), &[], &["initial.m_file", "shape [3, 1]", "(n_p,)"]);
    write_npy_f64(&t.path("m_short.npy"), &[2], &[1.0, 1.0]);
    bad(&t, &files("m_file = \"m_short.npy\"\n"), &[], &["has 2 masses", "3 particles"]);
    bad(&t, &files("m_file = \"none.npy\"\n"), &[], &["initial.m_file", "none.npy"]);
}

#[test]
fn list_shows_every_model_with_its_keys() {
    let out = ok(&vpm(&["list"]));
    for needle in
        ["epdiff-h1 ", "epdiff-h1-potential", "shallow-water", "smoothing", "gravity", "dispersion-error"]
    {
        assert!(out.contains(needle), "vpm list lacks {needle:?}:\n{out}");
    }
}

#[test]
fn sweep_writes_its_table_and_plot() {
    let t = Tmp::new("sweep");
    let scene = format!(
        "{}\n[sweep]\nresult = \"energy-drift\"\nx = \"time.dt\"\n[sweep.vary]\n\"time.dt\" = [0.01, 0.005]\n\"time.steps\" = [10, 20]\n",
        SWE_1D.replace("plots = [\"rho\"]", "plots = []")
    );
    let sp = t.write("sweep.toml", &scene);
    let out = t.path("sw");
    let text = ok(&vpm(&["sweep", sp.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    assert!(text.contains("fitted slope"), "{text}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(out.join("sweep.png").exists() && out.join("run01/diagnostics.csv").exists());
    // Energy drift of a symplectic scheme falls at second order in Δt.
    let e: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(5).unwrap().parse().unwrap()).collect();
    let order = (e[0] / e[1]).log2();
    assert!((1.7..2.3).contains(&order), "energy drift order {order}: {csv}");
    // Issue #22: the plot's x in the scene's units (x_scale), its y label in words, a tick at
    // each run and the reference slope of the expected order; the runs are the same ones.
    let labelled = scene.replace(
        "x = \"time.dt\"\n",
        "x = \"time.dt\"\nx_scale = 100.0\nx_label = \"steps per unit time / 1e4\"\ny_label = \"energy drift, relative\"\norder = 2\n",
    );
    let sp2 = t.write("labelled.toml", &labelled);
    ok(&vpm(&["sweep", sp2.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    let csv2 = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let xs: Vec<f64> = csv2.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    assert_eq!(xs, [1.0, 0.5], "x = 100 × time.dt: {csv2}");
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    for s in ["energy drift, relative", "steps per unit time / 1e4", "order 2: slope 2", "\n0.5\n", "\n1\n"] {
        assert!(svg.contains(s), "sweep.svg lacks {s:?}");
    }
    let bad_scale = scene.replace("x = \"time.dt\"\n", "x = \"time.dt\"\nx_scale = -1.0\n");
    let o = vpm(&[
        "sweep",
        t.write("neg.toml", &bad_scale).to_str().unwrap(),
        "--out",
        t.path("neg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.x_scale = -1: must be a positive finite number"), "{}", stderr(&o));
    // A sweep whose lists differ in length is refused before anything runs.
    let bad = scene.replace("\"time.steps\" = [10, 20]", "\"time.steps\" = [10]");
    let sp = t.write("bad.toml", &bad);
    let o = vpm(&["sweep", sp.to_str().unwrap(), "--out", t.path("bad").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("one value per run"), "{}", stderr(&o));
    assert!(!t.path("bad").exists());

    // Issue #22: a rerun reuses only whole runs: one whose diagnostics.csv was cut short is
    // run again, and the table then holds its whole result again.
    let log = out.join("run01/diagnostics.csv");
    let whole = std::fs::read_to_string(&log).unwrap();
    let cut: String = whole.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(&log, &cut).unwrap();
    let sp = t.write("sweep.toml", &scene);
    ok(&vpm(&["sweep", sp.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    assert_eq!(std::fs::read_to_string(&log).unwrap(), whole, "the cut run was run again");
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap().lines().count(), 3);
    // The user's own sweep.csv in a sweep folder is never overwritten: refused, untouched.
    let mine = t.path("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("sweep.csv"), "my table\n").unwrap();
    let o = vpm(&["sweep", sp.to_str().unwrap(), "--out", mine.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.csv exists and was not written by vpm sweep"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(mine.join("sweep.csv")).unwrap(), "my table\n");
    assert!(!mine.join("run00").exists(), "nothing ran");
}
