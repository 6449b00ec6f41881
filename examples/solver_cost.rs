//! Cost per step of fixed point against Newton (and auto) on one 2D case: a 64² grid,
//! 128² particles with a smooth shear momentum, H¹ with α = 0.1, cubic B-splines.
//!
//! Run: `cargo run --release -p vpm --example solver_cost`

use std::time::Instant;

use vpm::prelude::*;

fn main() {
    let grid = Grid::new([64, 64], [1.0, 1.0]).unwrap();
    let (mut q, mut p) = (Vec::new(), Vec::new());
    let n = 128;
    let vol = 1.0 / (n * n) as f64;
    for j in 0..n {
        for i in 0..n {
            let (x, y) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
            q.extend([x, y]);
            let tau = 2.0 * std::f64::consts::PI;
            p.extend([vol * (tau * y).sin(), vol * 0.5 * (tau * x).cos()]);
        }
    }
    println!("threads {}", rayon::current_num_threads());
    println!(
        "{:20} {:12} {:>8} {:>10} {:>10} {:>10} {:>10}",
        "scheme", "solver", "dt", "ms/step", "iter/step", "G/step", "G'/step"
    );
    for scheme in ["symplectic-euler-a", "stormer-verlet", "implicit-midpoint"] {
        for dt in [2e-3, 2e-2] {
            for kind in SolverKind::ALL {
                let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
                terms.extend(vpm::linalg::fe::stiffness(&grid, 0.01));
                let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
                let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
                let mut integ = Integrator::new(
                    lag,
                    dist,
                    Scheme::by_name(scheme).unwrap(),
                    SolverParams::with_kind(kind),
                )
                .expect("valid integrator");
                let mut s = ParticleState::<2>::new(q.clone(), p.clone());
                let steps = 10;
                let (mut it, mut g, mut jv) = (0, 0, 0);
                let t0 = Instant::now();
                let mut failed = None;
                for _ in 0..steps {
                    match integ.step(&mut s, dt) {
                        Ok(info) => {
                            it += info.iterations;
                            g += info.map_evals;
                            jv += info.jacobian_evals;
                        }
                        Err(e) => {
                            failed = Some(e.to_string());
                            break;
                        }
                    }
                }
                let ms = t0.elapsed().as_secs_f64() * 1e3 / steps as f64;
                match failed {
                    None => println!(
                        "{scheme:20} {:12} {dt:>8.0e} {ms:>10.2} {:>10.1} {:>10.1} {:>10.1}",
                        kind.name(),
                        it as f64 / steps as f64,
                        g as f64 / steps as f64,
                        jv as f64 / steps as f64
                    ),
                    Some(e) => println!("{scheme:20} {:12} {dt:>8.0e} failed: {e}", kind.name()),
                }
            }
        }
    }
}
