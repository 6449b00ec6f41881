//! Fig 5 with and without the exact near field: the first peakon's speed error against the
//! resolution (sech² datum, α = 1, L = 50, two particles per cell, symplectic Euler A,
//! Δt = h/5, fixed point; speed of the tallest peak of u fitted over t ∈ [30, 50]).
//!
//! `cargo run --release -p epdiff --example nearfield_fig5 -- [cutoff switch] [per_alpha...]`
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::peakons::{find_peaks, fit_line, PeakTrack, Refine};
use epdiff::scenes::{run_1d, Line1d};
use vpm::nearfield::NearFieldParams;
use vpm::{ParticleState, Scheme, SolverKind, SolverParams};

fn speed(per_alpha: usize, near: Option<NearFieldParams>) -> (f64, f64, f64) {
    let (length, alpha) = (50.0, 1.0);
    let cells = (length / alpha * per_alpha as f64).round() as usize;
    let h = length / cells as f64;
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = 1e-12;
    solver.max_iter = 200;
    let cfg = Line1d {
        alpha,
        length,
        cells,
        dt: 0.2 * h,
        t_end: 50.0,
        sample_dt: 0.1,
        scheme: Scheme::by_name("symplectic-euler-a").unwrap(),
        solver,
        near,
    };
    let grid = vpm::Grid::new([cells], [length]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Sech2 { center: [10.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    let mut state = ParticleState::<1>::new(q, p).with_deformation();
    let pj0 = state.p_dot_j().unwrap();
    let mut track = PeakTrack::new();
    let t0 = std::time::Instant::now();
    let rep = run_1d(&cfg, &mut state, |t, u, _| {
        if let Some(pk) = find_peaks(u, h, 0.0, Refine::Exponential { alpha }).first() {
            track.push(t, pk.position, pk.height, length);
        }
    })
    .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let pj = state.p_dot_j().unwrap();
    let dpj = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let c = fit_line(&track.t, &track.x, (30.0, 50.0)).unwrap().slope;
    let pairs = near.map(|params| {
        let grid = vpm::Grid::new([cells], [length]).unwrap();
        let mut lag = epdiff::h1_lagrangian(&grid, alpha).unwrap();
        let kernel = Box::new(epdiff::H1Kernel1d::new(alpha, length).unwrap());
        let mut nf = vpm::nearfield::NearField::new::<vpm::BSpline3, _>(&mut lag, kernel, params).unwrap();
        nf.prepare(state.q());
        nf.pairs() as f64 / (state.q().len() as f64)
    });
    println!(
        "per_alpha {per_alpha:3} near {:5}: speed {c:.8} error {:+.3e}  energy drift {:.2e}  max|ΔP·J| {dpj:.1e}  \
         {:.2} ms/step ({} steps, {} iterations) pairs/particle at the end {:?}",
        near.is_some(),
        c - 2.0 / 3.0,
        rep.energy_drift,
        secs * 1e3 / rep.steps as f64,
        rep.steps,
        rep.iterations,
        pairs
    );
    (c, rep.energy_drift, dpj)
}

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (params, res) = if args.len() >= 2 {
        (
            NearFieldParams { cutoff: args[0], switch_from: args[1] },
            args[2..].iter().map(|&x| x as usize).collect(),
        )
    } else {
        (NearFieldParams::default(), vec![4, 8, 16])
    };
    let res: Vec<usize> = if res.is_empty() { vec![4, 8, 16] } else { res };
    println!("threads {}", rayon::current_num_threads());
    for &r in &res {
        speed(r, None);
        speed(r, Some(params));
    }
}
