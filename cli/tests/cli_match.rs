//! `vpm match`: landmark matching converges to gtol; J and its gradient agree with central
//! differences of J computed independently from `vpm run` shots of the template (the energy
//! from `diagnostics.csv` at t = 0, Q(T) from `final/q.npy`); exact shooting recovers a P0
//! whose shot made the target; the run folder; bad input exits 2 naming the key or file.

mod cli_support;
use cli_support::*;

use std::path::PathBuf;

const N: usize = 6;
const SIGMA: f64 = 0.1;

/// Model, domain, time and solver shared by the match and the run scenes.
const COMMON: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.15

[domain]
length = [1.0, 1.0]
cells = [16, 16]

[time]
dt = 0.1
t_end = 0.5

[solver]
kind = "newton"
tol = 1e-13
"#;

fn circle(r: f64, wobble: f64) -> Vec<f64> {
    (0..N)
        .flat_map(|i| {
            let th = std::f64::consts::TAU * i as f64 / N as f64;
            let rr = r * (1.0 + wobble * (2.0 * th).cos());
            [0.5 + rr * th.cos(), 0.5 + rr * th.sin()]
        })
        .collect()
}

/// Deterministic pseudo-random numbers in [-1, 1).
fn noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// A folder with the template and target files and a landmark matching scene.
fn setup(t: &Tmp, target: &[f64], matching: &str) -> PathBuf {
    write_npy_f64(&t.path("template.npy"), &[N, 2], &circle(0.2, 0.0));
    write_npy_f64(&t.path("target.npy"), &[N, 2], target);
    let scene = format!(
        "{COMMON}\n[matching]\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\nkind = \"landmarks\"\n{matching}\n"
    );
    t.write("match.toml", &scene)
}

/// (E(P0), Q(T)) from a `vpm run` shot of the template with momenta `p` (NPY).
fn run_shot(t: &Tmp, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[N, 2], p);
    let scene = format!(
        "{COMMON}\n[initial]\nq_file = \"template.npy\"\np_file = \"{}\"\n[output]\nevery = 5\nfields = [\"q\"]\n",
        pf.display()
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let row0 = diag.lines().nth(1).unwrap();
    let energy: f64 = row0.split(',').nth(2).unwrap().parse().unwrap();
    (energy, npy_f64(&out.join("final/q.npy")))
}

/// J(P0) = E(P0) + |Q(T) − Y|² / (2σ²) through a `vpm run` shot.
fn j_by_run(t: &Tmp, p: &[f64], target: &[f64], tag: &str) -> f64 {
    let (e, q) = run_shot(t, p, tag);
    let d2: f64 = q.iter().zip(target).map(|(a, b)| (a - b) * (a - b)).sum();
    e + d2 / (2.0 * SIGMA * SIGMA)
}

#[test]
fn gradient_agrees_with_central_differences_of_vpm_run_shots() {
    let t = Tmp::new("match-fd");
    let target = circle(0.2, 0.3);
    let p: Vec<f64> = noise(7, 2 * N).iter().map(|v| 0.02 * v).collect();
    write_npy_f64(&t.path("p_init.npy"), &[N, 2], &p);
    let sp = setup(&t, &target, &format!("sigma = {SIGMA}\nmax_iter = 0\ninitial_p_file = \"p_init.npy\""));
    let out = t.path("eval");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    let grad = npy_f64(&out.join("final/gradient.npy"));
    assert_eq!(npy_f64(&out.join("final/p0.npy")), p);
    // The objective itself, through a run shot.
    let j0 = j_by_run(&t, &p, &target, "0");
    let jm = info["objective"].as_f64().unwrap();
    assert!((j0 - jm).abs() <= 1e-12 * jm.abs(), "J: run {j0} match {jm}");
    let eps = 1e-5;
    let mut worst = 0.0f64;
    for k in 0..3 {
        let d = noise(100 + k, 2 * N);
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let d: Vec<f64> = d.iter().map(|v| v / dn).collect();
        let shift = |s: f64| p.iter().zip(&d).map(|(a, b)| a + s * eps * b).collect::<Vec<_>>();
        let jp = j_by_run(&t, &shift(1.0), &target, &format!("p{k}"));
        let jn = j_by_run(&t, &shift(-1.0), &target, &format!("m{k}"));
        let fd = (jp - jn) / (2.0 * eps);
        let an: f64 = grad.iter().zip(&d).map(|(a, b)| a * b).sum();
        let rel = (fd - an).abs() / an.abs().max(1e-3 * grad.iter().map(|g| g * g).sum::<f64>().sqrt());
        eprintln!("direction {k}: central difference {fd:.12e}, adjoint {an:.12e}, relative {rel:.2e}");
        worst = worst.max(rel);
    }
    assert!(worst <= 1e-6, "worst relative disagreement {worst:e}");
}

#[test]
fn landmark_matching_converges_to_gtol() {
    let t = Tmp::new("match-conv");
    let target = circle(0.2, 0.3);
    let sp = setup(&t, &target, "sigma = 0.05\ngtol = 1e-6\nmax_iter = 300");
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(info["program"], "vpm");
    assert_eq!(info["status"], "finished");
    assert_eq!(info["converged"], true, "{info}");
    assert_eq!(
        (&info["optimizer"], &info["optimizer_key"]),
        (&"gauss-newton".into(), &"auto".into()),
        "{info}"
    );
    assert!(info["grad_norm"].as_f64().unwrap() <= 1e-6, "{info}");
    // L-BFGS on the same problem reaches the same gtol (1e-6) and says so.
    let lb = t.path("lbfgs");
    ok(&vpm_match(&sp, &lb, &["matching.optimizer=\"lbfgs\""]));
    let li = json(&lb.join("run.json"));
    assert_eq!((&li["optimizer"], &li["converged"]), (&"lbfgs".into(), &true.into()), "{li}");
    assert!(li["grad_norm"].as_f64().unwrap() <= 1e-6, "{li}");
    let csv = std::fs::read_to_string(out.join("matching.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "iteration,objective,energy,data,grad_norm,wall_s");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    // Row 0 is the initial guess (P0 = 0: no energy), then one row per iteration.
    assert_eq!(rows.len() as u64, info["iterations"].as_u64().unwrap() + 1);
    assert_eq!((rows[0][0], rows[0][2]), (0.0, 0.0));
    assert!(rows.last().unwrap()[4] <= 1e-6 && rows[0][1] > rows.last().unwrap()[1]);
    let files = files_under(&out);
    for f in ["scene.toml", "run.json", "matching.csv", "final/p0.npy", "final/q.npy", "final/gradient.npy"] {
        assert!(files.contains(&f.to_string()), "missing {f}: {files:?}");
    }
    for f in ["plots/matching.png", "plots/matching.svg", "plots/convergence.png", "plots/convergence.svg"] {
        assert!(files.contains(&f.to_string()), "missing {f}: {files:?}");
    }
    assert!(!files.iter().any(|f| f.contains(".tmp") || f.contains(".vpm.lock")), "{files:?}");
    assert_eq!(npy_header(&out.join("final/grid_lines.npy")).1, vec![30, 120, 2]);
    // The matched shot agrees with a `vpm run` shot of the final P0, and J with run.json.
    let p0 = npy_f64(&out.join("final/p0.npy"));
    let (_, q_run) = run_shot(&t, &p0, "final");
    let q = npy_f64(&out.join("final/q.npy"));
    assert!(q.iter().zip(&q_run).all(|(a, b)| (a - b).abs() < 1e-12), "{q:?} vs {q_run:?}");
    // A rerun into the same folder keeps the user's files; a foreign folder is refused.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    ok(&vpm_match(&sp, &out, &["matching.max_iter=2"]));
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    let foreign = t.path("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("data.txt"), "x").unwrap();
    let o = vpm_match(&sp, &foreign, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a vpm run folder"), "{}", stderr(&o));
    // vpm plot re-renders a match folder.
    ok(&vpm(&["plot", out.to_str().unwrap()]));
}

#[test]
fn exact_shooting_recovers_the_momenta_that_made_the_target() {
    let t = Tmp::new("match-exact");
    write_npy_f64(&t.path("template.npy"), &[N, 2], &circle(0.2, 0.0));
    let p_true: Vec<f64> = noise(3, 2 * N).iter().map(|v| 0.02 * v).collect();
    let (_, target) = run_shot(&t, &p_true, "true");
    let sp = setup(&t, &target, "sigma = 0\ngtol = 1e-12\nmax_iter = 30");
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(info["converged"], true, "{info}");
    let p0 = npy_f64(&out.join("final/p0.npy"));
    let err = p0.iter().zip(&p_true).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = p_true.iter().map(|v| v * v).sum::<f64>().sqrt();
    eprintln!("exact shooting: {} iterations, relative error {:.2e}", info["iterations"], err / norm);
    assert!(err <= 1e-8 * norm, "relative error {:e}", err / norm);
    let csv = std::fs::read_to_string(out.join("matching.csv")).unwrap();
    assert!(csv.starts_with("iteration,residual\n"), "{csv}");
    assert!(out.join("plots/convergence.png").exists() && out.join("plots/matching.png").exists());
}

#[test]
fn bad_matching_input_exits_2_naming_the_key_or_file() {
    let t = Tmp::new("match-bad");
    let sp = setup(&t, &circle(0.2, 0.3), "sigma = 0.05");
    ok(&vpm(&["check", sp.to_str().unwrap()]));
    std::fs::write(t.path("garbled.npy"), "not an npy file").unwrap();
    write_npy_f64(&t.path("three.npy"), &[N, 3], &[0.5; 3 * N]);
    let mut nan = circle(0.2, 0.3);
    nan[3] = f64::NAN;
    write_npy_f64(&t.path("nan.npy"), &[N, 2], &nan);
    let mut outside = circle(0.2, 0.3);
    outside[4] = 1.5;
    write_npy_f64(&t.path("outside.npy"), &[N, 2], &outside);
    write_npy_f64(&t.path("five.npy"), &[N - 1, 2], &circle(0.2, 0.3)[..2 * N - 2]);
    let cases: &[(&[&str], &str)] = &[
        (&["matching.template_file=missing.npy"], "matching.template_file"),
        (&["matching.target_file=garbled.npy"], "matching.target_file"),
        (&["matching.template_file=three.npy"], "matching.template_file"),
        (&["matching.target_file=nan.npy"], "matching.target_file"),
        (&["matching.target_file=outside.npy"], "outside the box"),
        (&["matching.target_file=five.npy"], "matching.target_file"),
        (&["matching.initial_p_file=five.npy"], "matching.initial_p_file"),
        (&["matching.sigma=-1"], "matching.sigma"),
        // Issue #22: it failed at run time as "linearised stage solve reached relative residual NaN".
        (&["matching.sigma=1e-100"], "matching.sigma = 1e-100: below 1e-12"),
        (&["matching.gtol=0"], "matching.gtol"),
        (&["matching.max_iter=-3"], "matching.max_iter"),
        (&["matching.kind=\"curvs\""], "did you mean \"curves\""),
        (&["matching.optimizer=\"newton\""], "matching.optimizer = \"newton\""),
        (&["matching.kind=\"curves\"", "matching.optimizer=\"gauss-newton\""], "matching.optimizer"),
        (&["matching.sigma=0", "matching.optimizer=\"lbfgs\""], "matching.optimizer"),
        (&["matching.sigmaa=1"], "did you mean \"matching.sigma\""),
        (&["matching.kind=\"curves\"", "matching.sigma=0"], "matching.sigma"),
        // A model with density needs the template's masses (tests/cli_match_density.rs).
        (&["model.name=\"epdiff-h1-potential\"", "model.g=1.0"], "matching.mass_file: required"),
        (
            &["matching.mass_file=\"template.npy\""],
            "matching.mass_file: model.name = \"epdiff-h1\" has no advected density",
        ),
    ];
    for (sets, needle) in cases {
        refused(&t, &sp, sets, needle);
    }
    let text = std::fs::read_to_string(&sp).unwrap();
    let swe = t.write(
        "swe.toml",
        &text.replace("name = \"epdiff-h1\"\nalpha = 0.15", "name = \"shallow-water\"\ng = 1.0"),
    );
    refused(&t, &swe, &[], "matching.mass_file: required for model.name = \"shallow-water\"");
    // A scene without [matching], and `vpm run` of a matching scene.
    let plain = t.write(
        "plain.toml",
        &format!("{COMMON}\n[[initial.peakons]]\nposition = [0.5, 0.5]\nmomentum = [0.1, 0.0]\n"),
    );
    let o = vpm_match(&plain, &t.path("plain"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no [matching] section"), "{}", stderr(&o));
    let o = vpm(&["run", sp.to_str().unwrap(), "--out", t.path("run").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("vpm match"), "{}", stderr(&o));
}

#[test]
fn a_solver_failure_exits_3() {
    let t = Tmp::new("match-fail");
    let big: Vec<f64> = noise(5, 2 * N).iter().map(|v| 5.0 * v).collect();
    write_npy_f64(&t.path("big.npy"), &[N, 2], &big);
    let sp = setup(&t, &circle(0.2, 0.3), "sigma = 0.05\ninitial_p_file = \"big.npy\"");
    let out = t.path("out");
    let o = vpm_match(&sp, &out, &["solver.kind=\"fixed-point\"", "solver.max_iter=2"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("matching failed"), "{}", stderr(&o));
    assert_eq!(json(&out.join("run.json"))["status"], "failed");
}

/// Issue #22: SIGINT during `vpm match` keeps the result so far: `final/` holds the last
/// iterate and its shot, `run.json` says "interrupted" with the iteration, the lock is
/// released, exit status 130.
#[test]
fn a_signal_keeps_the_last_iterate() {
    let t = Tmp::new("match-signal");
    let sp = setup(&t, &circle(0.2, 0.3), "sigma = 0.05\ngtol = 1e-300\nmax_iter = 1000000");
    let out = t.path("out");
    let child = std::process::Command::new(BIN)
        .args(["match", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let csv = out.join("matching.csv");
    for _ in 0..3000 {
        if std::fs::read_to_string(&csv).is_ok_and(|c| c.lines().count() > 5) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted by SIGINT"), "{err}");
    let info = json(&out.join("run.json"));
    assert_eq!(info["status"], "interrupted", "{info}");
    assert_eq!(info["converged"], false, "{info}");
    let iterations = info["iterations"].as_u64().unwrap();
    assert!(iterations >= 4, "{info}");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64;
    assert_eq!(rows, iterations + 2, "header, the initial guess and one row per iteration");
    for f in ["final/p0.npy", "final/q.npy", "final/gradient.npy"] {
        assert!(out.join(f).exists(), "missing {f}");
    }
    assert!(!out.join(".vpm.lock").exists());
}

/// Issue #26's landmark problem: 24 landmarks on a circle of radius 0.15, 64² grid, α = 0.1,
/// symplectic Euler A, Δt = 0.02 to T = 1, fixed point at 1e-14.
const CIRCLE24: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.1

[domain]
length = [1.0, 1.0]
cells = [64, 64]

[time]
scheme = "symplectic-euler-a"
dt = 0.02
t_end = 1.0

[solver]
kind = "fixed-point"
tol = 1e-14
"#;

/// (E(P0), Q(T)) of a `vpm run` shot of the CIRCLE24 template `template.npy` with momenta `p`.
fn shot24(t: &Tmp, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[p.len() / 2, 2], p);
    let scene = format!(
        "{CIRCLE24}\n[initial]\nq_file = \"template.npy\"\np_file = \"{}\"\n[output]\nevery = 50\nfields = [\"q\"]\n",
        pf.display()
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let energy: f64 = diag.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    (energy, npy_f64(&out.join("final/q.npy")))
}

/// Issue #26: the problem on which L-BFGS stopped at |∇J| ≈ 1e-6 ("Search direction must be
/// a descent direction") reaches gtol = 1e-9 by Gauss–Newton (the default for landmarks), and
/// the P0 it returns is stationary by central differences of J through `vpm run` shots:
/// |dJ·d| ≤ 1e-4 |dE·d| along random directions.
#[test]
fn the_24_landmark_problem_reaches_gtol_1e_9_at_a_stationary_point() {
    let t = Tmp::new("match-gn24");
    let n = 24;
    let theta = |i: usize| std::f64::consts::TAU * i as f64 / n as f64;
    let template: Vec<f64> =
        (0..n).flat_map(|i| [0.5 + 0.15 * theta(i).cos(), 0.5 + 0.15 * theta(i).sin()]).collect();
    write_npy_f64(&t.path("template.npy"), &[n, 2], &template);
    let p_true: Vec<f64> = (0..n)
        .flat_map(|i| {
            let th = theta(i);
            [4e-4 * th.cos() * (1.0 + 0.5 * (2.0 * th).sin()), 4e-4 * th.sin()]
        })
        .collect();
    let (_, shot) = shot24(&t, &p_true, "true");
    let target: Vec<f64> = (0..n)
        .flat_map(|i| {
            let th = theta(i);
            [shot[2 * i] + 0.01 * (5.0 * th).sin(), shot[2 * i + 1] + 0.01 * (4.0 * th).cos()]
        })
        .collect();
    write_npy_f64(&t.path("target.npy"), &[n, 2], &target);
    let sigma = 0.02;
    let scene = format!(
        "{CIRCLE24}\n[matching]\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\nsigma = {sigma}\ngtol = 1e-9\nmax_iter = 500\n"
    );
    let sp = t.write("match.toml", &scene);
    let out = t.path("out");
    let o = ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    eprintln!("{o}");
    assert_eq!(info["converged"], true, "{info}");
    assert_eq!(info["optimizer"], "gauss-newton", "{info}");
    let g = info["grad_norm"].as_f64().unwrap();
    let rel = info["grad_norm_relative"].as_f64().unwrap();
    assert!(g <= 1e-9, "{info}");
    assert!((rel - g / info["grad_norm_initial"].as_f64().unwrap()).abs() <= 1e-12 * rel, "{info}");
    assert!(info["iterations"].as_u64().unwrap() <= 20, "{info}");
    // Stationarity through independent `vpm run` shots.
    let p0 = npy_f64(&out.join("final/p0.npy"));
    let j_of = |e: f64, q: &[f64]| {
        e + q.iter().zip(&target).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / (2.0 * sigma * sigma)
    };
    let (e0, q0) = shot24(&t, &p0, "p0");
    let jm = info["objective"].as_f64().unwrap();
    assert!((j_of(e0, &q0) - jm).abs() <= 1e-12 * jm, "J: run {} match {jm}", j_of(e0, &q0));
    let eps = 1e-7;
    for k in 0..3 {
        let d = noise(200 + k, 2 * n);
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let shift = |s: f64| p0.iter().zip(&d).map(|(a, b)| a + s * eps * b / dn).collect::<Vec<_>>();
        let (ep, qp) = shot24(&t, &shift(1.0), &format!("p{k}"));
        let (em, qm) = shot24(&t, &shift(-1.0), &format!("m{k}"));
        let dj = (j_of(ep, &qp) - j_of(em, &qm)) / (2.0 * eps);
        let de = (ep - em) / (2.0 * eps);
        eprintln!("direction {k}: dJ.d = {dj:.3e}, dE.d = {de:.3e}, ratio {:.2e}", (dj / de).abs());
        assert!(dj.abs() <= 1e-4 * de.abs(), "direction {k}: dJ.d = {dj:e}, dE.d = {de:e}");
    }
}
