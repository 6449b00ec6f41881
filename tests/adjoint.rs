//! The discrete adjoint against central finite differences and the tangent-linear model
//! (dot-product test), for every scheme in 1D and 2D; checkpointing plans and errors.
//!
//! `cargo test --release -p vpm --test integration -- adjoint:: --nocapture` prints the table of errors.
//! The central differences use ε = 1e-6 (`FD_EPS=1e-5` in the environment overrides it);
//! their error is the truncation error, O(ε²): 1e-4 → 7.5e-6, 1e-5 → 7.5e-8, 1e-6 → 8e-10 in
//! 1D, where the particles move 1.6 cells.

use crate::common;

use common::{h1, Rng};
use vpm::adjoint::{AdjointError, AdjointParams, Checkpointing, Shooting};
use vpm::prelude::*;

type Shoot<const D: usize> = Shooting<D, CirculantLagrangian<D>, BSplineDistribution<D, BSpline3>>;

fn shooting<const D: usize>(cells: [usize; D], scheme: &str, params: AdjointParams) -> Shoot<D> {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    let lag = h1(&grid, 0.15);
    let dist = BSplineDistribution::<D, BSpline3>::new(grid);
    let solver = SolverParams { tol: 1e-14, ..SolverParams::with_kind(SolverKind::Newton) };
    let integ = Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
    Shooting::new(integ, params).unwrap()
}

fn tight() -> AdjointParams {
    AdjointParams { rtol: 1e-14, ..AdjointParams::default() }
}

/// Particles at random positions with momenta in [-amp, amp].
fn particles<const D: usize>(n: usize, amp: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng(seed);
    let q = (0..n * D).map(|_| rng.next()).collect();
    let p = (0..n * D).map(|_| amp * (2.0 * rng.next() - 1.0)).collect();
    (q, p)
}

/// A nonlinear function of the final state: $f = \sum_i w_i \sin(2\pi Q_i) + \tfrac12 c_i P_i^2$.
fn objective(q: &[f64], p: &[f64], dq: &mut [f64], dp: &mut [f64]) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut f = 0.0;
    for i in 0..q.len() {
        let (w, c) = (1.0 + 0.1 * i as f64, 2.0 - 0.07 * i as f64);
        f += w * (tau * q[i]).sin() + 0.5 * c * p[i] * p[i];
        dq[i] = w * tau * (tau * q[i]).cos();
        dp[i] = c * p[i];
    }
    f
}

fn value<const D: usize>(sh: &mut Shoot<D>, q0: &[f64], p0: &[f64], dt: f64, steps: usize) -> f64 {
    let (q, p) = sh.shoot(q0, p0, dt, steps).unwrap();
    let (mut a, mut b) = (vec![0.0; q.len()], vec![0.0; p.len()]);
    objective(&q, &p, &mut a, &mut b)
}

/// (FD relative error of ∂f/∂(Q₀, P₀), dot-product relative error).
fn check<const D: usize>(
    cells: [usize; D],
    scheme: &str,
    n: usize,
    amp: f64,
    dt: f64,
    steps: usize,
) -> (f64, f64) {
    check_with_tracers(cells, scheme, n, 0, amp, dt, steps)
}

/// As [`check`], with the first `tracers` particles carrying no momentum (the integrator
/// advects them as passive tracers, apart from the others).
fn check_with_tracers<const D: usize>(
    cells: [usize; D],
    scheme: &str,
    n: usize,
    tracers: usize,
    amp: f64,
    dt: f64,
    steps: usize,
) -> (f64, f64) {
    let mut sh = shooting(cells, scheme, tight());
    let (q0, mut p0) = particles::<D>(n, amp, 7 + D as u64);
    p0[..tracers * D].iter_mut().for_each(|v| *v = 0.0);
    let g = sh.gradient(&q0, &p0, dt, steps, objective).unwrap();
    let moved = g.q.iter().zip(&q0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let grad: Vec<f64> = g.dq0.iter().chain(&g.dp0).copied().collect();
    let eps: f64 = std::env::var("FD_EPS").ok().and_then(|v| v.parse().ok()).unwrap_or(1e-6);
    let mut fd = vec![0.0; grad.len()];
    for (k, f) in fd.iter_mut().enumerate() {
        let (mut qp, mut pp) = (q0.clone(), p0.clone());
        let (mut qm, mut pm) = (q0.clone(), p0.clone());
        if k < q0.len() {
            qp[k] += eps;
            qm[k] -= eps;
        } else {
            pp[k - q0.len()] += eps;
            pm[k - q0.len()] -= eps;
        }
        *f = (value(&mut sh, &qp, &pp, dt, steps) - value(&mut sh, &qm, &pm, dt, steps)) / (2.0 * eps);
    }
    let scale = grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let fd_err = grad.iter().zip(&fd).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
    // Dot-product test: ⟨ȳ, T dz⟩ against ⟨Tᵀ ȳ, dz⟩.
    let mut rng = Rng(99);
    let dz: Vec<f64> = (0..2 * q0.len()).map(|_| 2.0 * rng.next() - 1.0).collect();
    let ybar: Vec<f64> = (0..2 * q0.len()).map(|_| 2.0 * rng.next() - 1.0).collect();
    let t = sh.tangent(&q0, &p0, dt, steps, std::slice::from_ref(&dz)).unwrap();
    let lhs: f64 = ybar.iter().zip(&t.dz[0]).map(|(a, b)| a * b).sum();
    let nq = q0.len();
    let lin = |_: &[f64], _: &[f64], dq: &mut [f64], dp: &mut [f64]| {
        dq.copy_from_slice(&ybar[..nq]);
        dp.copy_from_slice(&ybar[nq..]);
        0.0
    };
    let g = sh.gradient(&q0, &p0, dt, steps, lin).unwrap();
    let rhs: f64 = g.dq0.iter().chain(&g.dp0).zip(&dz).map(|(a, b)| a * b).sum();
    let dot_err = (lhs - rhs).abs() / lhs.abs().max(rhs.abs());
    eprintln!(
        "{D}D {scheme:<20} steps {steps:>2} stages {:>3} (max |Q_N - Q_0| {moved:.3}): FD rel err {fd_err:.2e}, dot-product rel err {dot_err:.2e}, adjoint products {}",
        g.info.stages, g.info.matvecs
    );
    (fd_err, dot_err)
}

#[test]
fn gradient_matches_finite_differences_and_tangent_1d() {
    for name in Scheme::NAMES {
        let (fd, dot) = check::<1>([16], name, 5, 0.4, 0.05, 4);
        assert!(fd <= 1e-6, "1D {name}: FD relative error {fd:e}");
        assert!(dot <= 1e-10, "1D {name}: dot-product error {dot:e}");
    }
}

#[test]
fn gradient_matches_finite_differences_and_tangent_2d() {
    for name in Scheme::NAMES {
        let (fd, dot) = check::<2>([8, 8], name, 4, 0.05, 0.05, 3);
        assert!(fd <= 1e-6, "2D {name}: FD relative error {fd:e}");
        assert!(dot <= 1e-10, "2D {name}: dot-product error {dot:e}");
    }
}

#[test]
fn gradient_with_passive_tracers() {
    for name in ["symplectic-euler-a", "symplectic-euler-b", "implicit-midpoint"] {
        let (fd, dot) = check_with_tracers::<1>([16], name, 6, 2, 0.4, 0.05, 4);
        assert!(fd <= 1e-6 && dot <= 1e-10, "1D {name} with tracers: FD {fd:e}, dot {dot:e}");
        let (fd, dot) = check_with_tracers::<2>([8, 8], name, 5, 2, 0.05, 0.05, 3);
        assert!(fd <= 1e-6 && dot <= 1e-10, "2D {name} with tracers: FD {fd:e}, dot {dot:e}");
    }
}

#[test]
fn checkpointing_plans_give_the_same_gradient() {
    let (q0, p0) = particles::<1>(5, 0.4, 3);
    let mut grads = Vec::new();
    for ck in [Checkpointing::All, Checkpointing::Sqrt, Checkpointing::Budget(16)] {
        let mut sh = shooting([16], "stormer-verlet", AdjointParams { checkpointing: ck, ..tight() });
        let g = sh.gradient(&q0, &p0, 0.02, 25, objective).unwrap();
        assert!(
            g.info.peak_states
                <= match ck {
                    Checkpointing::Budget(m) => m,
                    _ => 100,
                }
        );
        grads.push((g.dq0, g.dp0, g.info));
    }
    for g in &grads[1..] {
        assert_eq!(g.0, grads[0].0, "positions' gradient differs between plans");
        assert_eq!(g.1, grads[0].1, "momenta's gradient differs between plans");
    }
    // √(25/2) → k = 4: 7 checkpoints + 8 stage states + 1.
    assert_eq!((grads[1].2.segment, grads[1].2.peak_states), (4, 16));
    let mut sh = shooting(
        [16],
        "stormer-verlet",
        AdjointParams { checkpointing: Checkpointing::Budget(5), ..tight() },
    );
    match sh.gradient(&q0, &p0, 0.02, 25, objective) {
        Err(AdjointError::BadInput { reason }) => assert!(reason.contains("budget 5"), "{reason}"),
        other => panic!("expected a budget error, got {other:?}"),
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut sh = shooting([16], "symplectic-euler-a", tight());
    let r = sh.gradient(&[0.1, 0.2], &[0.1], 0.1, 2, objective);
    assert!(matches!(r, Err(AdjointError::BadInput { .. })));
    let r = sh.shoot(&[0.1], &[0.1], f64::NAN, 2);
    assert!(matches!(r, Err(AdjointError::BadInput { .. })));
    let r = sh.tangent(&[0.1], &[0.1], 0.1, 2, &[vec![1.0]]);
    assert!(matches!(r, Err(AdjointError::BadInput { .. })));
}
