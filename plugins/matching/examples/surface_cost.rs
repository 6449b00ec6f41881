//! Cost of one objective-and-gradient evaluation of surface matching (a forward shot, the
//! currents' data term and the reverse sweep) against the number of vertices, on the setup
//! of `scenes/match_sphere.toml`: a sphere of radius 0.2 matched to a lobed sphere in the
//! unit box, 32³ grid, H¹ metric with α = 0.1, Störmer–Verlet with Δt = 0.2 to T = 1, Newton
//! stage solves at 1e-12. The dense peer is `python3 benches/peers/dense_surfaces.py`.
//!
//! `cargo run --release -p vpm-matching --example surface_cost [-- CELLS LEVEL...]`
//! (defaults 32 and icosphere levels 1 to 6: 42 … 40962 vertices).

use std::time::Instant;

use vpm::adjoint::{AdjointParams, Shooting};
use vpm::prelude::*;
use vpm_matching::{MatchingProblem, Surfaces, TriangleMesh};

type Sf = Surfaces<CirculantLagrangian<3>, BSplineDistribution<3, BSpline3>>;

const C: [f64; 3] = [0.5, 0.5, 0.5];

/// The target's radius: three lobes about the z axis and a flattened top (as the scene's).
fn lobed(u: [f64; 3]) -> f64 {
    let (phi, ct) = (u[1].atan2(u[0]), u[2]);
    0.2 * (1.0 + 0.2 * (1.0 - ct * ct) * (3.0 * phi).cos() - 0.1 * ct.powi(3))
}

fn problem(cells: usize, level: usize) -> Result<Sf, Box<dyn std::error::Error>> {
    let grid = Grid::new([cells; 3], [1.0; 3])?;
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.1f64.powi(2)));
    let lag = CirculantLagrangian::new(grid.clone(), terms)?;
    let dist = BSplineDistribution::<3, BSpline3>::new(grid);
    let metric = (lag.clone(), dist.clone());
    let solver = SolverParams { tol: 1e-12, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver)?;
    let shooting = Shooting::new(integ, AdjointParams::default())?;
    let template = TriangleMesh::icosphere(level, C, |_| 0.2)?;
    let target = TriangleMesh::icosphere(level, C, lobed)?;
    Ok(Surfaces::new(shooting, metric, template, &target, 0.1, 1.0, 5)?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let cells = args.first().copied().unwrap_or(32);
    let levels: Vec<usize> = if args.len() > 1 { args[1..].to_vec() } else { (1..=6).collect() };
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all cores".into());
    println!("grid {cells}³, 5 steps of Störmer-Verlet to T = 1, RAYON_NUM_THREADS = {threads}");
    println!("{:>8} {:>8} {:>14} {:>14}", "vertices", "faces", "J + grad (ms)", "(min of reps)");
    for level in levels {
        let mut sf = problem(cells, level)?;
        let n = sf.dim();
        // A small outward push, so that the shot moves the vertices.
        let p0: Vec<f64> = sf.template().points.iter().map(|x| 1e-3 * (x - 0.5) / n as f64).collect();
        sf.evaluate(&p0)?;
        let reps = if n <= 3 * 2562 { 5 } else { 3 };
        let mut times = Vec::with_capacity(reps);
        for _ in 0..reps {
            let t = Instant::now();
            let e = sf.evaluate(&p0)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            assert!(e.objective.is_finite() && e.gradient.len() == n);
        }
        times.sort_by(f64::total_cmp);
        let faces = sf.template().faces.len();
        println!("{:>8} {faces:>8} {:>14.1} {:>14.1}", n / 3, times[reps / 2], times[0]);
    }
    Ok(())
}
