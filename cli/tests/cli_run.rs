//! `vpm run`, `check`, `list`, `plot` and the demo on small scenes: the output layout,
//! `--set`, shapes, input order, atomic writes, plots, VTK, pay-for-what-you-ask.

mod cli_support;
use cli_support::*;

fn run(t: &Tmp, scene: &str, out: &str, sets: &[&str]) -> std::path::PathBuf {
    let sp = t.write("scene.toml", scene);
    let out = t.path(out);
    let mut args = vec!["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    ok(&vpm(&args));
    out
}

fn no_temporaries(dir: &std::path::Path) {
    for f in files_under(dir) {
        assert!(!f.contains(".tmp"), "temporary file left: {f}");
    }
}

#[test]
fn output_layout_1d() {
    let t = Tmp::new("layout1");
    let out = run(&t, SCENE_1D, "out", &[]);
    let files = files_under(&out);
    for f in [
        "scene.toml",
        "run.json",
        "diagnostics.csv",
        "peakons.csv",
        "pj.csv",
        "final/q.npy",
        "final/p.npy",
        "final/u.npy",
        "final/j.npy",
    ] {
        assert!(files.contains(&f.to_string()), "missing {f}: {files:?}");
    }
    for s in [0, 5, 10, 15, 20] {
        for f in ["q", "p", "u", "j"] {
            assert!(files.contains(&format!("snapshots/{f}_{s:06}.npy")), "missing {f} at {s}");
        }
    }
    assert!(!files.iter().any(|f| f.starts_with("final/index")), "every particle integrated here");
    no_temporaries(&out);
    assert_eq!(npy_header(&out.join("final/q.npy")), ("<f8".into(), vec![64, 1]));
    assert_eq!(npy_header(&out.join("final/j.npy")), ("<f8".into(), vec![64, 1, 1]));
    assert_eq!(npy_header(&out.join("snapshots/u_000010.npy")), ("<f8".into(), vec![32, 1]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let mut lines = diag.lines();
    assert_eq!(lines.next().unwrap(), "step,t,energy,momentum_0,iterations,residual,pj_drift");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.iter().map(|r| r[0] as u64).collect::<Vec<_>>(), vec![0, 5, 10, 15, 20]);
    for r in &rows {
        assert!(r[6] < 1e-12, "P.J drift {}", r[6]);
        assert!((r[2] - rows[0][2]).abs() < 1e-3 * rows[0][2], "energy");
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    for k in [
        "version",
        "git",
        "command_line",
        "threads",
        "start_time",
        "end_time",
        "wall_time_s",
        "steps_per_second",
    ] {
        assert!(!run[k].is_null(), "run.json lacks {k}: {run}");
    }
    assert_eq!(run["status"], "finished");
    // The resolved scene is a valid scene and runs again identically.
    let sp = out.join("scene.toml");
    let again = t.path("again");
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", again.to_str().unwrap(), "--quiet"]));
    assert_eq!(
        std::fs::read(out.join("final/q.npy")).unwrap(),
        std::fs::read(again.join("final/q.npy")).unwrap()
    );
}

#[test]
fn output_layout_2d_plots_vtk_and_pay_for_what_you_ask() {
    let t = Tmp::new("layout2");
    let out = run(&t, SCENE_2D, "out", &["output.vtk=true"]);
    let files = files_under(&out);
    for p in ["speed", "pj", "circulation", "loop", "line-elements", "energy"] {
        let f = out.join(format!("plots/{p}.png"));
        let b = std::fs::read(&f).unwrap_or_else(|_| panic!("missing plot {p}: {files:?}"));
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{p}.png is a PNG");
    }
    assert_eq!(npy_header(&out.join("final/u.npy")).1, vec![16, 16, 2]);
    assert_eq!(npy_header(&out.join("snapshots/u_000010.npy")).1, vec![16, 16, 2]);
    // Zero-momentum particles off the loop are not integrated; final/ says which are.
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let (total, integ) =
        (info["particles_total"].as_u64().unwrap(), info["particles_integrated"].as_u64().unwrap());
    assert_eq!(total, 1024);
    assert!(integ < total / 2, "{integ} of {total}");
    let (_, ishape) = npy_header(&out.join("final/index.npy"));
    assert_eq!(ishape, vec![integ as usize]);
    assert_eq!(npy_header(&out.join("final/j.npy")).1, vec![integ as usize, 2, 2]);
    assert!(files.contains(&"vtk/run.pvd".to_string()));
    assert!(
        files.contains(&"vtk/u_000020.vti".to_string())
            && files.contains(&"vtk/particles_000020.vtp".to_string())
    );
    let pvd = std::fs::read_to_string(out.join("vtk/run.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 2 * 5);
    no_temporaries(&out);
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let head = diag.lines().next().unwrap();
    assert_eq!(head, "step,t,energy,momentum_0,momentum_1,iterations,residual,pj_drift,circulation");
    let circ: Vec<f64> =
        diag.lines().skip(1).map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    assert!(circ[0].abs() > 0.0);
    for c in &circ {
        assert!((c - circ[0]).abs() <= 1e-12 * circ[0].abs(), "circulation {c} vs {}", circ[0]);
    }

    // Without P.J / loop outputs: no J, fewer particles; with tracers: every particle.
    let lean = run(&t, SCENE_2D, "lean", &["output.diagnostics=[]", "output.plots=[]", "output.loops=[]"]);
    let rl: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(lean.join("run.json")).unwrap()).unwrap();
    assert!(rl["particles_integrated"].as_u64().unwrap() < integ);
    assert!(!lean.join("final/j.npy").exists(), "J is not tracked unless asked for");
    assert_eq!(
        std::fs::read_to_string(lean.join("diagnostics.csv")).unwrap().lines().next().unwrap(),
        "step,t,energy,momentum_0,momentum_1,iterations,residual"
    );
    let all = run(&t, SCENE_2D, "all", &["output.diagnostics=[]", "output.plots=[]", "output.tracers=true"]);
    let ra: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(all.join("run.json")).unwrap()).unwrap();
    assert_eq!(ra["particles_integrated"].as_u64().unwrap(), 1024);
    assert!(!all.join("final/index.npy").exists());
    // Dropping zero-momentum particles is exact: the grid velocity agrees to round-off.
    let (ul, ua) = (npy_f64(&lean.join("final/u.npy")), npy_f64(&all.join("final/u.npy")));
    let scale = ua.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (a, b) in ul.iter().zip(&ua) {
        assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
    }
}

#[test]
fn set_overrides() {
    let t = Tmp::new("set");
    let out = run(
        &t,
        SCENE_1D,
        "out",
        &[
            "domain.cells=[48]",
            "time.steps=4",
            "output.every=2",
            "time.scheme=implicit-midpoint",
            "solver.kind=\"newton\"",
        ],
    );
    assert_eq!(npy_header(&out.join("final/u.npy")).1, vec![48, 1]);
    let scene = std::fs::read_to_string(out.join("scene.toml")).unwrap();
    assert!(
        scene.contains("cells = [48]") && scene.contains("implicit-midpoint") && scene.contains("newton"),
        "{scene}"
    );
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert_eq!(diag.lines().count(), 1 + 3);
    // t_end instead of steps.
    let out = run(&t, &SCENE_1D.replace("steps = 20", "t_end = 0.2"), "tend2", &["output.every=1"]);
    assert_eq!(std::fs::read_to_string(out.join("diagnostics.csv")).unwrap().lines().count(), 1 + 5);
}

#[test]
fn particles_in_input_order() {
    let t = Tmp::new("order");
    // Particles given out of spatial order, two with zero momentum (dropped from the
    // integrated set): final/ keeps input order and index.npy names them.
    let q = [1.7, 0.3, 1.1, 0.9, 0.2, 1.5, 0.6, 0.8];
    let p = [0.1, 0.0, 0.0, 0.0, -0.05, 0.02, 0.03, 0.0, 0.0, 0.0, 0.04, 0.01, 0.0, 0.0, 0.0, 0.0];
    let q2: Vec<f64> = q.iter().zip(q.iter().rev()).flat_map(|(a, b)| [*a, *b]).collect();
    write_npy_f64(&t.path("q.npy"), &[8, 2], &q2);
    write_npy_f64(&t.path("p.npy"), &[8, 2], &p);
    let scene = "[model]\nalpha = 0.3\n[domain]\nlength = [2.0, 2.0]\ncells = [8, 8]\n[initial]\nq_file = \"q.npy\"\np_file = \"p.npy\"\n\
        [time]\ndt = 0.01\nsteps = 3\n[output]\nevery = 3\n";
    let out = run(&t, scene, "out", &[]);
    let idx_bytes = std::fs::read(out.join("final/index.npy")).unwrap();
    let hl = u16::from_le_bytes([idx_bytes[8], idx_bytes[9]]) as usize;
    let idx: Vec<i64> =
        idx_bytes[10 + hl..].chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(idx, vec![0, 2, 3, 5]);
    let qf = npy_f64(&out.join("final/q.npy"));
    for (k, &b) in idx.iter().enumerate() {
        for a in 0..2 {
            assert!((qf[k * 2 + a] - q2[b as usize * 2 + a]).abs() < 0.05, "particle {b} moved too far");
        }
    }
    // With q asked for, every particle is advected and written in input order.
    let out = run(&t, scene, "all", &["output.fields=[\"q\"]"]);
    assert!(!out.join("final/index.npy").exists());
    let qf = npy_f64(&out.join("final/q.npy"));
    assert_eq!(qf.len(), 16);
    assert_ne!(qf[2..4], q2[2..4], "zero-momentum particle 1 is a tracer: it moves with the flow");
    let pf = npy_f64(&out.join("final/p.npy"));
    assert_eq!(pf[2..4], [0.0, 0.0], "and its momentum stays exactly zero");
}

#[test]
fn check_list_and_plot_commands() {
    let t = Tmp::new("cmds");
    let sp = t.write("scene.toml", SCENE_2D);
    let s = ok(&vpm(&["check", sp.to_str().unwrap(), "--set", "domain.cells=[20, 20]"]));
    assert!(s.contains("cells = [20, 20]"), "{s}");
    for k in ["particles", "grid nodes      400", "steps           20", "memory"] {
        assert!(s.contains(k), "check lacks {k}: {s}");
    }
    let l = ok(&vpm(&["list"]));
    for k in [
        "symplectic-euler-a",
        "composition-4",
        "fixed-point",
        "newton",
        "auto",
        "bspline4",
        "sech2",
        "tophat",
        "circulation",
        "peakons",
        "line-elements",
    ] {
        assert!(l.contains(k), "list lacks {k}");
    }
    let out = run(&t, SCENE_2D, "out", &["output.plots=[\"energy\"]"]);
    std::fs::remove_dir_all(out.join("plots")).unwrap();
    let p = ok(&vpm(&["plot", out.to_str().unwrap()]));
    assert!(p.contains("energy.png"));
    assert!(out.join("plots/energy.png").exists());
}

#[test]
fn demo_without_arguments() {
    let t = Tmp::new("demo");
    let start = std::time::Instant::now();
    let s = ok(&vpm_in(&t.0, &[]));
    assert!(start.elapsed().as_secs() < 60);
    assert!(s.contains("runs/demo"), "{s}");
    for f in ["final/u.npy", "plots/u.png", "plots/energy.png", "diagnostics.csv", "peakons.csv"] {
        assert!(t.path("runs/demo").join(f).exists(), "demo lacks {f}");
    }
}

/// `vpm plot DIR --set` draws other plot times, plots or colour scales from the snapshots the
/// run wrote, and leaves the run (its scene.toml) as it is; a time without a snapshot names
/// the steps there are, a key that changes the run is refused.
#[test]
fn plot_set_redraws_other_times_and_scales_but_never_the_run() {
    let t = Tmp::new("plotset");
    let out = run(&t, SCENE_2D, "out", &["output.plots=[\"speed\"]"]);
    let dir = out.to_str().unwrap();
    let scene = std::fs::read(out.join("scene.toml")).unwrap();
    let svg = || std::fs::read_to_string(out.join("plots/speed.svg")).unwrap();
    // Three maps (t = 0, 0.1, 0.2) and one shared colour bar, each an embedded image.
    assert_eq!(svg().matches("<image").count(), 3 + 1);
    ok(&vpm(&["plot", dir, "--set", "output.plot_times=[0.05, 0.15]"]));
    let s = svg();
    assert!(s.contains("t = 0.05") && s.contains("t = 0.15") && !s.contains("t = 0.1\n"), "{}", &s[..400]);
    assert_eq!(s.matches("<image").count(), 2 + 1);
    ok(&vpm(&["plot", dir, "--set", "output.map_scale=per-panel"]));
    assert_eq!(svg().matches("<image").count(), 3 + 3, "a colour bar per panel");
    let bad = |set: &str, needles: &[&str]| {
        let o = vpm(&["plot", dir, "--set", set]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {e}");
        for n in needles {
            assert!(e.contains(n), "{set}: lacks {n:?}: {e}");
        }
    };
    bad("output.plot_times=[0.03]", &["no u snapshot of step 3", "at steps 0, 5, 10, 15, 20"]);
    bad("time.dt=1", &["\"time.dt\" changes the run, not its plots"]);
    bad("output.map_scale=each", &["output.map_scale", "per-panel"]);
    assert_eq!(std::fs::read(out.join("scene.toml")).unwrap(), scene, "the run's scene is never rewritten");
}
