//! `vpm match` in 3D: landmarks on a tilted ring in the unit cube matched to a wobbled ring
//! lifted out of its plane. J and its gradient agree with central differences of J computed
//! independently from `vpm run` shots of the template (the energy from `diagnostics.csv` at
//! t = 0, Q(T) from `final/q.npy`); L-BFGS converges to gtol and its shot is a `vpm run`
//! shot; exact shooting (σ = 0) reaches a target made by a `vpm run` shot and recovers the
//! momenta that made it; the 3D outputs (grid lines (lines, points, 3), the shapes figure
//! projected onto the x–y plane); landmark files of the wrong column count exit 2 naming the
//! file; a closed curve in 3D matched to a curve of another sampling through currents.

mod cli_support;
use cli_support::*;

use std::path::{Path, PathBuf};

const N: usize = 8;
const D: usize = 3;
const SIGMA: f64 = 0.1;
/// Size of the momenta of the gradient check and of exact shooting: in 3D the velocity of a
/// point momentum P is about P / h³ (h = 1/12 here), so these move the ring by up to ≈ 0.08,
/// as 0.02 does in the 2D tests on their 16² grid.
const P_SCALE: f64 = 0.004;

/// Model, domain, time and solver shared by the match and the run scenes.
const COMMON: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.15

[domain]
length = [1.0, 1.0, 1.0]
cells = [12, 12, 12]

[time]
dt = 0.1
t_end = 0.5

[solver]
kind = "newton"
tol = 1e-13
"#;

/// N points on a ring of radius `r` about (0.5, 0.5, 0.5) in the plane tilted by 30° about
/// the x axis, its radius modulated by `wobble cos 2θ` and lifted by `lift cos θ` along z.
fn ring(r: f64, wobble: f64, lift: f64) -> Vec<f64> {
    let tilt = std::f64::consts::FRAC_PI_6;
    (0..N)
        .flat_map(|i| {
            let th = std::f64::consts::TAU * i as f64 / N as f64;
            let rr = r * (1.0 + wobble * (2.0 * th).cos());
            let (x, y) = (rr * th.cos(), rr * th.sin());
            [0.5 + x, 0.5 + y * tilt.cos(), 0.5 + y * tilt.sin() + lift * th.cos()]
        })
        .collect()
}

fn target() -> Vec<f64> {
    ring(0.2, 0.3, 0.05)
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

/// A folder with the template and target files and a 3D landmark matching scene.
fn setup(t: &Tmp, target: &[f64], matching: &str) -> PathBuf {
    write_npy_f64(&t.path("template.npy"), &[N, D], &ring(0.2, 0.0, 0.0));
    write_npy_f64(&t.path("target.npy"), &[N, D], target);
    let scene = format!(
        "{COMMON}\n[matching]\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\nkind = \"landmarks\"\n{matching}\n"
    );
    t.write("match.toml", &scene)
}

/// (E(P0), Q(T)) from a `vpm run` shot of the template with momenta `p` (NPY).
fn run_shot(t: &Tmp, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[N, D], p);
    let scene = format!(
        "{COMMON}\n[initial]\nq_file = \"template.npy\"\np_file = \"{}\"\n[output]\nevery = 5\nfields = [\"q\"]\nplots = []\n",
        pf.display()
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let mut lines = diag.lines();
    assert!(lines.next().unwrap().starts_with("step,t,energy,"), "{diag}");
    let energy: f64 = lines.next().unwrap().split(',').nth(2).unwrap().parse().unwrap();
    assert_eq!(npy_header(&out.join("final/q.npy")).1, vec![N, D]);
    (energy, npy_f64(&out.join("final/q.npy")))
}

/// J(P0) = E(P0) + |Q(T) − Y|² / (2σ²) through a `vpm run` shot.
fn j_by_run(t: &Tmp, p: &[f64], target: &[f64], tag: &str) -> f64 {
    let (e, q) = run_shot(t, p, tag);
    let d2: f64 = q.iter().zip(target).map(|(a, b)| (a - b) * (a - b)).sum();
    e + d2 / (2.0 * SIGMA * SIGMA)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn gradient_agrees_with_central_differences_of_vpm_run_shots_3d() {
    let t = Tmp::new("match3d-fd");
    let target = target();
    let p: Vec<f64> = noise(7, D * N).iter().map(|v| P_SCALE * v).collect();
    write_npy_f64(&t.path("p_init.npy"), &[N, D], &p);
    let sp = setup(&t, &target, &format!("sigma = {SIGMA}\nmax_iter = 0\ninitial_p_file = \"p_init.npy\""));
    let out = t.path("eval");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(npy_header(&out.join("final/gradient.npy")).1, vec![N, D]);
    let grad = npy_f64(&out.join("final/gradient.npy"));
    assert_eq!(npy_f64(&out.join("final/p0.npy")), p);
    // The gradient has components out of the template's plane: the problem is 3D.
    assert!(grad.chunks_exact(D).any(|g| g[2].abs() > 1e-3 * g[0].abs().max(g[1].abs())), "{grad:?}");
    // The objective itself, through a run shot.
    let j0 = j_by_run(&t, &p, &target, "0");
    let jm = info["objective"].as_f64().unwrap();
    eprintln!("J: run shot {j0:.15e}, vpm match {jm:.15e}, relative {:.2e}", (j0 - jm).abs() / jm.abs());
    assert!((j0 - jm).abs() <= 1e-12 * jm.abs(), "J: run {j0} match {jm}");
    let eps = 1e-5;
    let gnorm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
    let mut worst = 0.0f64;
    for k in 0..3 {
        let d = noise(100 + k, D * N);
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let d: Vec<f64> = d.iter().map(|v| v / dn).collect();
        let shift = |s: f64| p.iter().zip(&d).map(|(a, b)| a + s * eps * b).collect::<Vec<_>>();
        let jp = j_by_run(&t, &shift(1.0), &target, &format!("p{k}"));
        let jn = j_by_run(&t, &shift(-1.0), &target, &format!("m{k}"));
        let fd = (jp - jn) / (2.0 * eps);
        let an: f64 = grad.iter().zip(&d).map(|(a, b)| a * b).sum();
        let rel = (fd - an).abs() / an.abs().max(1e-3 * gnorm);
        eprintln!("3D direction {k}: central difference {fd:.12e}, adjoint {an:.12e}, relative {rel:.2e}");
        worst = worst.max(rel);
    }
    eprintln!("3D gradient check: worst relative disagreement {worst:.2e} (eps = {eps:e})");
    assert!(worst <= 1e-6, "worst relative disagreement {worst:e}");
}

#[test]
fn landmark_matching_converges_to_gtol_3d() {
    let t = Tmp::new("match3d-conv");
    let target = target();
    let sp = setup(&t, &target, "sigma = 0.05\ngtol = 1e-6\nmax_iter = 300");
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(
        (info["status"].as_str(), info["converged"].as_bool()),
        (Some("finished"), Some(true)),
        "{info}"
    );
    assert!(info["grad_norm"].as_f64().unwrap() <= 1e-6, "{info}");
    assert_eq!(info["template_points"], N);
    let files = files_under(&out);
    for f in [
        "scene.toml",
        "run.json",
        "matching.csv",
        "final/p0.npy",
        "final/q.npy",
        "final/gradient.npy",
        "plots/matching.png",
        "plots/matching.svg",
        "plots/convergence.png",
        "plots/convergence.svg",
    ] {
        assert!(files.contains(&f.to_string()), "missing {f}: {files:?}");
    }
    for f in ["p0", "q", "gradient"] {
        assert_eq!(npy_header(&out.join(format!("final/{f}.npy"))).1, vec![N, D], "{f}");
    }
    // The grid lines lie in the plane z = the middle of the shapes' z range, carried by the flow.
    assert_eq!(npy_header(&out.join("final/grid_lines.npy")).1, vec![30, 120, D]);
    let svg = std::fs::read_to_string(out.join("plots/matching.svg")).unwrap();
    assert!(svg.contains("projected onto the x–y plane") && svg.contains("deformed grid of z = "), "title");
    // The matched shot is a `vpm run` shot of the final P0, and close to the target.
    let p0 = npy_f64(&out.join("final/p0.npy"));
    let (_, q_run) = run_shot(&t, &p0, "final");
    let q = npy_f64(&out.join("final/q.npy"));
    let (shot, miss) = (max_abs_diff(&q, &q_run), max_abs_diff(&q, &target));
    eprintln!(
        "3D L-BFGS: {} iterations, |grad J| {:e}, max |Q(T) - Y| {miss:.3e}, |match - run shot| {shot:.1e}",
        info["iterations"],
        info["grad_norm"].as_f64().unwrap()
    );
    assert!(shot <= 1e-12, "match shot vs run shot: {shot:e}");
    assert!(miss < 0.02, "max |Q(T) - Y| = {miss:e}");
    ok(&vpm(&["plot", out.to_str().unwrap()]));
}

#[test]
fn exact_shooting_reaches_the_target_3d() {
    let t = Tmp::new("match3d-exact");
    write_npy_f64(&t.path("template.npy"), &[N, D], &ring(0.2, 0.0, 0.0));
    let p_true: Vec<f64> = noise(3, D * N).iter().map(|v| P_SCALE * v).collect();
    let (_, target) = run_shot(&t, &p_true, "true");
    let sp = setup(&t, &target, "sigma = 0\ngtol = 1e-12\nmax_iter = 30");
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(info["converged"], true, "{info}");
    let residual = info["residual"].as_f64().unwrap();
    let q = npy_f64(&out.join("final/q.npy"));
    let p0 = npy_f64(&out.join("final/p0.npy"));
    // Independently: a `vpm run` shot of the P0 found reaches the target.
    let (_, q_run) = run_shot(&t, &p0, "found");
    let (miss, miss_run) = (max_abs_diff(&q, &target), max_abs_diff(&q_run, &target));
    let err = p0.iter().zip(&p_true).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = p_true.iter().map(|v| v * v).sum::<f64>().sqrt();
    eprintln!(
        "3D exact shooting: {} iterations, residual {residual:.2e}, max |Q(T) - Y| {miss:.2e} (run shot {miss_run:.2e}), P0 relative error {:.2e}",
        info["iterations"],
        err / norm
    );
    assert!(residual <= 1e-12 && miss <= 1e-12 && miss_run <= 1e-12, "{residual:e} {miss:e} {miss_run:e}");
    assert!(err <= 1e-8 * norm, "relative error {:e}", err / norm);
    let csv = std::fs::read_to_string(out.join("matching.csv")).unwrap();
    assert!(csv.starts_with("iteration,residual\n"), "{csv}");
    assert_eq!(npy_header(&out.join("final/grid_lines.npy")).1, vec![30, 120, D]);
    assert!(out.join("plots/convergence.png").exists() && out.join("plots/matching.png").exists());
    assert!(!out.join("final/gradient.npy").exists());
}

/// `vpm match` and `vpm check` with `sets` exit 2 naming every one of `needles`.
fn refused(t: &Tmp, sp: &Path, sets: &[&str], needles: &[&str]) {
    let o = vpm_match(sp, &t.path("bad"), sets);
    let mut args = vec!["check", sp.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let c = vpm(&args);
    for (what, o) in [("match", &o), ("check", &c)] {
        assert_eq!(o.status.code(), Some(2), "{what} {sets:?}: {}", stderr(o));
        for needle in needles {
            assert!(stderr(o).contains(needle), "{what} {sets:?}: expected {needle:?} in {}", stderr(o));
        }
    }
}

#[test]
fn bad_3d_landmark_input_exits_2_naming_the_file() {
    let t = Tmp::new("match3d-bad");
    let sp = setup(&t, &target(), "sigma = 0.05");
    ok(&vpm(&["check", sp.to_str().unwrap()]));
    let flat: Vec<f64> = ring(0.2, 0.0, 0.0).chunks_exact(D).flat_map(|c| [c[0], c[1]]).collect();
    write_npy_f64(&t.path("two_columns.npy"), &[N, 2], &flat);
    write_npy_f64(&t.path("four_columns.npy"), &[N, 4], &[0.5; 4 * N]);
    let mut outside = target();
    outside[D * 5 + 2] = 1.25;
    write_npy_f64(&t.path("outside.npy"), &[N, D], &outside);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["matching.template_file=two_columns.npy"],
            &["matching.template_file", "two_columns.npy", "(n_p, 3)"],
        ),
        (
            &["matching.target_file=four_columns.npy"],
            &["matching.target_file", "four_columns.npy", "(n_p, 3)"],
        ),
        (
            &["matching.initial_p_file=two_columns.npy"],
            &["matching.initial_p_file", "two_columns.npy", "(n_p, 3)"],
        ),
        (&["matching.target_file=outside.npy"], &["matching.target_file", "point 5 has coordinate 2 = 1.25"]),
    ];
    for (sets, needles) in cases {
        refused(&t, &sp, sets, needles);
    }
}

#[test]
fn curves_in_3d_match_through_currents() {
    let t = Tmp::new("match3d-curves");
    // The target: 13 points (another sampling) on the wobbled ring lifted out of its plane.
    let m = 13;
    let target: Vec<f64> = (0..m)
        .flat_map(|i| {
            let tilt = std::f64::consts::FRAC_PI_6;
            let th = std::f64::consts::TAU * i as f64 / m as f64;
            let rr = 0.2 * (1.0 + 0.3 * (2.0 * th).cos());
            let (x, y) = (rr * th.cos(), rr * th.sin());
            [0.5 + x, 0.5 + y * tilt.cos(), 0.5 + y * tilt.sin() + 0.05 * th.cos()]
        })
        .collect();
    write_npy_f64(&t.path("template.npy"), &[N, D], &ring(0.2, 0.0, 0.0));
    write_npy_f64(&t.path("target.npy"), &[m, D], &target);
    let scene = format!(
        "{COMMON}\n[matching]\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\nkind = \"curves\"\nsigma = 1.0\nmax_iter = 400\n"
    );
    let sp = t.write("curves.toml", &scene);
    // σ so that the unmatched ring's data term is 0.05, gtol 1e-4 of the initial |∇J|.
    let eval = |out: &Path, sets: &[&str]| {
        ok(&vpm_match(&sp, out, sets));
        json(&out.join("run.json"))
    };
    let sigma = (eval(&t.path("sigma1"), &["matching.max_iter=0"])["data"].as_f64().unwrap() / 0.05).sqrt();
    let (s, out) = (format!("matching.sigma={sigma}"), t.path("eval"));
    let info = eval(&out, &[&s, "matching.max_iter=0"]);
    let (d0, g0) = (info["data"].as_f64().unwrap(), info["grad_norm"].as_f64().unwrap());
    let grad = npy_f64(&out.join("final/gradient.npy"));
    // The gradient has components out of the template's plane.
    assert!(grad.chunks_exact(D).any(|g| g[2].abs() > 1e-2 * g[0].abs().max(g[1].abs())), "{grad:?}");
    let (gtol, out) = (format!("matching.gtol={}", 1e-4 * g0), t.path("out"));
    let info = eval(&out, &[&s, &gtol]);
    let d = info["data"].as_f64().unwrap();
    eprintln!(
        "3D curves (σ = {sigma:.4}): {} iterations, data {d0:.3e} -> {d:.3e}, |grad J| {g0:.3e} -> {}, {}",
        info["iterations"], info["grad_norm"], info["termination_reason"]
    );
    assert_eq!(
        (info["converged"].as_bool(), info["optimizer"].as_str()),
        (Some(true), Some("lbfgs")),
        "{info}"
    );
    assert!(d < 0.1 * d0, "data term {d0} -> {d}");
    let svg = std::fs::read_to_string(out.join("plots/matching.svg")).unwrap();
    assert!(svg.contains("curves matched through currents") && svg.contains("projected onto the x–y plane"));
}
