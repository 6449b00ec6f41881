//! The near field's pair table on Fig 5's particles after the peakons have formed: pairs per
//! particle, and the time to build the table and to apply it once (medians of 7), per pair.
//!
//! `cargo run --release -p epdiff --example nearfield_pairs -- [PER_ALPHA]` (default 8)
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::{h1_lagrangian, H1Kernel1d};
use vpm::nearfield::{NearField, NearFieldParams};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverKind, SolverParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let per_alpha: usize = std::env::args().nth(1).map_or(8, |a| a.parse().expect("an integer"));
    let (length, cells) = (50.0, 50 * per_alpha);
    let grid = Grid::new([cells], [length]).unwrap();
    let near = || {
        let mut lag = h1_lagrangian(&grid, 1.0).unwrap();
        let kernel = Box::new(H1Kernel1d::new(1.0, length).unwrap());
        NearField::new::<BSpline3, _>(&mut lag, kernel, NearFieldParams::default()).unwrap()
    };
    // Fig 5's particles, moved to t = 50 by the plain scheme (the peakons gather them).
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Sech2 { center: [10.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    let mut state = ParticleState::<1>::new(q, p);
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = 1e-12;
    let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
    let lag = h1_lagrangian(&grid, 1.0).unwrap();
    let mut integ =
        Integrator::new(lag, dist, Scheme::by_name("symplectic-euler-a").unwrap(), solver).unwrap();
    let dt = 0.2 * length / cells as f64;
    for _ in 0..(50.0 / dt).round() as usize {
        integ.step(&mut state, dt).unwrap();
    }
    let mut nf = near();
    let n = state.q().len();
    nf.prepare(state.q());
    let pairs = nf.pairs() as f64;
    let mut q = state.q().to_vec();
    let build: Vec<f64> = (0..7)
        .map(|k| {
            // A new position each time, so that the table is rebuilt, not reused.
            q[0] += 1e-12 * (k + 1) as f64;
            let t = std::time::Instant::now();
            nf.prepare(&q);
            t.elapsed().as_secs_f64()
        })
        .collect();
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    let apply: Vec<f64> = (0..7)
        .map(|_| {
            let t = std::time::Instant::now();
            nf.add(state.p(), Some(&mut v), Some(&mut a));
            t.elapsed().as_secs_f64()
        })
        .collect();
    let (b, ap) = (median(build), median(apply));
    println!(
        "threads {}; {per_alpha} per α, {n} particles: {:.1} pairs per particle; build {:.2} ms ({:.1} ns/pair), \
         apply {:.3} ms ({:.2} ns/pair)",
        rayon::current_num_threads(),
        pairs / n as f64,
        b * 1e3,
        b * 1e9 / pairs,
        ap * 1e3,
        ap * 1e9 / pairs
    );
}
