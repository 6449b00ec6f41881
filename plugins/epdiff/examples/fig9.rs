//! Paper Fig 9 (overtaking momentum filaments, 2D): a stronger patch behind a weaker one,
//! offset in y. Measurement of reconnection: along each row y, the number of separate
//! maxima of |u| (above 30% of the global max) and the x of the leading one, at t = 0 and
//! at the end. Before the collision the overlap rows show two fronts; after it the leading
//! front is one connected line across the rows of both patches.
//!
//! `cargo run --release -p epdiff --example fig9 [steps]`
use epdiff::init::MomentumProfile;
use epdiff::scenes::{filament_2d, FilamentScene};
use vpm::prelude::*;

fn rows(state: &ParticleState<2>, scene: &FilamentScene) -> Vec<(f64, usize, f64)> {
    let grid = Grid::new([scene.cells; 2], [1.0; 2]).unwrap();
    let mut integ = Integrator::new(
        epdiff::h1_lagrangian(&grid, scene.alpha).unwrap(),
        BSplineDistribution::<2, BSpline3>::new(grid.clone()),
        scene.scheme.clone(),
        scene.solver.clone(),
    )
    .expect("valid integrator");
    let (_, u) = integ.grid_fields(state).unwrap();
    let n = scene.cells;
    let speed: Vec<f64> = (0..n * n).map(|k| u.at(k).iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
    let gmax = speed.iter().cloned().fold(0.0, f64::max);
    (0..n)
        .step_by(n / 16)
        .map(|j| {
            let row = &speed[j * n..(j + 1) * n];
            let mut count = 0;
            let mut lead = f64::NAN;
            for i in 0..n {
                let (l, c, r) = (row[(i + n - 1) % n], row[i], row[(i + 1) % n]);
                if c > l && c >= r && c > 0.3 * gmax {
                    count += 1;
                    lead = i as f64 / n as f64; // rightmost (leading for rightward motion)
                }
            }
            (j as f64 / n as f64, count, lead)
        })
        .collect()
}

fn main() {
    let mut scene = FilamentScene::fig8();
    scene.profile = MomentumProfile::Sum(vec![
        MomentumProfile::TopHat { lo: [0.05, 0.2], hi: [0.15, 0.6], value: [2.0, 0.0] },
        MomentumProfile::TopHat { lo: [0.3, 0.4], hi: [0.4, 0.8], value: [1.0, 0.0] },
    ]);
    scene.loop_circle = ([0.35, 0.8], 0.08, 100);
    scene.steps = std::env::args().nth(1).map(|s| s.parse().expect("steps")).unwrap_or(1500);
    scene.every = 250;
    let start = {
        let grid = Grid::new([scene.cells; 2], [1.0; 2]).unwrap();
        let q = epdiff::init::lattice(&grid, scene.per_cell).unwrap();
        let p = epdiff::init::momenta_from_profile(
            &grid,
            &q,
            &scene.profile,
            epdiff::init::particle_volume(&grid, scene.per_cell),
        )
        .unwrap();
        ParticleState::<2>::new(q, p)
    };
    let before = rows(&start, &scene);
    let (r, end) = filament_2d(&scene).unwrap();
    let after = rows(&end, &scene);
    println!(
        "t_end = {:.3}; max P·J error {:.2e}, circulation error {:.2e}, energy error {:.2e}",
        r.t.last().unwrap(),
        r.pj_error.iter().cloned().fold(0.0, f64::max),
        r.circulation_error.iter().cloned().fold(0.0, f64::max),
        r.energy_error.iter().cloned().fold(0.0, f64::max)
    );
    println!("{:>6} | {:>8} {:>8} | {:>8} {:>8}", "y", "n(t=0)", "lead x", "n(end)", "lead x");
    for (b, a) in before.iter().zip(&after) {
        println!("{:6.3} | {:8} {:8.3} | {:8} {:8.3}", b.0, b.1, b.2, a.1, a.2);
    }
    println!("{:.3} ms per step", 1e3 * r.seconds_per_step);
}
