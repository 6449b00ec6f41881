//! The exact near field through the program (`discretization.correction = "p3m"`): a run
//! keeps P·J to round-off and writes the corrected energy, `resume` after SIGKILL is
//! bit-identical, a sweep with `[sweep.series]` runs both schemes and draws both curves, and
//! every bad value exits 2 naming its key.

mod cli_support;
use cli_support::*;

/// Two peakons on a ring (the Fig 7 pair, shortened), symplectic Euler A.
const PAIR: &str = r#"
[model]
name = "epdiff-h1"
alpha = 1.0

[domain]
length = [40.0]
cells = [320]

[discretization]
correction = "p3m"

[[initial.peakons]]
position = [5.0]
height = 1.0

[[initial.peakons]]
position = [9.0]
height = 0.5

[time]
scheme = "symplectic-euler-a"
dt = 0.05
t_end = 20.0

[solver]
kind = "fixed-point"
tol = 1e-13
max_iter = 200

[output]
every = 20
fields = ["q", "p"]
diagnostics = ["energy", "pj", "peakons"]
plots = []
"#;

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k =
        header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect()
}

#[test]
fn a_corrected_run_keeps_p_dot_j_and_its_energy_and_resumes_bit_for_bit() {
    let tmp = Tmp::new("nf-run");
    let scene = tmp.write("pair.toml", PAIR);
    let plain = tmp.write("plain.toml", &PAIR.replace("correction = \"p3m\"", "correction = \"none\""));
    ok(&vpm_in(&tmp.0, &["run", scene.to_str().unwrap()]));
    ok(&vpm_in(&tmp.0, &["run", plain.to_str().unwrap()]));
    let diag = std::fs::read_to_string(tmp.path("runs/pair/diagnostics.csv")).unwrap();
    let e = column(&diag, "energy");
    let drift = e.iter().fold(0.0f64, |m, x| m.max((x - e[0]).abs())) / e[0];
    let pj = column(&diag, "pj_drift");
    println!("corrected: energy drift {drift:e}, P·J drift {:e}", pj.last().unwrap());
    assert!(drift < 1e-3, "energy drift {drift:e}");
    assert!(pj.iter().all(|x| x.abs() < 1e-14), "P·J drift {pj:?}");
    // The correction changes the dynamics (the pair's exact kernel differs from the mesh's).
    let q = npy_f64(&tmp.path("runs/pair/final/q.npy"));
    let q_plain = npy_f64(&tmp.path("runs/plain/final/q.npy"));
    let moved = q.iter().zip(&q_plain).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(moved > 1e-3, "the correction changed the positions by only {moved:e}");
    let (a, b) = kill_resume_and_compare(&tmp, &scene, 2);
    assert_eq!(std::fs::read(a.join("final/q.npy")).unwrap(), std::fs::read(b.join("final/q.npy")).unwrap());
}

#[test]
fn a_sweep_series_runs_both_schemes_and_draws_both_curves() {
    let tmp = Tmp::new("nf-sweep");
    let scene = PAIR.replace("t_end = 20.0", "t_end = 2.0").replace("correction = \"p3m\"", "")
        + r#"
[sweep]
result = "energy-drift"
x = "domain.cells"
[sweep.vary]
"domain.cells" = [[160], [320]]
[sweep.series]
"discretization.correction" = ["none", "p3m"]
"#;
    let path = tmp.write("s.toml", &scene);
    let out = tmp.path("out");
    let text = ok(&vpm(&["sweep", path.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    assert!(text.contains("series none") && text.contains("series p3m"), "{text}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[0].starts_with("run,series (discretization.correction),domain.cells"), "{}", rows[0]);
    assert_eq!(rows.len(), 5, "{csv}");
    assert!(rows[1].starts_with("0,\"none\",") && rows[3].starts_with("0,\"p3m\","), "{csv}");
    for d in ["s0-run00", "s0-run01", "s1-run00", "s1-run01"] {
        assert!(out.join(d).join("diagnostics.csv").is_file(), "{d}");
    }
    let p3m = std::fs::read_to_string(out.join("s1-run00/scene.toml")).unwrap();
    assert!(p3m.contains("correction = \"p3m\""), "{p3m}");
    assert!(out.join("sweep.png").is_file() && out.join("sweep.svg").is_file());
    // A series key also swept, and two series keys, are refused.
    let both = scene
        .replace("\"discretization.correction\" = [\"none\", \"p3m\"]", "\"domain.cells\" = [[160], [320]]");
    let o = vpm(&[
        "sweep",
        tmp.write("b.toml", &both).to_str().unwrap(),
        "--out",
        tmp.path("o2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.series.domain.cells"), "{}", stderr(&o));
    let two = scene.replace(
        "\"discretization.correction\" = [\"none\", \"p3m\"]",
        "\"discretization.correction\" = [\"none\"]\n\"time.dt\" = [0.05]",
    );
    let o = vpm(&[
        "sweep",
        tmp.write("t.toml", &two).to_str().unwrap(),
        "--out",
        tmp.path("o3").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.series has 2 keys"), "{}", stderr(&o));
}

#[test]
fn bad_near_field_values_exit_2_naming_the_key() {
    let tmp = Tmp::new("nf-bad");
    let cases: [(&str, &str, &str); 7] = [
        ("correction = \"p3m\"", "correction = \"pppm\"", "discretization.correction"),
        ("correction = \"p3m\"", "correction = \"p3m\"\ncutoff = -1.0", "discretization.cutoff"),
        (
            "correction = \"p3m\"",
            "correction = \"p3m\"\ncutoff = 3.0\nswitch_from = 3.0",
            "discretization.switch_from",
        ),
        ("correction = \"p3m\"", "correction = \"p3m\"\ncutoff = 200.0", "reaches half of domain.length[0]"),
        ("name = \"epdiff-h1\"", "name = \"epdiff-h1-potential\"\ng = 1.0", "no exact kernel in 1D"),
        (
            "length = [40.0]\ncells = [320]",
            "length = [40.0, 40.0]\ncells = [32, 32]",
            "no exact kernel in 2D",
        ),
        ("correction = \"p3m\"", "correction = \"p3m\"\nswitch_from = nan", "discretization.switch_from"),
    ];
    for (from, to, needle) in cases {
        let text = PAIR.replace(from, to);
        let path = tmp.write("bad.toml", &text);
        let o = vpm_in(&tmp.0, &["check", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{to}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{to}: expected {needle:?} in {}", stderr(&o));
    }
}
