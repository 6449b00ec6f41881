//! The near field on Fig 5's particles after the peakons have formed: pairs per particle, and
//! the time to prepare the positions and to apply the correction once (medians of 7,
//! alternating) with the line sums and with the pair table, and how far the two differ.
//!
//! `cargo run --release -p epdiff --example nearfield_pairs -- [PER_ALPHA [CUTOFF SWITCH]]`
//! (default 8 per α, and the default radii in cells)
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::{h1_lagrangian, H1Kernel1d};
use vpm::nearfield::{NearField, NearFieldParams, Summation};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverKind, SolverParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let per_alpha = args.first().map_or(8, |&a| a as usize);
    let mut params = NearFieldParams::default();
    if let [_, cutoff, switch] = args[..] {
        (params.cutoff, params.switch_from) = (cutoff, switch);
    }
    let (length, cells) = (50.0, 50 * per_alpha);
    let grid = Grid::new([cells], [length]).unwrap();
    let near = |summation| {
        let mut lag = h1_lagrangian(&grid, 1.0).unwrap();
        let kernel = Box::new(H1Kernel1d::new(1.0, length).unwrap());
        NearField::new::<BSpline3, _>(&mut lag, kernel, NearFieldParams { summation, ..params }).unwrap()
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
    let n = state.q().len();
    let mut nfs = [near(Summation::Line), near(Summation::Pairs)];
    nfs[0].prepare(state.q());
    let pairs = nfs[0].pairs() as f64;
    // Both ways, alternating (a shared host drifts), medians of 7: a new position each time,
    // so that nothing is reused.
    let (mut build, mut apply) = ([vec![], vec![]], [vec![], vec![]]);
    let mut out = [(vec![0.0; n], vec![0.0; n]), (vec![0.0; n], vec![0.0; n])];
    let mut q = state.q().to_vec();
    for k in 0..7 {
        q[0] += 1e-12 * (k + 1) as f64;
        for (w, nf) in nfs.iter_mut().enumerate() {
            let t = std::time::Instant::now();
            nf.prepare(&q);
            build[w].push(t.elapsed().as_secs_f64());
            let (v, a) = &mut out[w];
            v.iter_mut().chain(a.iter_mut()).for_each(|x| *x = 0.0);
            let t = std::time::Instant::now();
            nf.add(state.p(), Some(v), Some(a));
            apply[w].push(t.elapsed().as_secs_f64());
        }
    }
    let diff = |x: &[f64], y: &[f64]| {
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter().zip(y).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
    };
    println!(
        "threads {}; {per_alpha} per α, {n} particles: {:.1} pairs per particle; line sums against the pair \
         table: velocity {:.1e}, gradient {:.1e} relative",
        rayon::current_num_threads(),
        pairs / n as f64,
        diff(&out[0].0, &out[1].0),
        diff(&out[0].1, &out[1].1)
    );
    for (w, name) in ["line sums", "pair table"].iter().enumerate() {
        let (b, ap) = (median(build[w].clone()), median(apply[w].clone()));
        println!(
            "{name:10}: prepare {:.3} ms ({:.1} ns/pair, {:.0} ns/particle), apply {:.3} ms ({:.2} ns/pair, \
             {:.0} ns/particle)",
            b * 1e3,
            b * 1e9 / pairs,
            b * 1e9 / n as f64,
            ap * 1e3,
            ap * 1e9 / pairs,
            ap * 1e9 / n as f64
        );
    }
}
