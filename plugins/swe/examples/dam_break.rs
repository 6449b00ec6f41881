//! Stoker's wet-bed dam break with the shallow-water VPM: the L1 error of the grid depth in
//! the rarefaction fan at t = 0.8, for 128…1024 cells, without smoothing (ℓ = 0) and with
//! a fixed smoothing length (ℓ = 0.02), where the error levels off at the O(ℓ) bias of the
//! smoothed model.
//!
//! Setup: g = 1, depth 1 on 1 < x < 3 and 0.5 elsewhere on periodic [0, 4), at rest, two
//! particles per cell with masses m = depth(x)·(h/2), cubic B-splines, Störmer–Verlet with
//! Δt ≈ 0.2 h/√g. The reference is Stoker's solution for the dam at x = 3 (deep side on the
//! left); the fans of the two dams do not meet before t = 1.
//!
//! Measured (Δt = 0.2h): ℓ = 0 gives 2.09e-2, 1.27e-2, 6.89e-3, 3.68e-3 at 128…1024 cells
//! (orders 0.72, 0.88, 0.91; 1.94e-3 and 0.92 at 2048); ℓ = 0.02 gives 2.45e-2, 2.04e-2,
//! 1.83e-2, 1.78e-2, levelling off at the smoothed model's own distance from Stoker. The
//! scheme has no dissipation: behind the shock (outside the fan, not measured) the depth
//! oscillates by about ±0.15 around h_m at every resolution with ℓ = 0.
//!
//! ```text
//! cargo run --release -p swe --example dam_break -- [--out DIR] [--ells 0,0.02]
//!     [--cells 128,256,512,1024] [--dt-factor 0.2] [--scheme stormer-verlet]
//! ```
//! writes `DIR/depth_ell{ℓ}_n{cells}.csv` (x, depth, exact depth) and `DIR/errors.csv`
//! (default DIR `runs/dam-break`).

use std::fs;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use swe::exact::Stoker;
use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;

const T_END: f64 = 0.8;
const G: f64 = 1.0;
const X_DAM: f64 = 3.0;

struct Options {
    out: PathBuf,
    ells: Vec<f64>,
    cells: Vec<usize>,
    dt_factor: f64,
    scheme: String,
}

fn parse() -> Options {
    let mut o = Options {
        out: PathBuf::from("runs/dam-break"),
        ells: vec![0.0, 0.02],
        cells: vec![128, 256, 512, 1024],
        dt_factor: 0.2,
        scheme: "stormer-verlet".into(),
    };
    let mut args = std::env::args().skip(1);
    let list = |s: String| -> Vec<String> { s.split(',').map(|x| x.trim().to_string()).collect() };
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--out" => o.out = PathBuf::from(val()),
            "--ells" => o.ells = list(val()).iter().map(|x| x.parse().expect("--ells: numbers")).collect(),
            "--cells" => {
                o.cells = list(val()).iter().map(|x| x.parse().expect("--cells: integers")).collect()
            }
            "--dt-factor" => o.dt_factor = val().parse().expect("--dt-factor: a number"),
            "--scheme" => o.scheme = val(),
            "-h" | "--help" => {
                println!(
                    "dam_break [--out DIR] [--ells 0,0.02] [--cells 128,256,512,1024] [--dt-factor 0.2] \
                     [--scheme NAME]"
                );
                std::process::exit(0);
            }
            other => panic!("unknown argument {other}"),
        }
    }
    o
}

/// One run: the grid depth at t = 0.8 and the mean |error| over the fan's nodes.
struct Run {
    x: Vec<f64>,
    depth: Vec<f64>,
    exact: Vec<f64>,
    fan_error: f64,
    fan_nodes: usize,
    steps: usize,
    seconds: f64,
}

fn run(cells: usize, ell: f64, dt_factor: f64, scheme: &str) -> Run {
    let start = Instant::now();
    let grid = Grid::new([cells], [4.0]).unwrap();
    let depth = |x: [f64; 1]| if x[0] > 1.0 && x[0] < 3.0 { 1.0 } else { 0.5 };
    let mut state = lattice_state(&grid, 2, depth, |_, _| [0.0]).unwrap();
    let h = grid.spacing()[0];
    let steps = (T_END / (dt_factor * h / G.sqrt())).ceil() as usize;
    let dt = T_END / steps as f64;
    let mut integ = Integrator::new(
        ShallowWater::new(&grid, G, ell).unwrap(),
        BSplineDistribution::<1, BSpline3>::new(grid.clone()),
        Scheme::by_name(scheme).unwrap(),
        SolverParams { kind: SolverKind::Auto, tol: 1e-12, max_iter: 200, ..Default::default() },
    )
    .expect("valid integrator");
    for _ in 0..steps {
        integ.step(&mut state, dt).unwrap_or_else(|e| panic!("{cells} cells, ℓ = {ell}: {e}"));
    }
    let exact = Stoker::new(G, 1.0, 0.5);
    let (a, b) = exact.fan(T_END);
    let rho = integ.grid_density(&state).to_vec();
    let x: Vec<f64> = (0..grid.nodes()).map(|k| grid.node_position(k)[0]).collect();
    // The exact profile of both dams: the one at x = 3 (deep left) and its mirror at x = 1.
    let ex: Vec<f64> = x
        .iter()
        .map(|&xk| if xk >= 2.0 { exact.at(xk - X_DAM, T_END).0 } else { exact.at(1.0 - xk, T_END).0 })
        .collect();
    let (mut sum, mut count) = (0.0, 0);
    for (k, r) in rho.iter().enumerate() {
        let xi = x[k] - X_DAM;
        if xi >= a && xi <= b {
            sum += (r - exact.at(xi, T_END).0).abs();
            count += 1;
        }
    }
    Run {
        x,
        depth: rho,
        exact: ex,
        fan_error: sum / count as f64,
        fan_nodes: count,
        steps,
        seconds: start.elapsed().as_secs_f64(),
    }
}

fn main() -> std::io::Result<()> {
    let o = parse();
    fs::create_dir_all(&o.out)?;
    let mut summary = fs::File::create(o.out.join("errors.csv"))?;
    writeln!(summary, "ell,cells,steps,fan_nodes,l1_fan_error,order")?;
    let stoker = Stoker::new(G, 1.0, 0.5);
    println!(
        "Stoker: h_m = {:.6}, u_m = {:.6}, shock speed {:.6}; fan at t = {T_END}: {:?}",
        stoker.h_m,
        stoker.u_m,
        stoker.shock_speed,
        stoker.fan(T_END)
    );
    for &ell in &o.ells {
        println!("\nℓ = {ell}, {} , Δt = {}·h/√g", o.scheme, o.dt_factor);
        println!(
            "{:>6} {:>6} {:>6} {:>11} {:>6} {:>8}",
            "cells", "steps", "nodes", "L1 fan", "order", "time/s"
        );
        let mut prev: Option<f64> = None;
        for &cells in &o.cells {
            let r = run(cells, ell, o.dt_factor, &o.scheme);
            let order = prev.map(|p| (p / r.fan_error).log2());
            println!(
                "{cells:>6} {:>6} {:>6} {:>11.3e} {:>6} {:>8.1}",
                r.steps,
                r.fan_nodes,
                r.fan_error,
                order.map_or("-".to_string(), |o| format!("{o:.2}")),
                r.seconds
            );
            writeln!(
                summary,
                "{ell},{cells},{},{},{:e},{}",
                r.steps,
                r.fan_nodes,
                r.fan_error,
                order.map_or(String::new(), |o| format!("{o:.4}"))
            )?;
            prev = Some(r.fan_error);
            let mut f = fs::File::create(o.out.join(format!("depth_ell{ell}_n{cells}.csv")))?;
            writeln!(f, "x,depth,exact")?;
            for ((x, d), e) in r.x.iter().zip(&r.depth).zip(&r.exact) {
                writeln!(f, "{x},{d:.12e},{e:.12e}")?;
            }
        }
    }
    println!("\nwrote {}", o.out.display());
    Ok(())
}
