//! The grid form ([`NearForm::Grid`]): its kernel against the NumPy prototype's and a direct
//! evaluation of the formula, the line sums against the pair table, the energy's
//! derivatives, and the refusals.

use super::tests::Exponentials;
use super::{NearField, NearFieldError, NearFieldParams, NearForm, Summation};
use crate::basis::{BSpline3, Basis1d};
use crate::distribution::VpmDistribution;
use crate::grid::{Grid, GridField};
use crate::lagrangian::FluidLagrangian;
use crate::linalg::fe;
use crate::quadratic::CirculantLagrangian;
use crate::BSplineDistribution;
use approx::assert_relative_eq;

/// The periodic H¹ kernel $e^{-|d|/\alpha}/(2\alpha)$ with its image, as a sum of exponentials.
fn h1(alpha: f64, length: f64) -> Exponentials {
    let c = 1.0 / (2.0 * alpha * -(-length / alpha).exp_m1());
    Exponentials { terms: vec![(c, 1.0 / alpha), (c * (-length / alpha).exp(), -1.0 / alpha)] }
}

/// The Fig 5 metric $H = M + \alpha^2 K$ (P1) on `cells` cells of a box `length`.
fn lagrangian(cells: usize, length: f64, alpha: f64) -> CirculantLagrangian<1> {
    let grid = Grid::new([cells], [length]).unwrap();
    let mut t = fe::mass(&grid, 1.0);
    t.extend(fe::stiffness(&grid, alpha * alpha));
    CirculantLagrangian::new(grid, t).unwrap()
}

fn grid_form(cells: usize, length: f64, alpha: f64, radii: (f64, f64), summation: Summation) -> NearField<1> {
    let mut lag = lagrangian(cells, length, alpha);
    let params = NearFieldParams { cutoff: radii.0, switch_from: radii.1, summation, form: NearForm::Grid };
    NearField::new::<BSpline3, _>(&mut lag, Box::new(h1(alpha, length)), params).unwrap()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// $K_{\text{tot}}$ on Fig 5's grid at 8 nodes per α (cutoff α, switch from α/2) equals the
/// prototype's (`benches/peers/nearfield_proto.py`, form `new`, variant `pre`: the values
/// below are its `Model(8, 'new', 'pre', 1.0, 0.5).kernel(x, y)`) and a direct evaluation of
/// $\sum_{ij}\psi_i(x)\psi_j(y)\,g_{i-j}(1 - S_n) + S G$ with $g$ from the DFT of $1/\sigma$
/// and $S_n = S - \tfrac{h^2}{3}(S'' - 2S'/\alpha)$.
#[test]
fn the_grid_kernel_is_the_prototypes() {
    let (cells, length, alpha) = (400, 50.0, 1.0);
    let near = grid_form(cells, length, alpha, (8.0, 4.0), Summation::Line);
    let pairs =
        [(10.03, 10.41), (10.03, 10.93), (20.5, 20.5), (3.3, 2.61), (49.9, 0.2), (7.0, 7.7), (12.0, 13.5)];
    let prototype = [
        0.34202412075564764,
        0.19714897313437393,
        0.5,
        0.2540001761801582,
        0.37041592770587295,
        0.25114477523211093,
        0.11196589599624406,
    ];
    let h = length / cells as f64;
    let n = cells as f64;
    let sigma = |j: usize| {
        let c = (2.0 * std::f64::consts::PI * j as f64 / n).cos();
        h * (4.0 + 2.0 * c) / 6.0 + alpha * alpha * (2.0 - 2.0 * c) / h
    };
    let g: Vec<f64> = (0..cells)
        .map(|k| {
            (0..cells)
                .map(|j| (2.0 * std::f64::consts::PI * (j * k) as f64 / n).cos() / sigma(j))
                .sum::<f64>()
                / n
        })
        .collect();
    let switch = super::Switch { r1: 0.5, rc: 1.0 };
    let node_switch = |r: f64| {
        let (s, ds, d2s) = switch.eval(r);
        s - h * h / 3.0 * (d2s - 2.0 * ds / alpha)
    };
    let kernel = h1(alpha, length);
    for (&(x, y), &want) in pairs.iter().zip(&prototype) {
        let (wx, wy) = (BSpline3::weights(x / h), BSpline3::weights(y / h));
        let mut direct = 0.0;
        for r in 0..4 {
            for s in 0..4 {
                let k = (wx.base + r as i64 - wy.base - s as i64).rem_euclid(cells as i64) as usize;
                direct += wx.w[r] * wy.w[s] * g[k] * (1.0 - node_switch(k.min(cells - k) as f64 * h));
            }
        }
        let d = x - y - length * ((x - y) / length).round();
        direct += if d == 0.0 {
            super::ExactKernel::<1>::self_value(&kernel).unwrap()
        } else {
            switch.eval(d.abs()).0 * super::ExactKernel::<1>::value(&kernel, [d])
        };
        let got = near.total_kernel(x, y).unwrap();
        assert_relative_eq!(got, direct, max_relative = 1e-11);
        assert_relative_eq!(got, want, max_relative = 1e-11);
    }
    // Positive on the lattice at 8 per α (the prototype: +2.3e-3).
    let ratio = near.lattice_symbol_ratio().unwrap();
    assert!((ratio - 2.32e-3).abs() < 0.05e-3, "{ratio}");
}

/// At 4 nodes per α the total kernel is indefinite (the prototype: −3.7e-3 on the lattice):
/// refused, as are 2D and kernels singular at 0; the pair form is unchanged there.
#[test]
fn an_indefinite_grid_kernel_is_refused() {
    let mut lag = lagrangian(200, 50.0, 1.0);
    let params =
        NearFieldParams { cutoff: 4.0, switch_from: 2.0, form: NearForm::Grid, ..Default::default() };
    let err = NearField::new::<BSpline3, _>(&mut lag, Box::new(h1(1.0, 50.0)), params).unwrap_err();
    match err {
        NearFieldError::Indefinite { ratio } => assert!((ratio + 3.75e-3).abs() < 0.05e-3, "{ratio}"),
        e => panic!("{e}"),
    }
    assert!(err.to_string().contains("not positive"));
    let pair = NearFieldParams { form: NearForm::Pair, ..params };
    assert!(NearField::new::<BSpline3, _>(&mut lag, Box::new(h1(1.0, 50.0)), pair).is_ok());
    let grid = Grid::new([12, 12], [1.0, 1.0]).unwrap();
    let mut lag2 = CirculantLagrangian::new(grid.clone(), fe::mass(&grid, 1.0)).unwrap();
    let kernel = Box::new(super::tests::Gauss { s: 0.2 });
    let params =
        NearFieldParams { cutoff: 3.0, switch_from: 1.0, form: NearForm::Grid, ..Default::default() };
    let err = NearField::<2>::new::<BSpline3, _>(&mut lag2, kernel, params).unwrap_err();
    assert!(matches!(err, NearFieldError::GridFormUnsupported { .. }), "{err}");
}

/// Clustered positions with ties, periodic wrap and positions outside [0, L).
fn positions(cells: usize, length: f64) -> Vec<f64> {
    let h = length / cells as f64;
    let mut q: Vec<f64> =
        (0..80).map(|i| 0.41 * length + h * 1.7 * ((i * 7919 % 113) as f64 / 113.0)).collect();
    q.extend([
        0.2 * length,
        0.2 * length,
        0.2 * length + 1e-13,
        0.5 * h,
        length - 0.5 * h,
        length + 0.25 * h,
        -0.75 * h,
    ]);
    q.extend((0..60).map(|i| length * ((i * 104729 % 997) as f64 / 997.0)));
    q
}

/// In the grid form the line sums (switch-wide buckets) equal the pair table's exact
/// $S\,G$ sums to round-off, and so do their energies (with the grid part).
#[test]
fn grid_form_line_sums_equal_the_pair_table() {
    let (cells, length, alpha) = (128, 16.0, 1.0);
    // 8 per α; cutoff α, switch from α/2 (buckets of 4 cells) and cutoff 1.5α (buckets of 8).
    for radii in [(8.0, 4.0), (12.0, 4.0)] {
        let q = positions(cells, length);
        let n = q.len();
        let p: Vec<f64> = (0..n).map(|i| ((i * 6151 % 1000) as f64 / 1000.0 - 0.3) * 0.2).collect();
        let mut out = Vec::new();
        for summation in [Summation::Line, Summation::Pairs] {
            let mut near = grid_form(cells, length, alpha, radii, summation);
            near.prepare(&q);
            assert_eq!(near.uses_line_sums(), summation == Summation::Line);
            let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
            near.add(&p, Some(&mut v), Some(&mut a));
            out.push((v, a, near.energy(&p), near.pairs(), near.pair_energy(&q, &p)));
        }
        let ((v, a, e, pairs, pe), (tv, ta, te, tpairs, tpe)) = (&out[0], &out[1]);
        assert_eq!(pairs, tpairs, "pairs within the cutoff");
        assert!(*pairs > 80 * 80, "the cluster's pairs are counted ({pairs})");
        let dv = v.iter().zip(tv).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let da = a.iter().zip(ta).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(dv < 1e-13 * max_abs(tv), "velocity: {dv:e} of {:e}", max_abs(tv));
        assert!(da < 1e-13 * max_abs(ta), "gradient: {da:e} of {:e}", max_abs(ta));
        assert_relative_eq!(*e, *te, max_relative = 1e-13);
        assert_relative_eq!(*pe, *te, max_relative = 1e-13);
        assert_relative_eq!(*tpe, *te, max_relative = 1e-13);
    }
}

/// The total Hamiltonian $\tfrac12 b^\top H^{-1} b + E_{\text{near}}$ of the grid form has
/// $\partial/\partial P_a = u_{\text{tot}}(Q_a)$ and $\partial/\partial Q_a = P_a\,\partial_x
/// u_{\text{tot}}(Q_a)$, with $u_{\text{tot}} = [(H^{-1} - C_S)b]^P + \sum_b S G P_b$; and
/// $u_{\text{tot}}$ is $\sum_b K_{\text{tot}}(\cdot, Q_b) P_b$.
#[test]
fn grid_form_velocity_is_the_hamiltonians_derivative() {
    let (cells, length, alpha) = (64, 8.0, 1.0);
    let mut lag = lagrangian(cells, length, alpha);
    let mut near = grid_form(cells, length, alpha, (8.0, 4.0), Summation::Line);
    let mut dist = BSplineDistribution::<1, BSpline3>::new(lag.grid().clone());
    let q: Vec<f64> = (0..40).map(|i| 2.0 + 3.0 * ((i * 7919 % 113) as f64 / 113.0)).collect();
    let n = q.len();
    let p: Vec<f64> = (0..n).map(|i| ((i * 6151 % 1000) as f64 / 1000.0 - 0.3) * 0.2).collect();
    let mut hamiltonian = |q: &[f64], p: &[f64]| -> f64 {
        let mut b = GridField::<1>::zeros(cells);
        let mut u = GridField::<1>::zeros(cells);
        dist.locate(q);
        dist.spread(p, &mut b);
        lag.velocity(&b, &[], &mut u).unwrap();
        let mesh: f64 = 0.5 * b.component(0).iter().zip(u.component(0)).map(|(x, y)| x * y).sum::<f64>();
        near.prepare(q);
        mesh + near.energy(p)
    };
    let h0 = hamiltonian(&q, &p);
    // u_tot and A_tot at the particles.
    let mut near2 = grid_form(cells, length, alpha, (8.0, 4.0), Summation::Line);
    let mut dist2 = BSplineDistribution::<1, BSpline3>::new(Grid::new([cells], [length]).unwrap());
    let (mut b, mut u) = (GridField::<1>::zeros(cells), GridField::<1>::zeros(cells));
    dist2.locate(&q);
    dist2.spread(&p, &mut b);
    assert!(near2.grid_velocity(&b, &mut u));
    let (mut v, mut a) = (vec![0.0; n], vec![0.0; n]);
    dist2.gather(&u, Some(&mut v), Some(&mut a));
    near2.prepare(&q);
    near2.add(&p, Some(&mut v), Some(&mut a));
    let e = 1e-6;
    let (mut wp, mut wq) = (0.0f64, 0.0f64);
    for i in 0..n {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[i] += e;
        pm[i] -= e;
        wp = wp.max(((hamiltonian(&q, &pp) - hamiltonian(&q, &pm)) / (2.0 * e) - v[i]).abs());
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[i] += e;
        qm[i] -= e;
        wq = wq.max(((hamiltonian(&qp, &p) - hamiltonian(&qm, &p)) / (2.0 * e) - p[i] * a[i]).abs());
        let direct: f64 = (0..n).map(|b| near2.total_kernel(q[i], q[b]).unwrap() * p[b]).sum();
        assert_relative_eq!(v[i], direct, max_relative = 1e-11, epsilon = 1e-14);
    }
    let scale = max_abs(&v).max(max_abs(&a) * max_abs(&p));
    assert!(wp < 1e-7 * scale && wq < 1e-7 * scale, "∂H/∂P {wp:e}, ∂H/∂Q {wq:e} (scale {scale:e})");
    assert!(h0 > 0.0);
}
