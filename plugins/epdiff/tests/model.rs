//! The H¹ Lagrangian: FFT and sparse-Cholesky paths agree; bad input is a typed error.
use epdiff::{h1_lagrangian, ModelError, SparseH1};
use vpm::prelude::*;

fn random_field<const D: usize>(nodes: usize, seed: u64) -> GridField<D> {
    let mut rng = epdiff::init::SplitMix64::new(seed);
    GridField::from_vec(nodes, (0..D * nodes).map(|_| rng.next_f64() - 0.5).collect())
}

fn agree<const D: usize>(cells: [usize; D], length: [f64; D], alpha: f64) -> (f64, f64) {
    let grid = Grid::new(cells, length).unwrap();
    let mut fft = h1_lagrangian(&grid, alpha).unwrap();
    let mut sp = SparseH1::new(&grid, alpha).unwrap();
    let n = grid.nodes();
    let b = random_field::<D>(n, 3);
    let (mut u1, mut u2) = (GridField::zeros(n), GridField::zeros(n));
    fft.solve_h(&b, &mut u1);
    sp.solve_h(&b, &mut u2);
    let scale = u1.max_abs();
    let solve_err =
        u1.as_slice().iter().zip(u2.as_slice()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
    let (mut h1, mut h2) = (GridField::zeros(n), GridField::zeros(n));
    fft.apply_h(&u1, &mut h1);
    sp.apply_h(&u1, &mut h2);
    let apply_err =
        h1.as_slice().iter().zip(h2.as_slice()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / h1.max_abs();
    (solve_err, apply_err)
}

#[test]
fn fft_and_sparse_cholesky_agree_1d() {
    let (s, a) = agree([64], [10.0], 0.7);
    assert!(s < 1e-12 && a < 1e-12, "1D: solve {s:e}, apply {a:e}");
}

#[test]
fn fft_and_sparse_cholesky_agree_2d() {
    // Unequal axes and spacings exercise the tensor-product assembly.
    let (s, a) = agree([24, 16], [1.0, 0.8], 0.2);
    assert!(s < 1e-12 && a < 1e-12, "2D: solve {s:e}, apply {a:e}");
}

#[test]
fn sparse_path_drives_the_integrator_like_the_fft_path() {
    let grid = Grid::new([20, 20], [1.0, 1.0]).unwrap();
    let q = epdiff::init::jittered_lattice(&grid, 1, 0.5, 9).unwrap();
    let prof =
        epdiff::init::MomentumProfile::Gaussian { center: [0.5, 0.5], width: 0.1, amplitude: [1.0, 0.3] };
    let p = epdiff::init::momenta_from_profile(&grid, &q, &prof, grid.cell_volume()).unwrap();
    let s0 = ParticleState::<2>::new(q, p);
    let scheme = Scheme::by_name("stormer-verlet").unwrap();
    let mut a = Integrator::new(
        h1_lagrangian(&grid, 0.2).unwrap(),
        BSplineDistribution::<2, BSpline3>::new(grid.clone()),
        scheme.clone(),
        SolverParams::default(),
    )
    .expect("valid integrator");
    let mut b = Integrator::new(
        SparseH1::new(&grid, 0.2).unwrap(),
        BSplineDistribution::<2, BSpline3>::new(grid.clone()),
        scheme,
        SolverParams::default(),
    )
    .expect("valid integrator");
    let (mut sa, mut sb) = (s0.clone(), s0);
    for _ in 0..20 {
        a.step(&mut sa, 5e-3).unwrap();
        b.step(&mut sb, 5e-3).unwrap();
    }
    let d = sa.q().iter().zip(sb.q()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(d < 1e-12, "trajectories differ by {d:e}");
}

#[test]
fn bad_parameters_are_typed_errors() {
    let grid = Grid::new([16], [1.0]).unwrap();
    for alpha in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(h1_lagrangian(&grid, alpha), Err(ModelError::BadAlpha { .. })));
        assert!(matches!(SparseH1::new(&grid, alpha), Err(ModelError::BadAlpha { .. })));
    }
    let tiny = Grid::new([2, 8], [1.0, 1.0]).unwrap();
    assert!(matches!(h1_lagrangian(&tiny, 0.1), Err(ModelError::GridTooSmall { axis: 0, cells: 2 })));
    assert!(!format!("{}", ModelError::BadAlpha { alpha: -1.0 }).is_empty());
}
