//! The momentum rule $P_\beta = m(Q_\beta)V_\beta$: how well $b = \sum P\psi(Q)$ matches the
//! FE load $M m_\text{grid}$ and the continuum spread $\int m\psi_k$, and how that converges.
use epdiff::init::*;
use vpm::linalg::circulant::CirculantOperator;
use vpm::prelude::*;

fn spread<const D: usize>(grid: &Grid<D>, q: &[f64], p: &[f64]) -> GridField<D> {
    let mut d = BSplineDistribution::<D, BSpline3>::new(grid.clone());
    d.locate(q);
    let mut b = GridField::zeros(grid.nodes());
    d.spread(p, &mut b);
    b
}

/// $\int m\,\psi_k$ by 4-point Gauss–Legendre on 8 sub-intervals per cell per axis
/// (exact for the piecewise-cubic ψ up to the smoothness of m).
fn continuum_spread<const D: usize>(grid: &Grid<D>, prof: &MomentumProfile<D>) -> GridField<D> {
    let gx = [-0.861136311594053, -0.339981043584856, 0.339981043584856, 0.861136311594053];
    let gw = [0.347854845137454, 0.652145154862546, 0.652145154862546, 0.347854845137454];
    let sub = 8;
    let h = grid.spacing();
    let per_axis: [usize; D] = std::array::from_fn(|a| grid.cells()[a] * sub * 4);
    let total: usize = per_axis.iter().product();
    let (mut q, mut p) = (Vec::with_capacity(total * D), Vec::with_capacity(total * D));
    for idx in 0..total {
        let mut rest = idx;
        let mut x = [0.0; D];
        let mut w = 1.0;
        for a in 0..D {
            let s = rest % per_axis[a];
            rest /= per_axis[a];
            let (interval, g) = (s / 4, s % 4);
            let hs = h[a] / sub as f64;
            x[a] = (interval as f64 + 0.5 + 0.5 * gx[g]) * hs;
            w *= 0.5 * gw[g] * hs;
        }
        q.extend_from_slice(&x);
        p.extend(prof.eval(grid, x).iter().map(|m| m * w));
    }
    spread(grid, &q, &p)
}

fn fe_load<const D: usize>(grid: &Grid<D>, prof: &MomentumProfile<D>) -> GridField<D> {
    let n = grid.nodes();
    let mut m = GridField::<D>::zeros(n);
    for k in 0..n {
        let v = prof.eval(grid, grid.node_position(k));
        for (c, &vc) in v.iter().enumerate() {
            m.component_mut(c)[k] = vc;
        }
    }
    let op = CirculantOperator::new(grid.clone(), vpm::linalg::fe::mass(grid, 1.0)).unwrap();
    let mut out = GridField::zeros(n);
    op.apply(&m, &mut out);
    out
}

fn rel_err<const D: usize>(a: &GridField<D>, b: &GridField<D>) -> f64 {
    a.as_slice().iter().zip(b.as_slice()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / b.max_abs()
}

fn lattice_b<const D: usize>(grid: &Grid<D>, prof: &MomentumProfile<D>, k: usize) -> GridField<D> {
    let q = lattice(grid, k).unwrap();
    let p = momenta_from_profile(grid, &q, prof, particle_volume(grid, k)).unwrap();
    spread(grid, &q, &p)
}

fn study<const D: usize>(prof: MomentumProfile<D>, cells: [usize; 3]) {
    // (a) fixed h, k = 1, 2, 4, 8: error against the continuum spread falls like (h/k)^2;
    //     error against the FE load saturates at its O(h^2) floor.
    let grid = Grid::new([cells[1]; D], [1.0; D]).unwrap();
    let exact = continuum_spread(&grid, &prof);
    let load = fe_load(&grid, &prof);
    let mut prev = None;
    for k in [1usize, 2, 4, 8] {
        let b = lattice_b(&grid, &prof, k);
        let (ec, ef) = (rel_err(&b, &exact), rel_err(&b, &load));
        let order = prev.map(|p: f64| (p / ec).log2());
        println!(
            "D={D} n={} k={k}: |b - ∫mψ|/|b| = {ec:.3e} (order {order:?}), |b - M m|/|b| = {ef:.3e}",
            cells[1]
        );
        if let Some(o) = order {
            assert!(o > 1.8, "quadrature order in k {o}");
        }
        prev = Some(ec);
    }
    // (b) k = 2 (the paper's 2 particles per cell per axis... and per grid point in 1D), h
    //     halving: error against the FE load converges at order 2.
    let mut prev = None;
    for n in cells {
        let grid = Grid::new([n; D], [1.0; D]).unwrap();
        let ef = rel_err(&lattice_b(&grid, &prof, 2), &fe_load(&grid, &prof));
        let order = prev.map(|p: f64| (p / ef).log2());
        println!("D={D} n={n} k=2: |b - M m|/|M m| = {ef:.3e} (order {order:?})");
        if let Some(o) = order {
            assert!(o > 1.8, "FE-load order in h {o}");
        }
        prev = Some(ef);
    }
    let finest = Grid::new([cells[2]; D], [1.0; D]).unwrap();
    let ef = rel_err(&lattice_b(&finest, &prof, 2), &fe_load(&finest, &prof));
    assert!(ef < 2e-3, "finest FE-load error {ef:e}");
}

#[test]
fn grid_momentum_matches_target_1d() {
    study(MomentumProfile::Gaussian { center: [0.5], width: 0.08, amplitude: [1.0] }, [32, 64, 128]);
}

#[test]
fn grid_momentum_matches_target_2d() {
    study(MomentumProfile::Gaussian { center: [0.5, 0.4], width: 0.1, amplitude: [1.0, -0.5] }, [16, 32, 64]);
}

#[test]
fn velocity_profile_gives_m_equals_u_minus_alpha2_uxx() {
    // u = sin(2πx): m = (1 + α²(2π)²) u.
    let alpha = 0.3;
    let q: Vec<f64> = (0..50).map(|i| i as f64 / 50.0).collect();
    let p = momenta_from_velocity::<1, _>(&q, alpha, 1.0, |x| [(2.0 * std::f64::consts::PI * x[0]).sin()])
        .unwrap();
    let f = 1.0 + (alpha * 2.0 * std::f64::consts::PI).powi(2);
    for (x, pb) in q.iter().zip(&p) {
        assert!((pb - f * (2.0 * std::f64::consts::PI * x).sin()).abs() < 1e-9);
    }
}

#[test]
fn lattices_peakons_and_errors() {
    let grid = Grid::new([4, 3], [1.0, 1.5]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    assert_eq!(q.len(), 4 * 3 * 4 * 2);
    assert_eq!(&q[..4], &[0.0625, 0.125, 0.1875, 0.125]);
    let j1 = jittered_lattice(&grid, 2, 0.5, 7).unwrap();
    assert_eq!(j1, jittered_lattice(&grid, 2, 0.5, 7).unwrap(), "seeded jitter is deterministic");
    assert!(j1.iter().zip(&q).all(|(a, b)| (a - b).abs() <= 0.0625 + 1e-15));
    assert_eq!(lattice(&grid, 0), Err(InitError::NoParticles));
    assert!(matches!(jittered_lattice(&grid, 1, 1.0, 0), Err(InitError::BadJitter { .. })));
    let g1 = Grid::new([10], [10.0]).unwrap();
    let mut s = vpm::ParticleState::<1>::new(lattice(&g1, 1).unwrap(), vec![0.0; 10]).with_deformation();
    let idx = place_peakons(&g1, &mut s, &[[3.4]], &[[2.0]], PeakonPlacement::Nearest).unwrap();
    assert_eq!(idx, vec![3]);
    assert_eq!(s.p()[3], 2.0);
    let idx = place_peakons(&g1, &mut s, &[[7.25]], &[[1.0]], PeakonPlacement::Dedicated).unwrap();
    assert_eq!((idx[0], s.len(), s.j().unwrap().len()), (10, 11, 11));
    assert!(from_arrays::<1>(vec![0.0, f64::NAN], vec![0.0, 0.0]).is_err());
    assert!(from_arrays::<2>(vec![0.0; 3], vec![0.0; 3]).is_err());
    let bad = MomentumProfile::TopHat { lo: [0.5], hi: [0.2], value: [1.0] };
    assert!(momenta_from_profile(&g1, &[0.1], &bad, 1.0).is_err());
}
