//! The adjoint of the density models (a [`FluidLagrangian`] with masses), for every scheme
//! in 1D and 2D, shallow water (lumped Legendre map) and EPDiff-H¹ with potential energy
//! (circulant): (a) the tangent-linear model against central finite differences of the
//! shooting map, (b) the dot-product test of the tangent against the reverse sweep, (c) the
//! gradient of the matching objective $J = E(P_0) + \lvert Q(T) - Y\rvert^2/(2\sigma^2)$
//! against finite differences; bad masses are typed errors.
//!
//! `cargo test --release -p vpm --test integration -- adjoint_density:: --nocapture` prints
//! the table. Central differences with ε = 1e-5 along random directions (`FD_EPS` overrides).

use crate::common;

use common::Rng;
use vpm::adjoint::{AdjointError, AdjointParams, Shooting};
use vpm::density::models::{H1PotentialDensity, ShallowWaterDensity};
use vpm::density::{Density, DensityLagrangian, DensityParams};
use vpm::prelude::*;

type Shoot<const D: usize, M> = Shooting<D, DensityLagrangian<D, M>, BSplineDistribution<D, BSpline3>>;

fn shooting<const D: usize, M: Density<D>>(grid: &Grid<D>, model: M, scheme: &str) -> Shoot<D, M> {
    let lag = DensityLagrangian::new(grid, model, DensityParams::default()).unwrap();
    let dist = BSplineDistribution::<D, BSpline3>::new(grid.clone());
    let solver = SolverParams { tol: 1e-14, max_iter: 200, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
    Shooting::new(integ, AdjointParams { rtol: 1e-14, ..AdjointParams::default() }).unwrap()
}

/// A fluid on `[0, 1)^D`: two particles per cell and axis, jittered, with masses of a depth
/// `1 + 0.2 sin 2πx₀` and momenta `m · u`, u a smooth flow of amplitude 0.3 plus noise.
fn fluid<const D: usize>(cells: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let per = 2 * cells;
    let total = per.pow(D as u32);
    let (vol, tau) = (1.0 / total as f64, std::f64::consts::TAU);
    let mut rng = Rng(seed);
    let (mut q, mut p, mut m) = (Vec::new(), Vec::new(), Vec::new());
    for b in 0..total {
        let x: Vec<f64> = (0..D)
            .map(|a| ((b / per.pow(a as u32)) % per) as f64 + 0.5 + 0.4 * (rng.next() - 0.5))
            .map(|i| i / per as f64)
            .collect();
        let mb = vol * (1.0 + 0.2 * (tau * x[0]).sin());
        for a in 0..D {
            let u = 0.3 * (tau * x[(a + 1) % D]).sin() + 0.05 * (rng.next() - 0.5);
            p.push(mb * u);
        }
        q.extend_from_slice(&x);
        m.push(mb);
    }
    (q, p, m)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// A random direction: positions on the scale `hq`, momenta on the scale of `p`.
fn direction(p: &[f64], hq: f64, rng: &mut Rng) -> Vec<f64> {
    let ps = max_abs(p);
    let mut d: Vec<f64> = (0..p.len()).map(|_| hq * (2.0 * rng.next() - 1.0)).collect();
    d.extend((0..p.len()).map(|_| ps * (2.0 * rng.next() - 1.0)));
    d
}

fn eps() -> f64 {
    std::env::var("FD_EPS").ok().and_then(|v| v.parse().ok()).unwrap_or(1e-5)
}

/// (TL against FD, dot-product test, matching gradient against FD): relative errors.
struct Errors {
    tl: f64,
    dot: f64,
    grad: f64,
}

/// The three checks for one model, scheme and dimension, `steps` steps of `dt`.
fn check<const D: usize, M: Density<D>>(model: M, label: &str, scheme: &str, cells: usize) -> Errors {
    let (dt, steps) = (0.04, 3);
    let grid = Grid::new([cells; D], [1.0; D]).unwrap();
    let mut sh = shooting(&grid, model, scheme);
    let (q0, p0, m) = fluid::<D>(cells, 11 + D as u64);
    sh = sh.with_masses(m).unwrap();
    let n = q0.len();
    let mut rng = Rng(5);
    let hq = 0.25 / cells as f64;
    // (a) TL against central differences of the shooting map.
    let dirs = [direction(&p0, hq, &mut rng), direction(&p0, hq, &mut rng)];
    let t = sh.tangent(&q0, &p0, dt, steps, &dirs).unwrap();
    let e = eps();
    let mut tl: f64 = 0.0;
    for (d, td) in dirs.iter().zip(&t.dz) {
        let shifted = |s: f64, sh: &mut Shoot<D, M>| {
            let q: Vec<f64> = q0.iter().zip(&d[..n]).map(|(a, b)| a + s * b).collect();
            let p: Vec<f64> = p0.iter().zip(&d[n..]).map(|(a, b)| a + s * b).collect();
            let (q, p) = sh.shoot(&q, &p, dt, steps).unwrap();
            [q, p].concat()
        };
        let (zp, zm) = (shifted(e, &mut sh), shifted(-e, &mut sh));
        let fd: Vec<f64> = zp.iter().zip(&zm).map(|(a, b)| (a - b) / (2.0 * e)).collect();
        // Positions and momenta, each relative to its own scale.
        for r in [0..n, n..2 * n] {
            let (a, b) = (&td[r.clone()], &fd[r]);
            assert!(max_abs(a) > 0.0, "{label} {scheme}: a part of the tangent is zero");
            tl = tl.max(a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / max_abs(a));
        }
    }
    // (b) ⟨ȳ, T dz⟩ against ⟨Tᵀ ȳ, dz⟩.
    let ybar: Vec<f64> = (0..2 * n).map(|_| 2.0 * rng.next() - 1.0).collect();
    let lin = |_: &[f64], _: &[f64], dq: &mut [f64], dp: &mut [f64]| {
        dq.copy_from_slice(&ybar[..n]);
        dp.copy_from_slice(&ybar[n..]);
        0.0
    };
    let g = sh.gradient(&q0, &p0, dt, steps, lin).unwrap();
    let (lhs, rhs) = (dot(&ybar, &t.dz[0]), dot(&[g.dq0, g.dp0].concat(), &dirs[0]));
    let dot_err = (lhs - rhs).abs() / lhs.abs().max(rhs.abs());
    let grad = matching_gradient(&mut sh, (&q0, &p0), (dt, steps), &mut rng);
    eprintln!(
        "{D}D {label:<14} {scheme:<20} stages {:>3}: TL vs FD {tl:.2e}, dot product {dot_err:.2e}, dJ/dP0 vs FD {grad:.2e} ({} adjoint products)",
        g.info.stages, g.info.matvecs
    );
    Errors { tl, dot: dot_err, grad }
}

/// $J(P_0) = E(Q_0, P_0) + \lvert Q(T) - Y\rvert^2/(2\sigma^2)$ with $Y$ the shot of perturbed
/// momenta: the relative error of $\nabla J\cdot d$ against central differences, worst of
/// two directions.
fn matching_gradient<const D: usize, M: Density<D>>(
    sh: &mut Shoot<D, M>,
    (q0, p0): (&[f64], &[f64]),
    (dt, steps): (f64, usize),
    rng: &mut Rng,
) -> f64 {
    let ps = max_abs(p0);
    let p_true: Vec<f64> = p0.iter().map(|v| v + 0.5 * ps * (2.0 * rng.next() - 1.0)).collect();
    let y = sh.shoot(q0, &p_true, dt, steps).unwrap().0;
    let w = 1.0 / (0.01f64 * 0.01);
    let objective = |p: &[f64], sh: &mut Shoot<D, M>| {
        let (energy, mut grad) = sh.energy(q0, p).unwrap();
        let data = |q: &[f64], _: &[f64], dq: &mut [f64], _: &mut [f64]| {
            let mut s = 0.0;
            for ((d, a), b) in dq.iter_mut().zip(q).zip(&y) {
                *d = w * (a - b);
                s += 0.5 * w * (a - b) * (a - b);
            }
            s
        };
        let g = sh.gradient(q0, p, dt, steps, data).unwrap();
        grad.iter_mut().zip(&g.dp0).for_each(|(a, b)| *a += b);
        (energy + g.value, grad)
    };
    let (_, grad) = objective(p0, sh);
    let e = eps() * ps;
    (0..2)
        .map(|_| {
            let d: Vec<f64> = (0..p0.len()).map(|_| 2.0 * rng.next() - 1.0).collect();
            let at = |s: f64| p0.iter().zip(&d).map(|(a, b)| a + s * b).collect::<Vec<f64>>();
            let fd = (objective(&at(e), sh).0 - objective(&at(-e), sh).0) / (2.0 * e);
            let exact = dot(&grad, &d);
            (fd - exact).abs() / exact.abs()
        })
        .fold(0.0, f64::max)
}

fn all_schemes<const D: usize>(cells: usize) {
    let mut worst = Errors { tl: 0.0, dot: 0.0, grad: 0.0 };
    for scheme in Scheme::NAMES {
        let swe = check::<D, _>(ShallowWaterDensity { g: 1.0 }, "shallow water", scheme, cells);
        let h1 = check::<D, _>(H1PotentialDensity { alpha: 0.1, g: 1.0 }, "H1 + potential", scheme, cells);
        for (e, label) in [(swe, "shallow water"), (h1, "H1 + potential")] {
            assert!(e.tl <= 1e-7, "{D}D {label} {scheme}: TL vs FD {:e}", e.tl);
            assert!(e.dot <= 1e-12, "{D}D {label} {scheme}: dot product {:e}", e.dot);
            assert!(e.grad <= 1e-7, "{D}D {label} {scheme}: gradient vs FD {:e}", e.grad);
            worst =
                Errors { tl: worst.tl.max(e.tl), dot: worst.dot.max(e.dot), grad: worst.grad.max(e.grad) };
        }
    }
    eprintln!("{D}D worst: TL {:.2e}, dot {:.2e}, gradient {:.2e}", worst.tl, worst.dot, worst.grad);
}

#[test]
fn density_adjoint_matches_finite_differences_1d() {
    all_schemes::<1>(16);
}

#[test]
fn density_adjoint_matches_finite_differences_2d() {
    all_schemes::<2>(6);
}

#[test]
fn bad_masses_are_typed_errors() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let (q0, p0, m) = fluid::<1>(16, 3);
    let bad = |r: Result<_, AdjointError>, what: &str| match r {
        Err(AdjointError::BadInput { reason }) => assert!(reason.contains(what), "{reason}"),
        Err(e) => panic!("expected BadInput naming {what}, got {e}"),
        Ok(_) => panic!("expected BadInput naming {what}"),
    };
    let sh = shooting(&grid, ShallowWaterDensity { g: 1.0 }, "stormer-verlet");
    let mut neg = m.clone();
    neg[3] = -1.0;
    bad(sh.with_masses(neg).map(|_| ()), "mass 3");
    let mut sh = shooting(&grid, ShallowWaterDensity { g: 1.0 }, "stormer-verlet");
    bad(sh.shoot(&q0, &p0, 0.01, 1).map(|_| ()), "with_masses");
    let mut sh = shooting(&grid, ShallowWaterDensity { g: 1.0 }, "stormer-verlet")
        .with_masses(m[1..].to_vec())
        .unwrap();
    bad(sh.gradient(&q0, &p0, 0.01, 1, |_, _, _, _| 0.0).map(|_| ()), "masses given");
    let lag = common::h1(&grid, 0.1);
    let integ = Integrator::new(
        lag,
        BSplineDistribution::<1, BSpline3>::new(grid.clone()),
        Scheme::stormer_verlet(),
        SolverParams::default(),
    )
    .unwrap();
    let sh = Shooting::new(integ, AdjointParams::default()).unwrap();
    bad(sh.with_masses(m).map(|_| ()), "no density");
}
