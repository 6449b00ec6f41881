//! `vpm match` with `kind = "surfaces"`: a 42-vertex sphere matched to a lobed sphere of 162
//! vertices (another resolution) through currents on a 12³ grid. J's gradient agrees with
//! central differences of J from `vpm match` evaluations, the energy with a `vpm run` shot's;
//! L-BFGS converges to gtol; the matched surface is a `vpm run` shot of the P₀ found and
//! lies closer to the target; the run folder holds the VTK surfaces and the two-view figure.
//! Bad meshes (indices out of range, a face naming a vertex twice, a zero-area face, an
//! inconsistent or opposite orientation, wrong shapes and dtypes) exit 2 naming the file and
//! the face, in `vpm check` and `vpm match`.

mod cli_support;
use cli_support::*;

use std::path::{Path, PathBuf};

const COMMON: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.15

[domain]
length = [1.0, 1.0, 1.0]
cells = [12, 12, 12]

[time]
dt = 0.125
t_end = 0.5

[solver]
kind = "newton"
tol = 1e-13
"#;

/// An icosphere refined `level` times about (0.5, 0.5, 0.5) on the surface r(direction),
/// faces counter-clockwise seen from outside ([`vpm_matching::TriangleMesh::icosphere`]).
fn icosphere(level: usize, radius: impl Fn([f64; 3]) -> f64) -> (Vec<f64>, Vec<[i64; 3]>) {
    let m = vpm_matching::TriangleMesh::icosphere(level, [0.5; 3], radius).expect("a small level");
    (m.points, m.faces.iter().map(|f| f.map(|i| i as i64)).collect())
}

fn lobed(u: [f64; 3]) -> f64 {
    let (phi, c) = (u[1].atan2(u[0]), u[2]);
    0.2 * (1.0 + 0.2 * (1.0 - c * c) * (3.0 * phi).cos() - 0.1 * c.powi(3))
}

/// Faces as NPY int64 (`<i8`) or int32 (`<i4`).
fn write_faces(path: &Path, faces: &[[i64; 3]], descr: &str) {
    let payload: Vec<u8> = faces
        .iter()
        .flatten()
        .flat_map(
            |&i| if descr == "<i4" { (i as i32).to_le_bytes().to_vec() } else { i.to_le_bytes().to_vec() },
        )
        .collect();
    write_npy(path, descr, &[faces.len(), 3], &payload);
}

/// A folder with the two meshes and a surface matching scene (`matching` appended).
fn setup(t: &Tmp, matching: &str) -> PathBuf {
    let (tv, tf) = icosphere(1, |_| 0.2);
    let (yv, yf) = icosphere(2, lobed);
    write_npy_f64(&t.path("template.npy"), &[tv.len() / 3, 3], &tv);
    write_faces(&t.path("template_faces.npy"), &tf, "<i8");
    write_npy_f64(&t.path("target.npy"), &[yv.len() / 3, 3], &yv);
    write_faces(&t.path("target_faces.npy"), &yf, "<i4");
    let scene = format!(
        "{COMMON}\n[matching]\nkind = \"surfaces\"\ntemplate_file = \"template.npy\"\ntarget_file = \"target.npy\"\n\
         template_faces_file = \"template_faces.npy\"\ntarget_faces_file = \"target_faces.npy\"\n{matching}\n"
    );
    t.write("match.toml", &scene)
}

/// σ with which the unmatched sphere's data term is 0.05 (from a `vpm match` evaluation at σ = 1).
fn sigma(t: &Tmp) -> f64 {
    let sp = setup(t, "sigma = 1.0\nmax_iter = 0");
    let out = t.path("sigma1");
    ok(&vpm_match(&sp, &out, &[]));
    (json(&out.join("run.json"))["data"].as_f64().unwrap() / 0.05).sqrt()
}

/// (E(P0), Q(T)) of a `vpm run` shot of the template with momenta `p`.
fn run_shot(t: &Tmp, p: &[f64], tag: &str) -> (f64, Vec<f64>) {
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[p.len() / 3, 3], p);
    let scene = format!(
        "{COMMON}\n[initial]\nq_file = \"template.npy\"\np_file = \"{}\"\n[output]\nevery = 4\nfields = [\"q\"]\nplots = []\n",
        pf.display()
    );
    let sp = t.write(&format!("run_{tag}.toml"), &scene);
    let out = t.path(&format!("run_{tag}"));
    ok(&vpm(&["run", sp.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let energy: f64 = diag.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    (energy, npy_f64(&out.join("final/q.npy")))
}

/// (J, E) of a `vpm match` evaluation (max_iter = 0) at P0 = `p`.
fn evaluate(t: &Tmp, sigma: f64, p: &[f64], tag: &str) -> (f64, f64, Vec<f64>) {
    let pf = t.path(&format!("p_{tag}.npy"));
    write_npy_f64(&pf, &[p.len() / 3, 3], p);
    let sp = setup(t, &format!("sigma = {sigma}\nmax_iter = 0\ninitial_p_file = \"{}\"", pf.display()));
    let out = t.path(&format!("eval_{tag}"));
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    let g = npy_f64(&out.join("final/gradient.npy"));
    (info["objective"].as_f64().unwrap(), info["energy"].as_f64().unwrap(), g)
}

fn noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

#[test]
fn surface_gradient_agrees_with_central_differences_of_j() {
    let t = Tmp::new("surf-fd");
    let s = sigma(&t);
    let n = 3 * 42;
    let p: Vec<f64> = noise(5, n).iter().map(|v| 0.003 * v).collect();
    let (j0, e0, grad) = evaluate(&t, s, &p, "0");
    // The energy is a `vpm run` shot's, and P0 moves the template.
    let (e_run, q) = run_shot(&t, &p, "0");
    assert!((e_run - e0).abs() <= 1e-12 * e0.abs(), "energy: run {e_run} match {e0}");
    let (tv, _) = icosphere(1, |_| 0.2);
    let moved = q.iter().zip(&tv).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(moved > 0.01, "the template moves by {moved}");
    let gnorm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
    let eps = 1e-5;
    let mut worst = 0.0f64;
    for k in 0..3 {
        let d = noise(50 + k, n);
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let shift = |s: f64| p.iter().zip(&d).map(|(a, b)| a + s * eps * b / dn).collect::<Vec<_>>();
        let (jp, _, _) = evaluate(&t, s, &shift(1.0), &format!("p{k}"));
        let (jm, _, _) = evaluate(&t, s, &shift(-1.0), &format!("m{k}"));
        let fd = (jp - jm) / (2.0 * eps);
        let an: f64 = grad.iter().zip(&d).map(|(a, b)| a * b / dn).sum();
        let rel = (fd - an).abs() / an.abs().max(1e-3 * gnorm);
        eprintln!(
            "surfaces, direction {k}: central difference {fd:.12e}, adjoint {an:.12e}, relative {rel:.2e}"
        );
        worst = worst.max(rel);
    }
    eprintln!("surfaces: J = {j0:.6e}, worst relative disagreement {worst:.2e} (eps = {eps:e})");
    assert!(worst <= 1e-6, "worst relative disagreement {worst:e}");
}

#[test]
fn sphere_matched_to_a_lobed_sphere_of_another_resolution() {
    let t = Tmp::new("surf-match");
    let s = sigma(&t);
    let sp = setup(&t, &format!("sigma = {s}\nmax_iter = 400\ngtol = 1e-5"));
    let out = t.path("out");
    ok(&vpm_match(&sp, &out, &[]));
    let info = json(&out.join("run.json"));
    eprintln!(
        "surfaces: {} iterations, J {:e}, data 0.05 -> {:e}, |grad J| {:e} ({:e} of the initial), {}",
        info["iterations"],
        info["objective"].as_f64().unwrap(),
        info["data"].as_f64().unwrap(),
        info["grad_norm"].as_f64().unwrap(),
        info["grad_norm_relative"].as_f64().unwrap(),
        info["termination_reason"]
    );
    assert_eq!(
        (info["converged"].as_bool(), info["optimizer"].as_str()),
        (Some(true), Some("lbfgs")),
        "{info}"
    );
    assert!(info["grad_norm"].as_f64().unwrap() <= 1e-5, "{info}");
    let count = |k: &str| info[k].as_u64().unwrap_or(0);
    assert_eq!((count("template_points"), count("target_points")), (42, 162));
    assert_eq!((count("template_faces"), count("target_faces")), (80, 320));
    assert!(info["data"].as_f64().unwrap() < 0.01, "data term {}", info["data"]);
    let files = files_under(&out);
    for f in [
        "final/p0.npy",
        "final/q.npy",
        "final/gradient.npy",
        "final/grid_lines.npy",
        "final/template.vtp",
        "final/target.vtp",
        "final/matched.vtp",
        "final/grid_lines.vtp",
        "plots/matching.png",
        "plots/matching.svg",
        "plots/convergence.png",
    ] {
        assert!(files.contains(&f.to_string()), "missing {f}: {files:?}");
    }
    let vtp =
        |f: &str| String::from_utf8_lossy(&std::fs::read(out.join("final").join(f)).unwrap()).into_owned();
    assert!(vtp("template.vtp").contains("NumberOfPoints=\"42\" NumberOfLines=\"0\" NumberOfPolys=\"80\""));
    assert!(vtp("target.vtp").contains("NumberOfPoints=\"162\" NumberOfLines=\"0\" NumberOfPolys=\"320\""));
    assert!(vtp("matched.vtp").contains("Name=\"displacement\""));
    assert!(vtp("grid_lines.vtp").contains("NumberOfPoints=\"3600\" NumberOfLines=\"30\""));
    let svg = std::fs::read_to_string(out.join("plots/matching.svg")).unwrap();
    assert!(
        svg.contains("seen from +z") && svg.contains("seen from −y") && svg.contains("outline"),
        "titles"
    );
    // The matched surface is a `vpm run` shot of the P0 found, and nearer the target.
    let p0 = npy_f64(&out.join("final/p0.npy"));
    let q = npy_f64(&out.join("final/q.npy"));
    let (_, q_run) = run_shot(&t, &p0, "final");
    let shot = q.iter().zip(&q_run).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(shot <= 1e-12, "match shot vs run shot {shot:e}");
    let radial = |q: &[f64]| {
        q.chunks_exact(3).fold(0.0f64, |m, x| {
            let d = [x[0] - 0.5, x[1] - 0.5, x[2] - 0.5];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            m.max((r - lobed(d.map(|v| v / r))).abs())
        })
    };
    let (before, after) = (radial(&icosphere(1, |_| 0.2).0), radial(&q));
    eprintln!("surfaces: largest radial distance to the target {before:.4} -> {after:.4}");
    assert!(after < 0.5 * before, "{before} -> {after}");
    ok(&vpm(&["plot", out.to_str().unwrap()]));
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
fn bad_meshes_exit_2_naming_the_file_and_the_face() {
    let t = Tmp::new("surf-bad");
    let sp = setup(&t, "sigma = 0.1");
    ok(&vpm(&["check", sp.to_str().unwrap()]));
    let (tv, tf) = icosphere(1, |_| 0.2);
    let (_, yf) = icosphere(2, lobed);
    let bad = |name: &str, edit: &dyn Fn(&mut Vec<[i64; 3]>), src: &[[i64; 3]]| {
        let mut f = src.to_vec();
        edit(&mut f);
        write_faces(&t.path(name), &f, "<i8");
    };
    bad("oob.npy", &|f| f[17][1] = 42, &tf);
    bad("negative.npy", &|f| f[3][0] = -1, &tf);
    bad("target_oob.npy", &|f| f[200][2] = 162, &yf);
    bad("repeated.npy", &|f| f[5][2] = f[5][1], &tf);
    bad("turned.npy", &|f| f[30].swap(0, 1), &tf);
    bad("inward.npy", &|f| f.iter_mut().for_each(|x| x.swap(1, 2)), &yf);
    // A zero-area face: a 43rd vertex halfway along face 0's first edge, and a face on it.
    let mut v43 = tv.clone();
    let [a, b, _] = tf[0].map(|i| i as usize);
    v43.extend((0..3).map(|k| 0.5 * (tv[3 * a + k] + tv[3 * b + k])));
    write_npy_f64(&t.path("v43.npy"), &[43, 3], &v43);
    bad("flat.npy", &|f| f.push([a as i64, 42, b as i64]), &tf);
    write_npy(&t.path("four.npy"), "<i8", &[20, 4], &[0u8; 8 * 80]);
    write_npy_f64(&t.path("float_faces.npy"), &[80, 3], &vec![0.0; 240]);
    let flat2: Vec<f64> = tv.chunks_exact(3).flat_map(|c| [c[0], c[1]]).collect();
    write_npy_f64(&t.path("two_columns.npy"), &[42, 2], &flat2);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["matching.template_faces_file=oob.npy"],
            &["matching.template_faces_file", "oob.npy", "face 17 has vertex index 42, outside 0..42"],
        ),
        (&["matching.template_faces_file=negative.npy"], &["negative.npy", "face 3 has vertex index -1"]),
        (
            &["matching.target_faces_file=target_oob.npy"],
            &[
                "matching.target_faces_file",
                "target_oob.npy",
                "face 200 has vertex index 162, outside 0..162",
            ],
        ),
        (&["matching.template_faces_file=repeated.npy"], &["repeated.npy", "face 5 names vertex", "twice"]),
        (
            &["matching.template_file=v43.npy", "matching.template_faces_file=flat.npy"],
            &["matching.template_faces_file", "flat.npy", "face 80 is degenerate (zero area"],
        ),
        (
            &["matching.template_faces_file=turned.npy"],
            &["turned.npy", "faces 30 and 31 both traverse the edge", "not consistently oriented"],
        ),
        (
            &["matching.target_faces_file=inward.npy"],
            &["matching.target_faces_file", "inward.npy", "turn the other way"],
        ),
        (&["matching.template_faces_file=four.npy"], &["four.npy", "shape [20, 4]; expected (f, 3)"]),
        (
            &["matching.target_faces_file=float_faces.npy"],
            &["float_faces.npy", "dtype is '<f8'; expected integers"],
        ),
        (
            &["matching.template_file=two_columns.npy"],
            &["matching.template_file", "two_columns.npy", "(n_p, 3)"],
        ),
        (&["matching.target_faces_file=missing.npy"], &["matching.target_faces_file", "missing.npy"]),
        (
            &["matching.optimizer=\"gauss-newton\""],
            &["matching.optimizer", "surfaces use optimizer = \"lbfgs\""],
        ),
        (&["matching.sigma=0"], &["matching.sigma = 0", "surfaces are compared as currents"]),
        (&["matching.kind=\"landmarks\""], &["matching.template_faces_file: only for kind = \"surfaces\""]),
        (
            &["domain.length=[1.0, 1.0]", "domain.cells=[12, 12]"],
            &["matching.kind = \"surfaces\"", "need a 3D domain (domain.length has 2 entries)"],
        ),
    ];
    for (sets, needles) in cases {
        refused(&t, &sp, sets, needles);
    }
    // Without the target's faces.
    let text =
        std::fs::read_to_string(&sp).unwrap().replace("target_faces_file = \"target_faces.npy\"\n", "");
    let sp2 = t.write("no_faces.toml", &text);
    refused(&t, &sp2, &[], &["matching.target_faces_file: required for kind = \"surfaces\""]);
}
