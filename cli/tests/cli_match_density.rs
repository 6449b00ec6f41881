//! `vpm match` with the density models (`shallow-water`, `epdiff-h1-potential`): the
//! template particles are the fluid, with the masses of `matching.mass_file`. Landmark
//! matching converges to gtol; J and its gradient agree with central differences of J from
//! independent `vpm run` shots (the energy from `diagnostics.csv` at t = 0, Q(T) from
//! `final/q.npy`); exact shooting recovers the momenta whose `vpm run` shot made the target;
//! bad masses exit 2 naming the key or file.

mod cli_support;
use cli_support::*;

use std::path::PathBuf;

/// Particles: one per cell of the 16-cell grid, a quarter of a cell from the nodes (where
/// the spread is well conditioned), so that P0 ↦ Q(T) is one-to-one.
const N: usize = 16;

/// A 1D scene's model, domain, time and solver.
fn common(model: &str) -> String {
    format!(
        "[model]\n{model}\n[domain]\nlength = [1.0]\ncells = [{N}]\n[time]\ndt = 0.05\nt_end = 0.4\n[solver]\nkind = \"newton\"\ntol = 1e-13\n"
    )
}

const SWE: &str = "name = \"shallow-water\"\ng = 1.0";
const H1P: &str = "name = \"epdiff-h1-potential\"\nalpha = 0.1\ng = 1.0";

fn template() -> Vec<f64> {
    (0..N).map(|j| (j as f64 + 0.25 + 0.1 * (j as f64 * 1.7).sin()) / N as f64).collect()
}

/// Masses of a depth 1 + 0.2 cos 2πx. Its pressure and the flow of [`momenta`] push the
/// particles away from x = 0 ≡ 1, so that no shot crosses the periodic boundary: `vpm run`
/// writes positions in the box, `vpm match` compares continuous ones.
fn masses() -> Vec<f64> {
    template().iter().map(|x| (1.0 + 0.2 * (std::f64::consts::TAU * x).cos()) / N as f64).collect()
}

/// Momenta `m u`, u = `amp` (sin 2πx + ½ sin 4πx).
fn momenta(amp: f64) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    template()
        .iter()
        .zip(masses())
        .map(|(x, m)| m * amp * ((tau * x).sin() + 0.5 * (2.0 * tau * x).sin()))
        .collect()
}

/// The template, masses and target files and a matching scene in `t`.
fn setup(t: &Tmp, model: &str, target: &[f64], matching: &str) -> PathBuf {
    write_npy_f64(&t.path("template.npy"), &[N, 1], &template());
    write_npy_f64(&t.path("m.npy"), &[N], &masses());
    write_npy_f64(&t.path("target.npy"), &[N, 1], target);
    let scene = format!(
        "{}\n[matching]\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\nmass_file = \"m.npy\"\n{matching}\n",
        common(model)
    );
    t.write("match.toml", &scene)
}

/// (E(P0), Q(T)) from a `vpm run` shot of the template with masses and momenta `p`.
fn run_shot(t: &Tmp, model: &str, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    write_npy_f64(&t.path("template.npy"), &[N, 1], &template());
    write_npy_f64(&t.path("m.npy"), &[N], &masses());
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[N, 1], p);
    let scene = format!(
        "{}\n[initial]\nq_file = \"template.npy\"\np_file = \"{}\"\nm_file = \"m.npy\"\n[output]\nevery = 8\nfields = [\"q\"]\n",
        common(model),
        pf.display()
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let (energy, q) = energy_and_final_q(&out);
    let (lo, hi) = q.iter().fold((1.0f64, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo > 0.01 && hi < 0.99, "{tag}: the shot came near the periodic boundary: [{lo}, {hi}]");
    (energy, q)
}

/// The energy at t = 0 (`diagnostics.csv`'s first row) and `final/q.npy` of a `vpm run`.
fn energy_and_final_q(out: &std::path::Path) -> (f64, Vec<f64>) {
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let header: Vec<&str> = diag.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "energy").expect("an energy column");
    let energy: f64 = diag.lines().nth(1).unwrap().split(',').nth(col).unwrap().parse().unwrap();
    (energy, npy_f64(&out.join("final/q.npy")))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn shallow_water_landmarks_converge_to_gtol() {
    let t = Tmp::new("match-swe");
    let (_, target) = run_shot(&t, SWE, &momenta(0.3), "target");
    let sp = setup(&t, SWE, &target, "sigma = 0.01\ngtol = 1e-8\nmax_iter = 100");
    ok(&vpm(&["check", sp.to_str().unwrap()]));
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(info["status"], "finished");
    assert_eq!(info["converged"], true, "{info}");
    assert_eq!(info["optimizer"], "gauss-newton", "{info}");
    assert!(info["grad_norm"].as_f64().unwrap() <= 1e-8, "{info}");
    // The match moved the template most of the way to the target.
    let q = npy_f64(&out.join("final/q.npy"));
    let (before, after) = (max_diff(&template(), &target), max_diff(&q, &target));
    eprintln!("shallow water: max |Q - Y| {before:.3e} at the template, {after:.3e} matched, {info}");
    assert!(after < 0.1 * before, "{after:e} vs {before:e}");
}

#[test]
fn exact_shooting_recovers_the_momenta_of_a_run_shot() {
    for (model, tag) in [(SWE, "swe"), (H1P, "h1p")] {
        let t = Tmp::new(&format!("match-exact-{tag}"));
        let p_true = momenta(0.3);
        let (_, target) = run_shot(&t, model, &p_true, "target");
        let sp = setup(&t, model, &target, "sigma = 0\ngtol = 1e-11\nmax_iter = 30");
        let out = t.path("out");
        ok(&vpm_match(&sp, &out, &[]));
        let info = json(&out.join("run.json"));
        assert_eq!(info["converged"], true, "{tag}: {info}");
        let p0 = npy_f64(&out.join("final/p0.npy"));
        let err = max_diff(&p0, &p_true) / max_diff(&p_true, &[0.0; N]);
        eprintln!(
            "{tag}: exact shooting recovers P0 to {err:.2e} (relative), {} iterations",
            info["iterations"]
        );
        assert!(err <= 1e-6, "{tag}: P0 recovered to {err:e}");
    }
}

#[test]
fn gradient_agrees_with_central_differences_of_vpm_run_shots() {
    let sigma = 0.02;
    for (model, tag) in [(SWE, "swe"), (H1P, "h1p")] {
        let t = Tmp::new(&format!("match-fd-{tag}"));
        let (_, target) = run_shot(&t, model, &momenta(0.3), "target");
        let p = momenta(0.1);
        write_npy_f64(&t.path("p_init.npy"), &[N, 1], &p);
        let sp = setup(
            &t,
            model,
            &target,
            &format!("sigma = {sigma}\nmax_iter = 0\ninitial_p_file = \"p_init.npy\""),
        );
        let out = t.path("eval");
        ok(&vpm_match(&sp, &out, &[]));
        let grad = npy_f64(&out.join("final/gradient.npy"));
        let j_run = |q: &[f64], e: f64| e + max_sq(q, &target) / (2.0 * sigma * sigma);
        let (e0, q0) = run_shot(&t, model, &p, "0");
        let (j0, jm) = (j_run(&q0, e0), json(&out.join("run.json"))["objective"].as_f64().unwrap());
        assert!((j0 - jm).abs() <= 1e-12 * jm.abs(), "{tag}: J by run {j0}, by match {jm}");
        let eps = 1e-6;
        let d: Vec<f64> = (0..N).map(|i| ((i * 7 % 5) as f64 - 2.0) / N as f64).collect();
        let shift = |s: f64| p.iter().zip(&d).map(|(a, b)| a + s * eps * b).collect::<Vec<_>>();
        let (ep, qp) = run_shot(&t, model, &shift(1.0), "p");
        let (en, qn) = run_shot(&t, model, &shift(-1.0), "m");
        let fd = (j_run(&qp, ep) - j_run(&qn, en)) / (2.0 * eps);
        let an: f64 = grad.iter().zip(&d).map(|(a, b)| a * b).sum();
        let rel = (fd - an).abs() / an.abs();
        eprintln!("{tag}: central difference {fd:.12e}, adjoint {an:.12e}, relative {rel:.2e}");
        assert!(rel <= 1e-6, "{tag}: relative disagreement {rel:e}");
    }
}

fn max_sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[test]
fn bad_masses_exit_2_naming_the_key_or_file() {
    let t = Tmp::new("match-mass-bad");
    let sp = setup(&t, SWE, &template(), "sigma = 0.05");
    ok(&vpm(&["check", sp.to_str().unwrap()]));
    write_npy_f64(&t.path("short.npy"), &[N - 1], &masses()[1..]);
    let mut neg = masses();
    neg[4] = -1.0;
    write_npy_f64(&t.path("neg.npy"), &[N], &neg);
    write_npy_f64(&t.path("two.npy"), &[N, 2], &[0.1; 2 * N]);
    // Half the particles without mass leave grid nodes without mass: shallow water's
    // inverse Legendre map divides by the grid mass.
    let holes: Vec<f64> =
        masses().iter().enumerate().map(|(i, m)| if i < N / 2 { 0.0 } else { *m }).collect();
    write_npy_f64(&t.path("holes.npy"), &[N], &holes);
    std::fs::write(t.path("garbled.npy"), "not an npy file").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["matching.mass_file=\"missing.npy\""], "matching.mass_file"),
        (&["matching.mass_file=\"garbled.npy\""], "matching.mass_file"),
        (&["matching.mass_file=\"short.npy\""], "matching.mass_file = "),
        (&["matching.mass_file=\"neg.npy\""], "the mass of particle 4 is -1"),
        (&["matching.mass_file=\"two.npy\""], "matching.mass_file"),
        (&["matching.mass_file=\"holes.npy\""], "matching.mass_file: grid node"),
        (&["matching.kind=\"curves\""], "matching.kind = \"curves\": model.name = \"shallow-water\""),
    ];
    for (sets, needle) in cases {
        refused(&t, &sp, sets, needle);
    }
    let text = std::fs::read_to_string(&sp).unwrap();
    let no_mass = t.write("no_mass.toml", &text.replace("mass_file = \"m.npy\"\n", ""));
    refused(&t, &no_mass, &[], "matching.mass_file: required for model.name = \"shallow-water\"");
}

// ------------------------------------------------------------------------------------------
// 2D: the shipped scene `scenes/match_swe_2d.toml` (64 fluid particles on 8², shallow water,
// Störmer–Verlet, Newton stages) and its files.

fn scene_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

#[test]
fn the_2d_density_scene_converges_to_its_gtol() {
    let t = Tmp::new("match-swe-2d");
    let scene = scene_dir().join("match_swe_2d.toml");
    ok(&vpm(&["check", scene.to_str().unwrap()]));
    let out = t.path("out");
    ok(&vpm_match(&scene, &out, &[]));
    let info = json(&out.join("run.json"));
    assert_eq!(info["converged"], true, "{info}");
    assert_eq!(info["optimizer"], "gauss-newton", "{info}");
    let g = info["grad_norm"].as_f64().unwrap();
    assert!(g <= 1e-9, "{info}");
    let template = npy_f64(&scene_dir().join("match_swe_2d_template.npy"));
    let target = npy_f64(&scene_dir().join("match_swe_2d_target.npy"));
    let q = npy_f64(&out.join("final/q.npy"));
    let (before, after) = (max_diff(&template, &target), max_diff(&q, &target));
    eprintln!(
        "2D shallow water: {} iterations, |grad J| {g:.2e}; max |Q - Y| {before:.3e} at the template, {after:.3e} matched",
        info["iterations"]
    );
    // The displacement of 0.002 is matched up to σ's compromise with the energy.
    assert!(after < 0.02 * before, "{after:e} vs {before:e}");
}

/// (E(P0), Q(T)) from a 2D `vpm run` shot of the shipped scene's template with masses and
/// momenta `p` (the shot must stay inside the box: `vpm run` writes wrapped positions).
fn run_shot_2d(t: &Tmp, model: &str, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    let n = p.len() / 2;
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[n, 2], p);
    let dir = scene_dir();
    let scene = format!(
        "[model]\n{model}\n[domain]\nlength = [1.0, 1.0]\ncells = [8, 8]\n[time]\nscheme = \"stormer-verlet\"\ndt = 0.05\nt_end = 0.4\n[solver]\nkind = \"newton\"\ntol = 1e-13\n\
         [initial]\nq_file = \"{}\"\np_file = \"{}\"\nm_file = \"{}\"\n[output]\nevery = 8\nfields = [\"q\"]\n",
        dir.join("match_swe_2d_template.npy").display(),
        pf.display(),
        dir.join("match_swe_2d_m.npy").display(),
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let (energy, q) = energy_and_final_q(&out);
    let (lo, hi) = q.iter().fold((1.0f64, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo > 0.005 && hi < 0.995, "{tag}: the shot came near the periodic boundary: [{lo}, {hi}]");
    (energy, q)
}

#[test]
fn the_2d_gradient_agrees_with_central_differences_of_vpm_run_shots() {
    let sigma = 0.01;
    let dir = scene_dir();
    let template = npy_f64(&dir.join("match_swe_2d_template.npy"));
    let target = npy_f64(&dir.join("match_swe_2d_target.npy"));
    let masses = npy_f64(&dir.join("match_swe_2d_m.npy"));
    let n = masses.len();
    // A swirl of half the target's, plus a shear: not the minimiser, so ∇J is not small.
    let p: Vec<f64> = (0..n)
        .flat_map(|i| {
            let (x, y, m) = (template[2 * i], template[2 * i + 1], masses[i]);
            let b = ((std::f64::consts::PI * x).sin() * (std::f64::consts::PI * y).sin()).powi(2);
            [m * b * (0.5 * (0.5 - y) + 0.2 * (y - 0.5).powi(2)), m * b * 0.5 * (x - 0.5)]
        })
        .collect();
    for (model, tag) in [(SWE, "swe"), (H1P, "h1p")] {
        let t = Tmp::new(&format!("match-fd2-{tag}"));
        write_npy_f64(&t.path("p_init.npy"), &[n, 2], &p);
        let scene = std::fs::read_to_string(dir.join("match_swe_2d.toml")).unwrap();
        let scene = scene
            .replace("name = \"shallow-water\"\ng = 1.0", model)
            .replace("\"match_swe_2d_", &format!("\"{}/match_swe_2d_", dir.display()))
            .replace("max_iter = 100", "max_iter = 0\ninitial_p_file = \"p_init.npy\"");
        let sp = t.write("match.toml", &scene);
        let out = t.path("eval");
        ok(&vpm_match(&sp, &out, &[]));
        let grad = npy_f64(&out.join("final/gradient.npy"));
        let j_run = |q: &[f64], e: f64| e + max_sq(q, &target) / (2.0 * sigma * sigma);
        let (e0, q0) = run_shot_2d(&t, model, &p, "0");
        let (j0, jm) = (j_run(&q0, e0), json(&out.join("run.json"))["objective"].as_f64().unwrap());
        assert!((j0 - jm).abs() <= 1e-12 * jm.abs(), "{tag}: J by run {j0}, by match {jm}");
        // The perturbation eps·d is ≈ 1e-4 of P: larger would show the O(eps²) truncation,
        // smaller the stage solves' round-off (eps = 1e-7 gives 2.5e-6 with H¹ + potential).
        let eps = 1e-5;
        let d: Vec<f64> = (0..2 * n).map(|i| ((i * 7 % 5) as f64 - 2.0) * masses[i / 2]).collect();
        let shift = |s: f64| p.iter().zip(&d).map(|(a, b)| a + s * eps * b).collect::<Vec<_>>();
        let (ep, qp) = run_shot_2d(&t, model, &shift(1.0), "p");
        let (en, qn) = run_shot_2d(&t, model, &shift(-1.0), "m");
        let fd = (j_run(&qp, ep) - j_run(&qn, en)) / (2.0 * eps);
        let an: f64 = grad.iter().zip(&d).map(|(a, b)| a * b).sum();
        let rel = (fd - an).abs() / an.abs();
        eprintln!("2D {tag}: central difference {fd:.12e}, adjoint {an:.12e}, relative {rel:.2e}");
        assert!(rel <= 1e-6, "{tag}: relative disagreement {rel:e}");
    }
}
