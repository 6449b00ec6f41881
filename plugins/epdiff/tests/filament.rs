//! 2D (paper Fig 8, reduced): filaments form from a top hat; P·J per particle and Kelvin
//! circulation conserved to round-off; energy error bounded. And the discrete
//! Euler–Poincaré residual of Theorem 4.1 (iv).
use epdiff::diagnostics::*;
use epdiff::init::*;
use epdiff::scenes::{filament_2d, FilamentScene};
use vpm::prelude::*;

#[test]
fn reduced_fig8_filaments_form_and_invariants_hold() {
    let mut scene = FilamentScene::fig8();
    scene.cells = 32;
    scene.steps = 800;
    scene.every = 100;
    let (rep, state) = filament_2d(&scene).unwrap();
    println!("{rep:#?}");
    assert_eq!(rep.particles, 32 * 32 * 4);
    let pj = rep.pj_error.iter().cloned().fold(0.0, f64::max);
    let circ = rep.circulation_error.iter().cloned().fold(0.0, f64::max);
    let en = rep.energy_error.iter().cloned().fold(0.0, f64::max);
    assert!(pj <= 1e-12, "P·J drift {pj:e}");
    assert!(circ <= 1e-12, "circulation drift {circ:e}");
    assert!(en < 2e-2, "energy error {en:e}");
    // The loop straddles the top edge of the patch: I0 ≈ 0.2 · V (P = m V, D̃ = 1).
    let v = (1.0f64 / 32.0).powi(2) / 4.0;
    assert!(rep.circulation0 > 0.1 * v, "I0 = {}", rep.circulation0);
    // Filament formation: momentum concentrates (peak grid momentum density grows) and the
    // velocity gradient sharpens.
    let (m0, m1) = (rep.max_m[0], *rep.max_m.last().unwrap());
    let (g0, g1) = (rep.max_grad_u[0], *rep.max_grad_u.last().unwrap());
    assert!(m1 > 1.5 * m0, "max|m| {m0} -> {m1}");
    assert!(g1 > 1.1 * g0, "max|∇u| {g0} -> {g1}");
    assert!(state.q().iter().all(|x| x.is_finite()));
}

#[test]
fn loops_of_appended_particles() {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let q = lattice(&grid, 1).unwrap();
    let n = q.len() / 2;
    let mut s = ParticleState::<2>::new(q, vec![0.0; 2 * n]).with_deformation();
    let pts = circle_points([0.5, 0.5], 0.2, 64).unwrap();
    let mom: Vec<[f64; 2]> = pts.iter().map(|x| [x[1] - 0.5, -(x[0] - 0.5)]).collect();
    let lp = append_particles(&mut s, &pts, &mom).unwrap();
    assert_eq!((lp.len(), s.len()), (64, n + 64));
    // ∮ (y, -x)·dx over a circle of radius r is -2πr²; with P = m and Δx⁰ the centred
    // differences this is the discrete sum.
    let c = lp.circulation(&s).unwrap();
    assert!((c + 2.0 * std::f64::consts::PI * 0.04).abs() < 2e-3, "{c}");
    let no_j = ParticleState::<2>::new(s.q().to_vec(), s.p().to_vec());
    assert_eq!(lp.circulation(&no_j), Err(DiagnosticsError::NoDeformation));
    assert!(circle_points::<1>([0.0], 1.0, 8).is_err());
    assert!(MaterialLoop::new(&s, vec![0, 1]).is_err());
}

#[test]
fn discrete_euler_poincare_residual_shrinks_at_second_order() {
    // Theorem 4.1 (iv): ḃ + M ad*_u m = 0 with b = Σ P ψ(Q). Centred difference of b over
    // one Störmer–Verlet step forward and one backward: residual O(Δt²).
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let q = jittered_lattice(&grid, 2, 0.5, 3).unwrap();
    let prof = MomentumProfile::Gaussian { center: [0.5, 0.5], width: 0.12, amplitude: [1.0, 0.5] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    let s0 = ParticleState::<2>::new(q, p);
    let mut integ = Integrator::new(
        epdiff::h1_lagrangian(&grid, 0.2).unwrap(),
        BSplineDistribution::<2, BSpline3>::new(grid.clone()),
        Scheme::by_name("stormer-verlet").unwrap(),
        SolverParams { tol: 1e-15, max_iter: 200, ..SolverParams::with_kind(SolverKind::Newton) },
    )
    .expect("valid integrator");
    let cov = coadjoint_covector(&mut integ, &s0).unwrap();
    let scale = cov.max_abs();
    assert!(scale > 0.0);
    let mut res = Vec::new();
    for dt in [8e-3, 4e-3, 2e-3, 1e-3] {
        let (mut sp, mut sm) = (s0.clone(), s0.clone());
        integ.step(&mut sp, dt).unwrap();
        integ.step(&mut sm, -dt).unwrap();
        let (bp, _) = grid_momentum(&mut integ, &sp).unwrap();
        let (bm, _) = grid_momentum(&mut integ, &sm).unwrap();
        let r = bp
            .as_slice()
            .iter()
            .zip(bm.as_slice())
            .zip(cov.as_slice())
            .fold(0.0f64, |m, ((a, b), c)| m.max(((a - b) / (2.0 * dt) + c).abs()));
        res.push(r / scale);
    }
    let o: Vec<f64> = (1..res.len()).map(|i| (res[i - 1] / res[i]).log2()).collect();
    println!("EP residual {res:?}, orders {o:.3?}");
    assert!(o.iter().all(|&x| x > 1.8), "orders {o:?}");
    assert!(res[3] < 1e-3);
}
