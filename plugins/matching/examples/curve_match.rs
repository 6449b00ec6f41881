//! A circle matched to a three-lobed shape with concavities through currents (the kind of
//! example of Cotter 2008), with the deformed grid carried along as passive tracers.
//!
//! `cargo run --release -p vpm-matching --example curve_match [-- OUT_DIR]` (default
//! `vpm-curve-match` in the temporary folder; 1–3 min): writes `matching.csv` (one row per L-BFGS iteration), `template.csv`,
//! `target.csv`, `matched.csv` and `grid_lines.csv` (line, x, y). The figure
//! (`docs/img/curve_match.png`/`.svg`: the curves with the deformed grid, and the objective,
//! data term, energy and gradient norm against the iteration) is drawn from them by
//! `python3 plugins/matching/examples/plot_curve_match.py OUT_DIR` (matplotlib).

use std::fmt::Write as _;
use std::path::PathBuf;

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_matching::{minimize, Curves, MatchParams, MatchingProblem, Polyline};

const CELLS: usize = 48;
const STEPS: usize = 10;

fn shape(n: usize, eps: f64) -> Polyline {
    let points = (0..n)
        .flat_map(|i| {
            let th = std::f64::consts::TAU * i as f64 / n as f64;
            let r = 0.2 * (1.0 + eps * (3.0 * th).cos());
            [0.5 + r * th.cos(), 0.5 + r * th.sin()]
        })
        .collect();
    Polyline { points, closed: true }
}

fn problem(sigma: f64) -> Curves<2, CirculantLagrangian<2>, BSplineDistribution<2, BSpline3>> {
    let grid = Grid::new([CELLS, CELLS], [1.0, 1.0]).unwrap();
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.1f64.powi(2)));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<2, BSpline3>::new(grid);
    let metric = (lag.clone(), dist.clone());
    let solver = SolverParams { tol: 1e-12, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let shooting = Shooting::new(integ, AdjointParams::default()).unwrap();
    Curves::new(shooting, metric, shape(40, 0.0), &shape(61, 0.25), sigma, 1.0, STEPS).unwrap()
}

fn csv(points: &[f64]) -> String {
    points.chunks_exact(2).fold(String::from("x,y\n"), |mut s, p| {
        let _ = writeln!(s, "{},{}", p[0], p[1]);
        s
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out =
        std::env::args().nth(1).map_or_else(|| std::env::temp_dir().join("vpm-curve-match"), PathBuf::from);
    std::fs::create_dir_all(&out)?;
    let n = 80;
    let d1 = problem(1.0).evaluate(&vec![0.0; n])?.data;
    let sigma = (d1 / 0.05).sqrt();
    let cv = problem(sigma);
    let params =
        MatchParams { gtol: 1e-6, max_iter: 2000, csv: Some(out.join("matching.csv")), ..Default::default() };
    let (res, mut cv) = minimize(cv, &vec![0.0; n], &params)?;
    println!(
        "40-point circle → 61-point three-lobed shape, grid {CELLS}², {STEPS} steps: {} iterations, {} evaluations, \
         {:.1} s, {}; data 0.05 → {:.3e}, energy {:.3e}, |grad J| {:.2e}",
        res.iterations,
        res.evaluations,
        res.wall_s,
        res.reason,
        res.best.data,
        res.best.energy,
        res.best.gradient.iter().map(|g| g * g).sum::<f64>().sqrt()
    );
    // Grid lines as passive tracers (zero momentum) shot with the template.
    let (lines, per) = (11, 100);
    let mut q = cv.template().points.clone();
    let mut p = res.p0.clone();
    for l in 0..lines {
        let c = 0.1 + 0.8 * l as f64 / (lines - 1) as f64;
        for k in 0..per {
            let s = 0.1 + 0.8 * k as f64 / (per - 1) as f64;
            q.extend([c, s, s, c]);
            p.extend([0.0; 4]);
        }
    }
    // Each tracer group holds one point of a vertical line (c, s) and one of a horizontal
    // line (s, c); split them into polylines.
    let (qt, _) = cv.shooting_mut().shoot(&q, &p, 1.0 / STEPS as f64, STEPS)?;
    let tr = &qt[n..];
    let mut grid_lines: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 2 * lines];
    for l in 0..lines {
        for k in 0..per {
            let o = (l * per + k) * 4;
            grid_lines[l].push((tr[o], tr[o + 1]));
            grid_lines[lines + l].push((tr[o + 2], tr[o + 3]));
        }
    }
    let mut gl = String::from("line,x,y\n");
    for (i, line) in grid_lines.iter().enumerate() {
        for (x, y) in line {
            let _ = writeln!(gl, "{i},{x},{y}");
        }
    }
    std::fs::write(out.join("grid_lines.csv"), gl)?;
    std::fs::write(out.join("template.csv"), csv(&cv.template().points))?;
    std::fs::write(out.join("target.csv"), csv(&shape(61, 0.25).points))?;
    std::fs::write(out.join("matched.csv"), csv(&res.best.q_final))?;
    println!("wrote {}", out.display());
    Ok(())
}
