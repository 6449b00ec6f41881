//! The cost of a Fig 5 step with and without the exact near field's grid form, on the
//! clustered particles: the plain scheme moves the Fig 5 datum to `T0` (the peakons have
//! gathered the particles by then), then segments of `STEPS` steps from that state are timed
//! with the plain scheme and with the grid form (cutoff α, switch from α/2), alternating,
//! `REPEATS` times; medians (and the spread) of ms/step, and their ratio, with the thread
//! count. Both run symplectic Euler A with the fixed point at 1e-12 and Δt = h/5, as Fig 5.
//!
//! `cargo run --release -p epdiff --example nearfield_cost -- [PER_ALPHA [T0 [STEPS [REPEATS]]]]`
//! (default 16 per α, T0 = 40, 400 steps, 7 repeats).
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::{h1_lagrangian, H1Kernel1d};
use vpm::nearfield::{NearField, NearFieldParams, NearForm};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverKind, SolverParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let arg = |i: usize, default: f64| args.get(i).copied().unwrap_or(default);
    let (per_alpha, t0) = (arg(0, 16.0) as usize, arg(1, 40.0));
    let (steps, repeats) = (arg(2, 400.0) as usize, arg(3, 7.0) as usize);
    let (length, alpha, cells) = (50.0, 1.0, 50 * per_alpha);
    let grid = Grid::new([cells], [length]).unwrap();
    let dt = 0.2 * length / cells as f64;
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = 1e-12;
    solver.max_iter = 200;
    let integrator = |near: bool| {
        let mut lag = h1_lagrangian(&grid, alpha).unwrap();
        let near = near.then(|| {
            let params = NearFieldParams {
                cutoff: per_alpha as f64,
                switch_from: 0.5 * per_alpha as f64,
                form: NearForm::Grid,
                ..Default::default()
            };
            let kernel = Box::new(H1Kernel1d::new(alpha, length).unwrap());
            NearField::new::<BSpline3, _>(&mut lag, kernel, params).unwrap()
        });
        let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
        let scheme = Scheme::by_name("symplectic-euler-a").unwrap();
        let mut integ = Integrator::new(lag, dist, scheme, solver.clone()).unwrap();
        integ.set_near_field(near);
        integ
    };
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Sech2 { center: [10.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    let mut start = ParticleState::<1>::new(q, p);
    let mut plain = integrator(false);
    for _ in 0..(t0 / dt).round() as usize {
        plain.step(&mut start, dt).unwrap();
    }
    let mut integs = [plain, integrator(true)];
    let mut ms = [Vec::new(), Vec::new()];
    let mut iterations = [0usize; 2];
    for _ in 0..repeats {
        for (w, integ) in integs.iter_mut().enumerate() {
            let mut state = start.clone();
            let t = std::time::Instant::now();
            for _ in 0..steps {
                iterations[w] += integ.step(&mut state, dt).unwrap().iterations;
            }
            ms[w].push(t.elapsed().as_secs_f64() * 1e3 / steps as f64);
        }
    }
    let spread =
        |v: &[f64]| (v.iter().copied().fold(f64::MAX, f64::min), v.iter().copied().fold(0.0, f64::max));
    let (mp, mg) = (median(ms[0].clone()), median(ms[1].clone()));
    println!(
        "threads {}; {per_alpha} per α, {} particles, from t = {t0}, {steps} steps × {repeats}",
        rayon::current_num_threads(),
        start.q().len()
    );
    for (w, name) in ["plain", "grid form"].iter().enumerate() {
        let (lo, hi) = spread(&ms[w]);
        let its = iterations[w] as f64 / (steps * repeats) as f64;
        println!(
            "{name:9}: {:.3} ms/step (median; {lo:.3}–{hi:.3}), {its:.2} iterations/step",
            median(ms[w].clone())
        );
    }
    println!("ratio {:.2}", mg / mp);
}
