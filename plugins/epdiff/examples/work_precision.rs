//! Work-precision benchmark (issue #5): wall time against error for every scheme × solver
//! on four problems with exact references —
//! (a) one periodic peakon (α = 0.25, L = 1, speed c = (P/2α)coth(L/2α) = 1): |Q(T) − Q₀ − cT|
//!     at T = 1, Δt = h/4;
//! (b) Fig 7 overtaking phase shift against ln 4 (α = 1, L = 80, Δt = h/2);
//! (c) Fig 5 first-peakon speed of m₀ = sech²(x − 15) against 2/3 (α = 1, L = 60, Δt = h/2);
//! (d) time-integration error alone on a smooth 2D case (32², 4096 particles, α = 0.2,
//!     Gaussian momentum, T = 0.1): max|Q − Q_ref| against composition-4 at Δt_min/64 on
//!     the same grid.
//!
//! `cargo run --release -p epdiff --example work_precision [-- --quick] [--out benches/results] [--peers]`
//!
//! Writes `work_precision.csv` and `work_precision.png` (log-log, one panel per problem, one
//! line per scheme × solver; with `--peers` also the Python peers' points) and prints fitted
//! slopes (error vs h for a–c, error vs Δt for d). Wall time: median of 3 runs for runs
//! shorter than 0.5 s, else one run.

#[path = "common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};

use common::{integrator, loglog_slope, machine, median, solver, timed, SCHEMES, SOLVERS};
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::peakons::{find_peaks, fit_line, phase_shift, PeakTrack, Refine};
use epdiff::scenes::{overtaking_reference, run_1d, Line1d, RunError};
use plotters::prelude::*;
use vpm::{Grid, ParticleState, Scheme, SolverKind};

#[derive(Clone, Debug)]
struct Row {
    problem: &'static str,
    method: String,
    scheme: String,
    solver: String,
    n: usize,
    h: f64,
    dt: f64,
    runs: usize,
    wall_s: f64,
    measured: f64,
    exact: f64,
    error: f64,
    status: String,
}

const PROBLEMS: [(&str, &str); 4] = [
    ("peakon", "(a) periodic peakon: |Q(T) - exact|"),
    ("fig7", "(b) Fig 7 phase shift: |shift - ln 4|"),
    ("fig5", "(c) Fig 5 first-peakon speed: |c - 2/3|"),
    ("smooth2d", "(d) 2D smooth, time error: max|Q - Q_ref|"),
];

/// Median wall time: repeat runs shorter than 0.5 s to three.
fn measure<F: FnMut() -> Result<f64, String>>(mut f: F) -> (Result<f64, String>, f64, usize) {
    let (r, w) = timed(&mut f);
    if r.is_err() || w > 0.5 {
        return (r, w, 1);
    }
    let mut ws = vec![w];
    for _ in 0..2 {
        ws.push(timed(&mut f).1);
    }
    (r, median(&mut ws), 3)
}

fn line_cfg(
    scheme: &str,
    kind: SolverKind,
    length: f64,
    per_alpha: usize,
    dt_over_h: f64,
    t_end: f64,
    sample: f64,
) -> Line1d {
    let cells = (length * per_alpha as f64).round() as usize;
    let h = length / cells as f64;
    Line1d {
        alpha: 1.0,
        length,
        cells,
        dt: dt_over_h * h,
        t_end,
        sample_dt: sample,
        scheme: Scheme::by_name(scheme).expect("scheme"),
        solver: solver(kind),
        near: None,
    }
}

fn track(cfg: &Line1d, state: &mut ParticleState<1>) -> Result<PeakTrack, RunError> {
    let h = cfg.length / cfg.cells as f64;
    let mut tr = PeakTrack::new();
    let (alpha, length) = (cfg.alpha, cfg.length);
    run_1d(cfg, state, |t, u, _| {
        if let Some(pk) = find_peaks(u, h, 0.0, Refine::Exponential { alpha }).first() {
            tr.push(t, pk.position, pk.height, length);
        }
    })?;
    Ok(tr)
}

fn peakon_case(scheme: &str, kind: SolverKind, n: usize) -> Result<f64, String> {
    let (alpha, l, t_end, q0): (f64, f64, f64, f64) = (0.25, 1.0, 1.0, 0.3);
    let p = 2.0 * alpha * (l / (2.0 * alpha)).tanh();
    let c = epdiff::peakons::periodic_peakon_speed(p, alpha, l);
    let h = l / n as f64;
    let dt = h / 4.0;
    let steps = (t_end / dt).round() as usize;
    let mut integ = integrator([n], [l], alpha, scheme, solver(kind));
    let mut s = ParticleState::<1>::new(vec![q0], vec![p]);
    for _ in 0..steps {
        integ.step(&mut s, dt).map_err(|e| e.to_string())?;
    }
    Ok(s.q()[0] - (q0 + c * t_end))
}

fn fig7_case(scheme: &str, kind: SolverKind, r: usize, t_star: f64) -> Result<f64, String> {
    let l = 80.0;
    let cfg = line_cfg(scheme, kind, l, r, 0.5, 80.0, 0.1);
    let mut s = ParticleState::<1>::new(vec![0.0, 20.0], vec![2.0 * (l / 2.0).tanh(), (l / 2.0).tanh()]);
    let tr = track(&cfg, &mut s).map_err(|e| e.to_string())?;
    phase_shift(&tr.t, &tr.x, (0.0, 20.0), (60.0, 80.0), t_star).map(|p| p.shift).map_err(|e| e.to_string())
}

fn fig5_case(scheme: &str, kind: SolverKind, r: usize) -> Result<f64, String> {
    let window = (25.0, 40.0);
    let cfg = line_cfg(scheme, kind, 60.0, r, 0.5, window.1, 0.1);
    let grid = Grid::new([cfg.cells], [cfg.length]).map_err(|e| e.to_string())?;
    let q = lattice(&grid, 2).map_err(|e| e.to_string())?;
    let prof = MomentumProfile::Sech2 { center: [15.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).map_err(|e| e.to_string())?;
    let mut s = ParticleState::<1>::new(q, p);
    let tr = track(&cfg, &mut s).map_err(|e| e.to_string())?;
    fit_line(&tr.t, &tr.x, window).map(|f| f.slope).map_err(|e| e.to_string())
}

const S2D: (usize, f64, f64) = (32, 0.2, 0.1); // cells, alpha, T

fn smooth2d_state() -> ParticleState<2> {
    let grid = Grid::new([S2D.0; 2], [1.0; 2]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Gaussian { center: [0.5, 0.5], width: 0.12, amplitude: [1.0, 0.5] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    ParticleState::new(q, p)
}

fn smooth2d_run(scheme: &str, kind: SolverKind, dt: f64) -> Result<Vec<f64>, String> {
    let mut integ = integrator([S2D.0; 2], [1.0; 2], S2D.1, scheme, solver(kind));
    let mut s = smooth2d_state();
    let steps = (S2D.2 / dt).round() as usize;
    for _ in 0..steps {
        integ.step(&mut s, dt).map_err(|e| e.to_string())?;
    }
    Ok(s.q().to_vec())
}

fn run_peer(script: &str, out: &Path, quick: bool) -> Option<PathBuf> {
    let csv = out.join(format!("peer_{script}.csv"));
    let mut cmd = std::process::Command::new("python3");
    cmd.arg(format!("benches/peers/{script}.py")).arg("--out").arg(&csv);
    if quick {
        cmd.arg("--quick");
    }
    eprintln!("running peer {script} ...");
    match cmd.output() {
        Ok(o) if o.status.success() => Some(csv),
        Ok(o) => {
            eprintln!("peer {script} failed: {}", String::from_utf8_lossy(&o.stderr));
            None
        }
        Err(e) => {
            eprintln!("cannot run python3: {e}");
            None
        }
    }
}

/// Rows (problem, wall, error) from a peer CSV (`problem`, `wall_s`, `error` columns).
fn read_peer(path: &Path, method: &str) -> Vec<Row> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(pc), Some(wc), Some(ec)) = (col("problem"), col("wall_s"), col("error")) else {
        return Vec::new();
    };
    let mut rows = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() <= pc.max(wc).max(ec) {
            continue;
        }
        let problem = match f[pc] {
            "periodic_peakon" => "peakon",
            "overtaking_fig7" => "fig7",
            "sech2_fig5" => "fig5",
            _ => continue,
        };
        let (wall, err) = (f[wc].parse().unwrap_or(f64::NAN), f[ec].parse().unwrap_or(f64::NAN));
        rows.push(Row {
            problem,
            method: method.into(),
            scheme: method.into(),
            solver: "-".into(),
            n: 0,
            h: f64::NAN,
            dt: f64::NAN,
            runs: 0,
            wall_s: wall,
            measured: f64::NAN,
            exact: f64::NAN,
            error: err,
            status: "ok".into(),
        });
    }
    rows
}

fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(30, 30, 30),
    ];
    C[i % C.len()]
}

static FONT: &[u8] = include_bytes!("../../../driver/assets/DejaVuSans.ttf");

fn plot(rows: &[Row], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    for style in [FontStyle::Normal, FontStyle::Bold] {
        let _ = plotters::style::register_font("sans-serif", style, FONT);
    }
    let root = BitMapBackend::new(path, (1000, 740)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 2));
    for (pi, ((prob, title), area)) in PROBLEMS.iter().zip(panels.iter()).enumerate() {
        let pts: Vec<&Row> =
            rows.iter().filter(|r| r.problem == *prob && r.error.is_finite() && r.wall_s > 0.0).collect();
        if pts.is_empty() {
            continue;
        }
        let floor = 1e-16;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
        for r in &pts {
            x0 = x0.min(r.wall_s);
            x1 = x1.max(r.wall_s);
            y0 = y0.min(r.error.abs().max(floor));
            y1 = y1.max(r.error.abs().max(floor));
        }
        let mut chart = ChartBuilder::on(area)
            .caption(*title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 / 1.5..x1 * 1.5).log_scale(), (y0 / 2.0..y1 * 2.0).log_scale())?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("wall time (s)")
            .y_desc("error")
            .label_style(("sans-serif", 13))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        let mut methods: Vec<(String, String, String)> = Vec::new();
        for r in &pts {
            let key = (r.method.clone(), r.scheme.clone(), r.solver.clone());
            if !methods.contains(&key) {
                methods.push(key);
            }
        }
        for (m, sch, sol) in &methods {
            let mut line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|r| &r.method == m && &r.scheme == sch && &r.solver == sol)
                .map(|r| (r.wall_s, r.error.abs().max(floor)))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let ci =
                SCHEMES.iter().position(|s| s == sch).unwrap_or(if m.contains("npeakon") { 5 } else { 7 });
            let si = SOLVERS.iter().position(|k| k.name() == sol).unwrap_or(0);
            let c = color(ci);
            let width = [2, 1, 1][si];
            let label = if m == "vpm" { format!("{sch} / {sol}") } else { m.clone() };
            let s = chart.draw_series(LineSeries::new(line.clone(), c.stroke_width(width)))?;
            if pi == 0 || m != "vpm" {
                s.label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
            }
            match si {
                0 => {
                    chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
                }
                1 => {
                    chart.draw_series(line.iter().map(|&p| TriangleMarker::new(p, 6, c)))?;
                }
                _ => {
                    chart.draw_series(line.iter().map(|&p| Cross::new(p, 5, c)))?;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font(("sans-serif", 11))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let peers = args.iter().any(|a| a == "--peers");
    let out = common::out_dir(&args);
    println!("# work_precision {} — {}", if quick { "--quick" } else { "full" }, machine());

    let peakon_n: &[usize] = if quick { &[32, 64, 128] } else { &[32, 64, 128, 256, 512] };
    let fig_r: &[usize] = if quick { &[2, 4, 8] } else { &[2, 4, 8, 16] };
    let dts: &[f64] = if quick { &[0.02, 0.01, 0.005] } else { &[0.02, 0.01, 0.005, 0.0025] };
    let ln4 = 4f64.ln();
    let (ref_shift, t_star) = overtaking_reference().expect("2-peakon reference");
    println!("# Fig 7 exact 2-peakon ODE with the same windows: {ref_shift:.9} (ln 4 = {ln4:.9}), t* = {t_star:.3}");

    let mut rows = Vec::new();
    let push = |rows: &mut Vec<Row>,
                problem: &'static str,
                sch: &str,
                k: SolverKind,
                n: usize,
                h: f64,
                dt: f64,
                res: (Result<f64, String>, f64, usize),
                exact: f64,
                err_of: &dyn Fn(f64) -> f64| {
        let (r, wall, runs) = res;
        let (measured, error, status) = match r {
            Ok(v) => (v, err_of(v), "ok".to_string()),
            Err(e) => (f64::NAN, f64::NAN, format!("failed: {}", e.replace(',', ";"))),
        };
        println!(
            "{problem:9} {sch:19} {:12} n {n:5} dt {dt:9.3e} wall {wall:9.4}s ({runs}) error {error:10.3e} {}",
            k.name(),
            if status == "ok" { "" } else { &status }
        );
        rows.push(Row {
            problem,
            method: "vpm".into(),
            scheme: sch.into(),
            solver: k.name().into(),
            n,
            h,
            dt,
            runs,
            wall_s: wall,
            measured,
            exact,
            error,
            status,
        });
    };

    // Reference for (d): composition-4 at Δt_min/64 (quick: /16), same grid.
    let dt_ref = dts[dts.len() - 1] / if quick { 16.0 } else { 64.0 };
    let (qref, wref) = timed(|| smooth2d_run("composition-4", SolverKind::FixedPoint, dt_ref));
    let qref = qref.expect("2D reference run");
    println!("# (d) reference: composition-4 + fixed-point, dt = {dt_ref:.3e}, {wref:.1} s");

    for sch in SCHEMES {
        for k in SOLVERS {
            for &n in peakon_n {
                let h = 1.0 / n as f64;
                let res = measure(|| peakon_case(sch, k, n));
                push(&mut rows, "peakon", sch, k, n, h, h / 4.0, res, 0.0, &|v: f64| v.abs());
            }
            for &r in fig_r {
                let h = 1.0 / r as f64;
                let res = measure(|| fig7_case(sch, k, r, t_star));
                push(&mut rows, "fig7", sch, k, 80 * r, h, h / 2.0, res, ln4, &|v: f64| (v - ln4).abs());
            }
            for &r in fig_r {
                let h = 1.0 / r as f64;
                let res = measure(|| fig5_case(sch, k, r));
                push(&mut rows, "fig5", sch, k, 60 * r, h, h / 2.0, res, 2.0 / 3.0, &|v: f64| {
                    (v - 2.0 / 3.0).abs()
                });
            }
            for &dt in dts {
                let qr = &qref;
                let res = measure(|| {
                    smooth2d_run(sch, k, dt)
                        .map(|q| q.iter().zip(qr).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())))
                });
                push(&mut rows, "smooth2d", sch, k, S2D.0, 1.0 / S2D.0 as f64, dt, res, 0.0, &|v: f64| v);
            }
        }
    }

    // Fitted slopes.
    println!("\n# fitted slopes (least squares on log-log): error vs h (a, b, c; Δt ∝ h), error vs Δt (d)");
    println!("{:19} {:12} {:>8} {:>8} {:>8} {:>8}", "scheme", "solver", "peakon", "fig7", "fig5", "2d-dt");
    for sch in SCHEMES {
        for k in SOLVERS {
            let slope = |p: &str, by_dt: bool| {
                let rr: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.problem == p && r.scheme == sch && r.solver == k.name())
                    .collect();
                let x: Vec<f64> = rr.iter().map(|r| if by_dt { r.dt } else { r.h }).collect();
                let y: Vec<f64> = rr.iter().map(|r| r.error).collect();
                loglog_slope(&x, &y)
            };
            println!(
                "{sch:19} {:12} {:8.2} {:8.2} {:8.2} {:8.2}",
                k.name(),
                slope("peakon", false),
                slope("fig7", false),
                slope("fig5", false),
                slope("smooth2d", true)
            );
        }
    }

    if peers {
        let ok = std::process::Command::new("python3")
            .args(["-c", "import numpy, scipy"])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if ok {
            for (script, method) in
                [("npeakon", "npeakon.py (DOP853)"), ("spectral_ch", "spectral_ch.py (RK4)")]
            {
                if let Some(csv) = run_peer(script, &out, quick) {
                    let pr = read_peer(&csv, method);
                    println!("# peer {method}: {} points", pr.len());
                    for r in &pr {
                        println!(
                            "peer {:9} {method:22} wall {:9.4}s error {:10.3e}",
                            r.problem, r.wall_s, r.error
                        );
                    }
                    rows.extend(pr);
                }
            }
        } else {
            println!("# --peers: python3 with numpy and scipy not available; skipped");
        }
    }

    let csv = out.join("work_precision.csv");
    let mut text =
        String::from("problem,method,scheme,solver,n,h,dt,runs,wall_s,measured,exact,error,status\n");
    for r in &rows {
        text += &format!(
            "{},{},{},{},{},{:.6e},{:.6e},{},{:.6e},{:.10e},{:.10e},{:.6e},{}\n",
            r.problem,
            r.method,
            r.scheme,
            r.solver,
            r.n,
            r.h,
            r.dt,
            r.runs,
            r.wall_s,
            r.measured,
            r.exact,
            r.error,
            r.status
        );
    }
    std::fs::write(&csv, text).expect("write CSV");
    let png = out.join("work_precision.png");
    match plot(&rows, &png) {
        Ok(()) => println!("# wrote {} and {}", csv.display(), png.display()),
        Err(e) => println!("# wrote {}; plot failed: {e}", csv.display()),
    }
}
