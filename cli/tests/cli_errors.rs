//! Every class of invalid input exits with status 2 and one clear message naming the key or
//! file, the value and what is allowed — never a panic.

mod cli_support;
use cli_support::*;

/// `vpm run SCENE --out OUT --quiet --set S...` for the scene text `scene` in `tmp`.
fn run_with(tmp: &Tmp, scene: &str, out: &str, sets: &[&str]) -> std::process::Output {
    let sp = tmp.write("scene.toml", scene);
    let out = tmp.path(out);
    let mut args = vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    vpm(&args)
}

/// Run `vpm run` on `scene` with `sets`; expect exit 2 and every needle in the message.
fn bad(tmp: &Tmp, scene: &str, sets: &[&str], needles: &[&str]) {
    let o = run_with(tmp, scene, "out", sets);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "sets {sets:?}: expected exit 2, got {:?}; stderr: {err}",
        o.status.code()
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one message expected: {err}");
    for n in needles {
        assert!(err.contains(n), "sets {sets:?}: message lacks {n:?}: {err}");
    }
}

#[test]
fn wrong_types() {
    let t = Tmp::new("types");
    bad(
        &t,
        SCENE_1D,
        &["time.dt=\"fast\""],
        &["--set time.dt=\"fast\"", "key \"time.dt\" must be a number, not the string \"fast\""],
    );
    bad(&t, SCENE_1D, &["domain.cells=32"], &["key \"domain.cells\" must be an array, e.g. [1, 2], not 32"]);
    bad(&t, SCENE_1D, &["output.every=1.5"], &["output.every"]);
    bad(&t, SCENE_1D, &["model=3"], &["model"]);
}

#[test]
fn non_positive_numbers() {
    let t = Tmp::new("nonpos");
    bad(&t, SCENE_1D, &["time.dt=0"], &["time.dt = 0", "positive"]);
    bad(&t, SCENE_1D, &["time.dt=-0.1"], &["time.dt = -0.1", "positive"]);
    bad(&t, SCENE_1D, &["domain.cells=[0]"], &["domain.cells[0] = 0", "positive integer"]);
    bad(&t, SCENE_1D, &["domain.cells=[-4]"], &["domain.cells[0] = -4"]);
    bad(&t, SCENE_1D, &["domain.length=[0.0]"], &["domain.length[0] = 0", "positive"]);
    bad(&t, SCENE_1D, &["domain.length=[-1.0]"], &["domain.length[0] = -1"]);
    bad(&t, SCENE_1D, &["model.alpha=0"], &["model.alpha = 0", "positive"]);
    bad(&t, SCENE_1D, &["model.alpha=-1"], &["model.alpha = -1"]);
    bad(&t, SCENE_1D, &["solver.tol=0"], &["solver.tol = 0", "positive"]);
    bad(&t, SCENE_1D, &["solver.tol=-1e-9"], &["solver.tol"]);
    bad(&t, SCENE_1D, &["solver.max_iter=0"], &["solver.max_iter = 0"]);
    bad(&t, SCENE_1D, &["time.steps=0"], &["time.steps = 0"]);
    bad(&t, SCENE_1D, &["output.every=0"], &["output.every = 0"]);
    bad(&t, SCENE_1D, &["time.dt=nan"], &["time.dt = NaN"]);
    bad(&t, SCENE_1D, &["time.dt=inf"], &["time.dt = inf"]);
}

#[test]
fn grid_too_small_for_basis() {
    let t = Tmp::new("grid");
    bad(&t, SCENE_1D, &["domain.cells=[3]"], &["domain.cells[0] = 3", "bspline3", "at least 4"]);
    bad(
        &t,
        SCENE_1D,
        &["domain.cells=[4]", "discretization.basis=\"bspline4\""],
        &["bspline4", "at least 5"],
    );
}

#[test]
fn dimension_mismatches() {
    let t = Tmp::new("dims");
    bad(&t, SCENE_1D, &["domain.cells=[32, 32]"], &["domain.cells has 2 entries", "domain.length has 1"]);
    bad(
        &t,
        SCENE_1D,
        &["domain.length=[1.0, 2.0, 3.0, 4.0]", "domain.cells=[8, 8, 8, 8]"],
        &["dimension must be 1, 2 or 3"],
    );
    bad(&t, SCENE_1D, &["particles.per_axis=[8, 8]"], &["particles.per_axis", "1-dimensional"]);
    bad(&t, SCENE_2D, &["domain.cells=[16]"], &["domain.cells has 1 entries"]);
    let s = SCENE_1D.replace("center = [3.0]", "center = [3.0, 1.0]");
    bad(&t, &s, &[], &["initial.momentum[0].center", "2 entries", "1-dimensional"]);
    bad(&t, SCENE_1D, &["output.plots=[\"speed\"]"], &["output.plots", "speed", "2D"]);
}

#[test]
fn unknown_names() {
    let t = Tmp::new("names");
    bad(
        &t,
        SCENE_1D,
        &["time.scheme=stormer-verlett"],
        &["time.scheme", "stormer-verlett", "did you mean \"stormer-verlet\"", "allowed:"],
    );
    bad(&t, SCENE_1D, &["solver.kind=newtn"], &["solver.kind", "did you mean \"newton\"", "fixed-point"]);
    bad(&t, SCENE_1D, &["discretization.basis=bspline7"], &["discretization.basis", "bspline7", "bspline1"]);
    // discretization.fe chose nothing (the elements are the model's) and is gone.
    bad(&t, SCENE_1D, &["discretization.fe=\"p1\""], &["discretization.fe", "no longer a key", "remove"]);
    bad(&t, SCENE_1D, &["model.name=epdiff-l2"], &["model.name", "epdiff-h1"]);
    bad(
        &t,
        SCENE_1D,
        &["output.fields=[\"q\", \"velocity\"]"],
        &["output.fields", "velocity", "allowed: q, p, u, j"],
    );
    bad(
        &t,
        SCENE_1D,
        &["output.diagnostics=[\"energie\"]"],
        &["output.diagnostics", "did you mean \"energy\""],
    );
    bad(&t, SCENE_1D, &["output.plots=[\"enrgy\"]"], &["output.plots", "did you mean \"energy\""]);
}

#[test]
fn misspelt_keys() {
    let t = Tmp::new("keys");
    bad(&t, SCENE_1D, &["time.dtt=0.1"], &["unknown key \"time.dtt\"", "did you mean \"time.dt\""]);
    bad(&t, SCENE_1D, &["solver.tolerance=1e-9"], &["solver.tolerance", "did you mean \"solver.tol\""]);
    let s = SCENE_1D.replace("[domain]", "[domian]");
    bad(&t, &s, &[], &["domian", "did you mean \"domain\""]);
    let s = SCENE_1D.replace("every = 5", "evrey = 5");
    bad(&t, &s, &[], &["output.evrey", "did you mean \"output.every\""]);
    let s = SCENE_1D.replace("profile = \"sech2\"", "profil = \"sech2\"");
    bad(&t, &s, &[], &["profil", "did you mean"]);
    let s = SCENE_1D.replace("dt = 0.05\n", "");
    bad(&t, &s, &[], &["missing required key \"time.dt\""]);
}

#[test]
fn empty_binary_and_missing_scene_files() {
    let t = Tmp::new("files");
    bad(&t, "", &[], &["empty"]);
    bad(&t, "  \n# only a comment\n", &[], &["empty"]);
    bad(&t, "\u{0}\u{1}\u{2}binary", &[], &["binary"]);
    bad(&t, "[model\nalpha = ", &[], &["invalid TOML"]);
    let o = vpm(&["run", t.path("nope.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.toml"), "{}", stderr(&o));
    let sp = t.write("bin.toml", "x");
    std::fs::write(&sp, [0xff, 0xfe, 0x00, 0x41]).unwrap();
    let o = vpm(&["check", sp.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("binary"), "{}", stderr(&o));
}

fn file_scene(q: &str, p: &str) -> String {
    format!(
        "[model]\nalpha = 1.0\n[domain]\nlength = [2.0, 2.0]\ncells = [8, 8]\n[initial]\nq_file = \"{q}\"\np_file = \"{p}\"\n\
         [time]\ndt = 0.01\nsteps = 2\n"
    )
}

#[test]
fn particle_files() {
    let t = Tmp::new("npy");
    let good = [0.1, 0.2, 0.5, 0.5, 1.0, 1.5];
    write_npy_f64(&t.path("q.npy"), &[3, 2], &good);
    write_npy_f64(&t.path("p.npy"), &[3, 2], &good);
    // Relative paths resolve against the scene's folder: this one runs.
    let sp = t.write("ok.toml", &file_scene("q.npy", "p.npy"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", t.path("ok").to_str().unwrap(), "--quiet"]));

    bad(&t, &file_scene("missing.npy", "p.npy"), &[], &["initial.q_file", "missing.npy", "cannot read"]);
    write_npy_f64(&t.path("q3.npy"), &[2, 3], &good);
    bad(&t, &file_scene("q3.npy", "p.npy"), &[], &["initial.q_file", "shape [2, 3]", "(n_p, 2)"]);
    let ints: Vec<u8> = (0..6i64).flat_map(|x| x.to_le_bytes()).collect();
    write_npy(&t.path("qi.npy"), "<i8", &[3, 2], &ints);
    bad(&t, &file_scene("qi.npy", "p.npy"), &[], &["initial.q_file", "dtype", "<i8", "float64"]);
    let f4: Vec<u8> = (0..6).flat_map(|x| (x as f32).to_le_bytes()).collect();
    write_npy(&t.path("qf.npy"), "<f4", &[3, 2], &f4);
    bad(&t, &file_scene("qf.npy", "p.npy"), &[], &["dtype", "<f4"]);
    write_npy_f64(&t.path("qn.npy"), &[3, 2], &[0.1, f64::NAN, 0.5, 0.5, 1.0, 1.5]);
    bad(&t, &file_scene("qn.npy", "p.npy"), &[], &["initial.q_file", "NaN", "finite"]);
    write_npy_f64(&t.path("pinf.npy"), &[3, 2], &[0.1, 0.2, f64::INFINITY, 0.5, 1.0, 1.5]);
    bad(&t, &file_scene("q.npy", "pinf.npy"), &[], &["initial.p_file", "inf", "finite"]);
    write_npy_f64(&t.path("p2.npy"), &[2, 2], &good[..4]);
    bad(&t, &file_scene("q.npy", "p2.npy"), &[], &["3 particles", "2", "must match"]);
    std::fs::write(t.path("junk.npy"), b"not an npy file").unwrap();
    bad(&t, &file_scene("junk.npy", "p.npy"), &[], &["initial.q_file", "not a valid NPY"]);
    let s = file_scene("q.npy", "p.npy").replace("p_file = \"p.npy\"\n", "");
    bad(&t, &s, &[], &["initial.p_file", "give both"]);
}

#[test]
fn unwritable_output_folder() {
    let t = Tmp::new("out");
    let sp = t.write("scene.toml", SCENE_1D);
    let file = t.write("a_file", "x");
    let under_file = file.join("sub");
    for out in [&file, &under_file] {
        let o = vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("output folder"), "{}", stderr(&o));
    }
    // A non-empty folder that is not a run folder is refused, not overwritten.
    std::fs::create_dir_all(t.path("busy")).unwrap();
    t.write("busy/precious.txt", "keep me");
    let o = vpm(&["run", sp.to_str().unwrap(), "--out", t.path("busy").to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a vpm run folder"), "{}", stderr(&o));
    assert!(t.path("busy/precious.txt").exists());
}

#[test]
fn bad_set_syntax_and_usage() {
    let t = Tmp::new("set");
    bad(&t, SCENE_1D, &["time.dt"], &["--set", "key=value"]);
    bad(&t, SCENE_1D, &["time..dt=1"], &["empty key"]);
    bad(&t, SCENE_1D, &["time.dt.x=1"], &["time.dt is not a table"]);
    let o = vpm(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
    let o = vpm(&["resume", t.path("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a vpm run folder"));
}

#[test]
fn solver_failure_flushes_and_checkpoints() {
    let t = Tmp::new("fail");
    let out = t.path("out");
    let o = run_with(&t, SCENE_1D, "out", &["solver.max_iter=1", "solver.tol=1e-15"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("solver failure") && err.contains("step 0"), "{err}");
    assert!(!err.contains("panicked"));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert_eq!(diag.lines().count(), 2, "header and the step-0 row: {diag}");
    assert!(out.join("checkpoints/ckpt_000000.bin").exists());
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["status"], "failed");
}

/// Both `run` and `check` refuse `sets` with exit 2 and every needle in the message.
fn bad_run_and_check(tmp: &Tmp, scene: &str, sets: &[&str], needles: &[&str]) {
    bad(tmp, scene, sets, needles);
    let sp = tmp.write("check.toml", scene);
    let mut args = vec!["check", sp.to_str().unwrap()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = vpm(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "check {sets:?}: expected exit 2; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "check {sets:?}: message lacks {n:?}: {err}");
    }
}

/// Sizes the README allows but the machine cannot hold (they used to panic with a capacity
/// overflow, allocate gigabytes, or pass `check` and fail late): refused up front, by `check`
/// too, with the key named.
#[test]
fn sizes_bounded_by_the_machine() {
    let t = Tmp::new("sizes");
    let lp = |n: &str| format!("output.loops=[{{center = [0.5, 0.5], radius = 0.25, points = {n}}}]");
    bad_run_and_check(
        &t,
        SCENE_2D,
        &[&lp("1000000000")],
        &["output.loops[0].points = 1000000000", "at most"],
    );
    bad_run_and_check(&t, SCENE_2D, &[&lp("9223372036854775807")], &["output.loops[0].points", "at most"]);
    // Found by the fuzzer (case 8237 of seed 14): a loop far larger than the box used to
    // pass and then spend minutes rasterizing its plot.
    bad_run_and_check(
        &t,
        SCENE_2D,
        &["output.loops=[{center = [0.5, 0.5], radius = 1e9, points = 100000}]"],
        &["output.loops[0].radius = 1000000000", "fit in the periodic box"],
    );
    bad_run_and_check(&t, SCENE_1D, &["model.peakons_max=1000000000"], &["model.peakons_max", "at most"]);
    // The key moved from [output] (the driver's) to the EPDiff models' [model] keys.
    bad_run_and_check(&t, SCENE_1D, &["output.peakons_max=4"], &["unknown key \"output.peakons_max\""]);
    let times: Vec<String> = (0..8000).map(|i| format!("{}", i as f64 * 1e-4)).collect();
    let pt = format!("output.plot_times=[{}]", times.join(","));
    bad_run_and_check(&t, SCENE_1D, &[&pt], &["output.plot_times has 8000 times", "at most"]);
    bad_run_and_check(
        &t,
        SCENE_2D,
        &["particles.per_axis=[40000, 20000]"],
        &["particles.per_axis", "GiB of memory at its peak"],
    );
    // The default lattice (2 per cell per axis) of a large grid.
    let no_per_axis = SCENE_2D.replace("per_axis = [32, 32]\n", "");
    bad_run_and_check(
        &t,
        &no_per_axis,
        &["domain.cells=[20000, 20000]"],
        &["domain.cells", "default", "GiB of memory at its peak"],
    );
}

/// Damaged or hostile files: an NPY header claiming 4 GB in a tiny file, a FIFO as the
/// scene, a 13 000-deep `--set` key.
#[test]
fn hostile_files_and_keys() {
    let t = Tmp::new("hostile");
    write_npy(&t.path("huge.npy"), "<f8", &[268_435_456, 2], &[]);
    write_npy_f64(&t.path("p.npy"), &[3, 2], &[0.1; 6]);
    bad(
        &t,
        &file_scene("huge.npy", "p.npy"),
        &[],
        &["initial.q_file", "header claims shape", "holds 0 bytes"],
    );
    let fifo = t.path("fifo.toml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if made {
        let o = vpm(&["check", fifo.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "FIFO scene: {}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    }
    let deep = format!("{}=1", vec!["a"; 13_000].join("."));
    bad(&t, SCENE_1D, &[&deep], &["--set", "dotted parts"]);
}

/// `vpm plot` on a run folder whose snapshot has the wrong size says which file, and does
/// not panic (it used to index out of bounds).
#[test]
fn plot_refuses_a_damaged_snapshot() {
    let t = Tmp::new("plotdamage");
    let out = t.path("run");
    ok(&run_with(&t, SCENE_2D, "run", &["output.plots=[\"speed\"]"]));
    let snap = std::fs::read_dir(out.join("snapshots"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("u_")))
        .expect("a u snapshot");
    write_npy_f64(&snap, &[3], &[0.0; 3]);
    let o = vpm(&["plot", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(err.contains("holds 3 values"), "{err}");
}

/// A scene with no momentum anywhere is refused by `check` as by `run` (it used to pass
/// `check` and fail `run`).
#[test]
fn zero_momentum_everywhere_fails_check_too() {
    let t = Tmp::new("zeromom");
    let zero = "initial.momentum=[{profile = \"constant\", amplitude = [0.0]}]";
    bad_run_and_check(
        &t,
        SCENE_1D,
        &[zero, "output.fields=[\"u\"]"],
        &["scene file", "zero momentum", "nothing would move"],
    );
}

/// Extreme domain lengths are refused by `check` and `run` naming `domain.length` (they used
/// to pass `check` and fail in the initial condition or the model build, blaming
/// `model.alpha` or a particle volume, without the scene file's name).
#[test]
fn extreme_domain_lengths_name_the_length_and_the_scene_file() {
    let t = Tmp::new("lengths");
    for l in ["1e-300", "1e300"] {
        bad_run_and_check(
            &t,
            SCENE_1D,
            &[&format!("domain.length=[{l}]")],
            &["scene file", &format!("domain.length[0] = {l}"), "grid spacing", "rescale"],
        );
        bad_run_and_check(
            &t,
            SCENE_2D,
            &[&format!("domain.length=[2.0, {l}]")],
            &["scene file", &format!("domain.length[1] = {l}"), "grid spacing"],
        );
    }
}

/// A peakon–antipeakon collision: P·J is conserved, so the colliding particles' momenta
/// diverge while u stays bounded, and the stage becomes unsolvable. The run fails typed
/// (exit 3, a checkpoint kept) and says that particles collide, instead of accepting the
/// unconverged steps.
#[test]
fn a_peakon_antipeakon_collision_fails_typed_naming_the_collision() {
    let t = Tmp::new("collision");
    let scene = "[model]\nname = \"epdiff-h1\"\nalpha = 1.0\n[domain]\nlength = [20.0]\ncells = [200]\n\
        [[initial.peakons]]\nposition = [8.0]\nheight = 1.0\n[[initial.peakons]]\nposition = [12.0]\nheight = -1.0\n\
        [time]\nscheme = \"stormer-verlet\"\ndt = 0.01\nt_end = 20.0\n[output]\nevery = 10\nfields = [\"p\"]\n";
    let sp = t.write("collide.toml", scene);
    let out = t.path("run");
    let o = vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "expected exit 3: {err}");
    assert!(err.contains("particles are colliding") && err.contains("max |P| has grown"), "{err}");
    assert!(std::fs::read_dir(out.join("checkpoints")).unwrap().count() > 0, "a checkpoint is kept");
    let run_json = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(run_json.contains("\"failed\""), "{run_json}");
}

/// The memory guard knows the process's address-space limit (`ulimit -v`). A 250,000-particle
/// run needs ≈ 92 MB of address space (measured: the smallest limit it succeeds under). Under
/// 60 MB it aborted on an allocation (SIGABRT) with `run.json` left at "running"; now it is
/// refused before anything is written, naming the limit, by `check` and `run` alike. Under
/// 400 MB it runs to the end.
#[test]
fn a_run_the_address_space_limit_cannot_hold_is_refused_before_it_starts() {
    let t = Tmp::new("ulimit");
    let scene = t.write("scene.toml", SCENE_2D);
    let under = |kb: u64, cmd: &str, out: &str| {
        let line = format!(
            "ulimit -v {kb} && exec \"$0\" {cmd} \"$1\" --set 'particles.per_axis=[500, 500]' --set output.tracers=true --set time.steps=2 {out}"
        );
        // Two threads: the address-space estimate grows with the pool (a stack and an
        // allocator arena per thread), and the limits below are for two.
        let o = std::process::Command::new("bash")
            .env("RAYON_NUM_THREADS", "2")
            .args(["-c", &line, BIN, scene.to_str().unwrap()])
            .output()
            .expect("bash runs");
        (o.status.code(), stderr(&o))
    };
    let out = t.path("out");
    let out_arg = format!("--quiet --out '{}'", out.display());
    for cmd in ["check", "run"] {
        let (code, err) = under(60_000, cmd, if cmd == "run" { &out_arg } else { "" });
        assert_eq!(code, Some(2), "{cmd} under 60 MB: {err}");
        assert!(err.contains("of address space") && err.contains("ulimit -v"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    assert!(!out.exists(), "a refused run writes nothing");
    let (code, err) = under(400_000, "run", &out_arg);
    assert_eq!(code, Some(0), "under 400 MB: {err}");
    let record = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(record.contains("\"finished\""), "{record}");
}
