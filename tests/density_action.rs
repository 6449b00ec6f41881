//! The discrete-action check on densities that are deliberately wrong: the value of ℓ is
//! right, but a factor of it is cut off from the automatic differentiation (`T::cst(x.re())`,
//! the mistake of a density that goes through `f64` on the way), so the force ∂L/∂ρ (shallow
//! water) or the momentum ∂L/∂u (the quartic model) that the integrator uses is not the
//! derivative of the L that the check sums. With the cut `δ = 0` each is the correct model
//! and passes (≤ 1e-7); `δ = 1` (a factor ½ on the potential's force or on the quartic
//! momentum) and `δ = 0.01` (0.5 %) fail.
use crate::common;

use common::*;
use vpm::check_discrete_action;
use vpm::density::{Density, DensityLagrangian, DensityParams, Parts, Point, Real};
use vpm::prelude::*;

fn sq<T: Real, const D: usize>(v: &[T; D]) -> T {
    v.iter().fold(T::zero(), |s, &x| s + x * x)
}

/// `x · (x(1 − δ) + δ [x])`: the value x², the AD derivative (2 − δ)x.
fn cut_square<T: Real>(x: T, delta: f64) -> T {
    x * (x.scale(1.0 - delta) + T::cst(delta * x.re()))
}

/// Shallow water with the potential −(g/2)ρ² cut: force × (1 − δ/2).
struct CutSwe {
    g: f64,
    delta: f64,
}

impl<const D: usize> Density<D> for CutSwe {
    fn parts(&self) -> Parts {
        Parts::NODE
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        (p.rho * sq(&p.u) - cut_square(p.rho, self.delta).scale(self.g)).scale(0.5)
    }
}

/// The quartic model with |u|⁴ = (|u|²)² cut: its momentum β|u|²u × (1 − δ/2).
struct CutQuartic {
    delta: f64,
}

impl<const D: usize> Density<D> for CutQuartic {
    fn parts(&self) -> Parts {
        Parts::BOTH
    }
    fn cell<T: Real>(&self, p: &Point<T, D>) -> T {
        let grad = p.grad_u.iter().fold(T::zero(), |s, row| s + sq(row));
        (sq(&p.u) + grad.scale(0.01)).scale(0.5) + cut_square(sq(&p.u), self.delta).scale(0.25 * 20.0)
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        -(p.rho * p.rho).scale(0.5)
    }
}

/// The worst relative derivative of the discrete action over `schemes`, 3 steps of 5e-3.
fn worst<const D: usize, L: Density<D>>(
    grid: &Grid<D>,
    state: &ParticleState<D>,
    make: impl Fn() -> L,
    schemes: &[&str],
) -> f64 {
    let solver = SolverParams { kind: SolverKind::Newton, tol: 1e-14, max_iter: 200, ..Default::default() };
    schemes
        .iter()
        .map(|scheme| {
            let lag = DensityLagrangian::new(grid, make(), DensityParams::default()).unwrap();
            let dist = BSplineDistribution::<D, BSpline3>::new(grid.clone());
            let mut integ =
                Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver.clone()).unwrap();
            let c =
                check_discrete_action(&mut integ, state, 5e-3, 3).unwrap_or_else(|e| panic!("{scheme}: {e}"));
            c.worst()
        })
        .fold(0.0, f64::max)
}

/// Two particles per cell on [0, 1) with depth 1 + 0.2 sin 2πx, moving: momenta
/// `vol · v(x)` with v = 0.1 cos 2πx (`mass_weighted`: `m · v`, shallow water's P = m u).
fn flow(grid: &Grid<1>, mass_weighted: bool) -> ParticleState<1> {
    let np = grid.cells()[0] * 2;
    let vol = 1.0 / np as f64;
    let tau = 2.0 * std::f64::consts::PI;
    let x: Vec<f64> = (0..np).map(|j| (j as f64 + 0.5) * vol).collect();
    let m: Vec<f64> = x.iter().map(|x| vol * (1.0 + 0.2 * (tau * x).sin())).collect();
    let p =
        x.iter().zip(&m).map(|(x, m)| 0.1 * (tau * x).cos() * if mass_weighted { *m } else { vol }).collect();
    ParticleState::new(x, p).with_deformation().with_masses(m).unwrap()
}

fn table(label: &str, run: impl Fn(f64, &[&str]) -> f64) {
    let ok = run(0.0, &SCHEMES);
    let (small, half) = (run(0.01, &["stormer-verlet"]), run(1.0, &SCHEMES));
    println!("{label}: worst relative derivative δ = 0 {ok:.1e}, δ = 0.01 {small:.1e}, δ = 1 {half:.1e}");
    assert!(ok <= 1e-7, "{label}: the correct density fails the check: {ok:e}");
    assert!(small > 1e-5, "{label}: a 0.5% error went unnoticed: {small:e}");
    assert!(half > 1e-3, "{label}: a factor ½ went unnoticed: {half:e}");
}

#[test]
fn action_check_catches_a_wrong_force_in_a_density() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let state = flow(&grid, true);
    table("shallow water, cut potential", |delta, schemes| {
        worst(&grid, &state, || CutSwe { g: 2.0, delta }, schemes)
    });
}

#[test]
fn action_check_catches_a_wrong_momentum_in_a_density() {
    let grid = Grid::new([16], [1.0]).unwrap();
    let state = flow(&grid, false);
    table("quartic, cut |u|⁴", |delta, schemes| worst(&grid, &state, || CutQuartic { delta }, schemes));
}
