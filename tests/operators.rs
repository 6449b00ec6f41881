//! Unit checks of the building blocks: bases, FFT solve, adjointness, derivatives.
#![allow(clippy::needless_range_loop)]
use crate::common;

use common::*;
use vpm::basis::LANES;
use vpm::distribution::VpmDistribution;
use vpm::prelude::*;

fn check_basis<K: Basis1d>() {
    for i in 0..200 {
        let x = -3.7 + i as f64 * 0.0731;
        let w = K::weights(x);
        let s: f64 = w.w[..K::WIDTH].iter().sum();
        let ds: f64 = w.dw[..K::WIDTH].iter().sum();
        let d2s: f64 = w.d2w[..K::WIDTH].iter().sum();
        assert!((s - 1.0).abs() < 1e-14, "{}: partition of unity {s}", K::NAME);
        assert!(ds.abs() < 1e-13 && d2s.abs() < 1e-12, "{}: derivative sums {ds} {d2s}", K::NAME);
        // Reproduces linears: Σ w_r (base + r) = x.
        let m: f64 = (0..K::WIDTH).map(|r| w.w[r] * (w.base + r as i64) as f64).sum();
        assert!((m - x).abs() < 1e-12, "{}: first moment {m} vs {x}", K::NAME);
        // Derivatives against central differences.
        let e = 1e-6;
        let (wp, wm) = (K::weights(x + e), K::weights(x - e));
        if wp.base == w.base && wm.base == w.base {
            for r in 0..K::WIDTH {
                let fd = (wp.w[r] - wm.w[r]) / (2.0 * e);
                assert!((fd - w.dw[r]).abs() < 1e-7, "{} dw", K::NAME);
                if K::DEGREE >= 3 {
                    let fd2 = (wp.dw[r] - wm.dw[r]) / (2.0 * e);
                    assert!((fd2 - w.d2w[r]).abs() < 1e-6, "{} d2w", K::NAME);
                }
            }
        }
    }
}

#[test]
fn bsplines_are_partitions_of_unity_with_correct_derivatives() {
    check_basis::<BSpline1>();
    check_basis::<BSpline2>();
    check_basis::<BSpline3>();
    check_basis::<BSpline4>();
}

#[test]
fn cubic_weights_match_closed_form() {
    let s: f64 = 0.3;
    let w = BSpline3::weights(5.0 + s);
    let exact = [
        (1.0 - s).powi(3) / 6.0,
        (4.0 - 6.0 * s * s + 3.0 * s.powi(3)) / 6.0,
        (1.0 + 3.0 * s + 3.0 * s * s - 3.0 * s.powi(3)) / 6.0,
        s.powi(3) / 6.0,
    ];
    assert_eq!(w.base, 4);
    for r in 0..4 {
        assert!((w.w[r] - exact[r]).abs() < 1e-15);
    }
}

#[test]
fn fft_solve_inverts_stencil_apply() {
    let grid = Grid::new([12, 10], [1.0, 0.7]).unwrap();
    let mut lag = h1(&grid, 0.13);
    let mut rng = Rng(3);
    let b = GridField::<2>::from_vec(grid.nodes(), (0..2 * grid.nodes()).map(|_| rng.next() - 0.5).collect());
    let mut u = GridField::zeros(grid.nodes());
    lag.solve_h(&b, &mut u);
    let mut hu = GridField::zeros(grid.nodes());
    lag.apply_h(&u, &mut hu);
    assert!(max_abs_diff(hu.as_slice(), b.as_slice()) < 1e-13 * b.max_abs().max(1.0));
    let grid1 = Grid::new([17], [2.0]).unwrap();
    let mut lag1 = h1(&grid1, 0.3);
    let b1 = GridField::<1>::from_vec(17, (0..17).map(|_| rng.next()).collect());
    let mut u1 = GridField::zeros(17);
    lag1.solve_h(&b1, &mut u1);
    let mut hu1 = GridField::zeros(17);
    lag1.apply_h(&u1, &mut hu1);
    assert!(max_abs_diff(hu1.as_slice(), b1.as_slice()) < 1e-13);
}

/// ⟨[c]^G, u⟩ = ⟨c, [u]^P⟩ and the position derivatives against finite differences.
fn adjoint_and_derivatives<const D: usize, K: Basis1d>(cells: [usize; D]) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let state = random_state(&grid, 37, 1.0, 11);
    let mut dist = BSplineDistribution::<D, K>::new(grid.clone());
    dist.locate(state.q());
    let mut rng = Rng(5);
    let u = GridField::<D>::from_vec(grid.nodes(), (0..D * grid.nodes()).map(|_| rng.next() - 0.5).collect());
    let mut b = GridField::zeros(grid.nodes());
    dist.spread(state.p(), &mut b);
    let mut v = vec![0.0; state.q().len()];
    let mut a = vec![0.0; state.len() * D * D];
    dist.gather(&u, Some(&mut v), Some(&mut a));
    let lhs = b.dot(&u);
    let rhs: f64 = state.p().iter().zip(&v).map(|(x, y)| x * y).sum();
    assert!((lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0), "adjointness {lhs} {rhs}");
    // Total spread equals total momentum (partition of unity).
    let tot = b.sum();
    let pm = state.total_momentum();
    for c in 0..D {
        assert!((tot[c] - pm[c]).abs() < 1e-12);
    }
    // Position derivatives by central differences.
    let dq: Vec<f64> = (0..state.q().len()).map(|_| rng.next() - 0.5).collect();
    let e = 1e-6;
    let qp: Vec<f64> = state.q().iter().zip(&dq).map(|(q, d)| q + e * d).collect();
    let qm: Vec<f64> = state.q().iter().zip(&dq).map(|(q, d)| q - e * d).collect();
    let mut bp = GridField::zeros(grid.nodes());
    let mut bm = GridField::zeros(grid.nodes());
    let mut ap = vec![0.0; a.len()];
    let mut am = vec![0.0; a.len()];
    let mut vp = vec![0.0; v.len()];
    let mut vm = vec![0.0; v.len()];
    dist.locate(&qp);
    dist.spread(state.p(), &mut bp);
    dist.gather(&u, Some(&mut vp), Some(&mut ap));
    dist.locate(&qm);
    dist.spread(state.p(), &mut bm);
    dist.gather(&u, Some(&mut vm), Some(&mut am));
    dist.locate(state.q());
    let mut db = GridField::zeros(grid.nodes());
    dist.spread_position_derivative(state.p(), &dq, &mut db);
    let fd: Vec<f64> = bp.as_slice().iter().zip(bm.as_slice()).map(|(x, y)| (x - y) / (2.0 * e)).collect();
    let scale = db.max_abs().max(1.0);
    assert!(max_abs_diff(&fd, db.as_slice()) < 1e-5 * scale, "spread derivative {}", K::NAME);
    // dv = A dq
    for beta in 0..state.len() {
        for i in 0..D {
            let mut adq = 0.0;
            for j in 0..D {
                adq += a[beta * D * D + i * D + j] * dq[beta * D + j];
            }
            let fdv = (vp[beta * D + i] - vm[beta * D + i]) / (2.0 * e);
            assert!((fdv - adq).abs() < 1e-5, "velocity derivative");
        }
    }
    if K::DEGREE >= 3 {
        let mut da = vec![0.0; a.len()];
        dist.gradient_position_derivative(&u, &dq, &mut da);
        let fda: Vec<f64> = ap.iter().zip(&am).map(|(x, y)| (x - y) / (2.0 * e)).collect();
        let scale = da.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        assert!(max_abs_diff(&fda, &da) < 1e-4 * scale, "gradient derivative {}", K::NAME);
    }
}

#[test]
fn spread_is_adjoint_of_gather_and_derivatives_match_fd() {
    adjoint_and_derivatives::<1, BSpline1>([9]);
    adjoint_and_derivatives::<1, BSpline3>([9]);
    adjoint_and_derivatives::<1, BSpline4>([11]);
    adjoint_and_derivatives::<2, BSpline2>([7, 8]);
    adjoint_and_derivatives::<2, BSpline3>([8, 6]);
    adjoint_and_derivatives::<3, BSpline3>([5, 4, 6]);
}

#[test]
fn many_particles_use_several_scatter_chunks_consistently() {
    // 40k particles → 2 chunks; the chunked spread must equal a one-particle-at-a-time sum.
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let state = random_state(&grid, 40_000, 1.0, 2);
    let mut dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    dist.locate(state.q());
    let mut b = GridField::zeros(grid.nodes());
    dist.spread(state.p(), &mut b);
    let mut reference = GridField::<2>::zeros(grid.nodes());
    let mut one = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let mut tmp = GridField::zeros(grid.nodes());
    for chunk in 0..40 {
        let r = chunk * 1000 * 2..(chunk + 1) * 1000 * 2;
        one.locate(&state.q()[r.clone()]);
        one.spread(&state.p()[r], &mut tmp);
        for (x, y) in reference.as_mut_slice().iter_mut().zip(tmp.as_slice()) {
            *x += y;
        }
    }
    assert!(max_abs_diff(b.as_slice(), reference.as_slice()) < 1e-10);
}

fn fast_path_matches<K: Basis1d>() {
    for i in 0..300 {
        let x = -4.1 + i as f64 * 0.0377;
        let w = K::weights(x);
        let (base, wf, dwf) = K::weights_and_derivative(x);
        assert_eq!(base, w.base);
        for r in 0..K::WIDTH {
            assert!((wf[r] - w.w[r]).abs() < 1e-15 && (dwf[r] - w.dw[r]).abs() < 1e-14, "{}", K::NAME);
        }
    }
    // The SIMD lanes give the one-position form's bits, lane by lane, at ordinary, large,
    // negative and signed-zero positions.
    let odd = [0.0, -0.0, 1e15, -1e15, 7.0 - 1e-16, -1.0, 1e-300, 3.5];
    let xs: Vec<f64> = (0..300).map(|i| -4.1 + i as f64 * 0.0377).chain(odd).collect();
    for quad in xs.chunks(LANES) {
        let mut x = [0.5; LANES];
        x[..quad.len()].copy_from_slice(quad);
        let (bases, w, dw) = K::weights_and_derivative_lanes(x);
        for (l, &xl) in x.iter().enumerate() {
            let (base, wf, dwf) = K::weights_and_derivative(xl);
            assert_eq!(bases[l], base as f64, "{} base at {xl}", K::NAME);
            for r in 0..K::WIDTH {
                assert_eq!(w[r][l].to_bits(), wf[r].to_bits(), "{} w[{r}] at {xl}", K::NAME);
                assert_eq!(dw[r][l].to_bits(), dwf[r].to_bits(), "{} dw[{r}] at {xl}", K::NAME);
            }
        }
    }
}

#[test]
fn fast_weight_path_matches_de_boor() {
    fast_path_matches::<BSpline1>();
    fast_path_matches::<BSpline2>();
    fast_path_matches::<BSpline3>();
    fast_path_matches::<BSpline4>();
}

/// A distribution that forwards every required method and keeps the trait's default
/// `advect_points` (copy, interpolate, move).
struct Plain<X>(X);

impl<const D: usize, X: VpmDistribution<D>> VpmDistribution<D> for Plain<X> {
    fn grid(&self) -> &Grid<D> {
        self.0.grid()
    }
    fn particles(&self) -> usize {
        self.0.particles()
    }
    fn locate(&mut self, q: &[f64]) {
        self.0.locate(q)
    }
    fn spread(&mut self, c: &[f64], b: &mut GridField<D>) {
        self.0.spread(c, b)
    }
    fn spread_position_derivative(&mut self, c: &[f64], dq: &[f64], b: &mut GridField<D>) {
        self.0.spread_position_derivative(c, dq, b)
    }
    fn gather(&mut self, u: &GridField<D>, v: Option<&mut [f64]>, a: Option<&mut [f64]>) {
        self.0.gather(u, v, a)
    }
    fn interpolate(&mut self, u: &GridField<D>, q: &[f64], v: &mut [f64], a: Option<&mut [f64]>) {
        self.0.interpolate(u, q, v, a)
    }
    fn gradient_position_derivative(&mut self, u: &GridField<D>, dq: &[f64], da: &mut [f64]) {
        self.0.gradient_position_derivative(u, dq, da)
    }
    fn gradient_map_spread<F>(
        &mut self,
        u: &GridField<D>,
        f: F,
        c: &mut [f64],
        extra: &mut [f64],
        extra_stride: usize,
        b: &mut GridField<D>,
    ) where
        F: Fn(usize, &[f64], &[f64], &mut [f64], &mut [f64]) + Sync,
    {
        self.0.gradient_map_spread(u, f, c, extra, extra_stride, b)
    }
}

/// The one-pass `advect_points` of the B-spline distribution gives the default's bits, moves
/// only the listed points, and leaves the located particles alone.
fn advect_points_matches<const D: usize, K: Basis1d>(cells: [usize; D]) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let n = 9000; // more than one parallel task of 4096
    let st = random_state::<D>(&grid, n, 1.0, 7);
    let mut rng = Rng(11);
    let nodes = grid.nodes();
    let u = GridField::<D>::from_vec(nodes, (0..D * nodes).map(|_| rng.next() - 0.5).collect());
    let idx: Vec<u32> = (0..n as u32).filter(|b| b % 3 != 1 && b % 7 != 0).collect();
    let mut fast = BSplineDistribution::<D, K>::new(grid.clone());
    let mut plain = Plain(BSplineDistribution::<D, K>::new(grid.clone()));
    let located: Vec<f64> = st.q().iter().map(|x| (x + 0.123) % 1.0).collect();
    fast.locate(&located);
    plain.locate(&located);
    let mut before = vec![0.0; n * D];
    fast.gather(&u, Some(&mut before), None);
    let (mut a, mut b) = (vec![-7.0; n * D], vec![-7.0; n * D]);
    fast.advect_points(&u, 1e-2, &idx, st.q(), &mut a);
    plain.advect_points(&u, 1e-2, &idx, st.q(), &mut b);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{D}D {}: not bit for bit", K::NAME);
    let moved = (0..n).filter(|beta| a[beta * D] != -7.0).count();
    assert_eq!(moved, idx.len(), "{D}D {}: only the listed points move", K::NAME);
    assert!(idx.iter().map(|&b| b as usize).any(|beta| (a[beta * D] - st.q()[beta * D]).abs() > 1e-6));
    let mut after = vec![0.0; n * D];
    fast.gather(&u, Some(&mut after), None);
    assert_eq!(before, after, "{D}D {}: the located particles changed", K::NAME);
}

#[test]
fn one_pass_advect_points_matches_the_default() {
    advect_points_matches::<1, BSpline2>([40]);
    advect_points_matches::<2, BSpline3>([24, 16]);
    advect_points_matches::<2, BSpline1>([16, 16]);
    advect_points_matches::<3, BSpline3>([8, 8, 8]);
}
