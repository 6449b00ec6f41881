//! Bad input to a density fails typed, with the grid node and the value, through the
//! integrator's step: a density that is NaN at one node (on each of the three inverse
//! Legendre paths: lumped, circulant, Newton–Krylov), and an inverse Legendre map that
//! cannot converge because the momentum at one node is outside the range of ∂L/∂u.
use vpm::density::{Density, DensityLagrangian, DensityParams, Parts, Point, Real};
use vpm::prelude::*;
use vpm::solver::{MapError, SolveError};
use vpm::{FluidLagrangian, LagrangianError, StepError};

fn sq<T: Real, const D: usize>(v: &[T; D]) -> T {
    v.iter().fold(T::zero(), |s, &x| s + x * x)
}

/// ½ρ|u|² (`beta: None`) or ½(|u|² + α²|∇u|²) + ¼β|u|⁴ at the Gauss points, and at the nodes
/// the potential −½ρ² plus ln(1.5 − ρ), which is NaN where ρ > 1.5.
struct NanAbove {
    beta: Option<f64>,
}

impl Density<1> for NanAbove {
    fn parts(&self) -> Parts {
        if self.beta.is_some() {
            Parts::BOTH
        } else {
            Parts::NODE
        }
    }
    fn cell<T: Real>(&self, p: &Point<T, 1>) -> T {
        let (u2, beta) = (sq(&p.u), self.beta.unwrap_or(0.0));
        (u2 + sq(&p.grad_u[0]).scale(0.01)).scale(0.5) + (u2 * u2).scale(0.25 * beta)
    }
    fn node<T: Real>(&self, p: &Point<T, 1>) -> T {
        let kinetic = if self.beta.is_some() { T::zero() } else { (p.rho * sq(&p.u)).scale(0.5) };
        kinetic - (p.rho * p.rho).scale(0.5) + (T::cst(1.5) - p.rho).ln()
    }
}

/// ρ√(1 + |u|²) − ½ρ²: ∂ℓ/∂u = ρu/√(1 + |u|²) has |·| < ρ, so no u solves
/// ∂L/∂u = b at a node where |b|/V ≥ ρ; Newton's iterates there grow without bound.
struct Saturating;

impl Density<1> for Saturating {
    fn parts(&self) -> Parts {
        Parts::NODE
    }
    fn node<T: Real>(&self, p: &Point<T, 1>) -> T {
        p.rho * (T::one() + sq(&p.u)).sqrt() - (p.rho * p.rho).scale(0.5)
    }
}

const CELLS: usize = 16;

/// Two particles per cell of [0, 1) at rest with ρ = 1, plus one particle at node 5
/// (x = 5h, cubic weights ⅙, ⅔, ⅙ on nodes 4, 5, 6) of mass `mass` and momentum `p`.
fn state(mass: f64, p: f64) -> ParticleState<1> {
    let np = 2 * CELLS;
    let vol = 1.0 / np as f64;
    let mut q: Vec<f64> = (0..np).map(|j| (j as f64 + 0.5) * vol).collect();
    let mut m = vec![vol; np];
    let mut mom = vec![0.0; np];
    q.push(5.0 / CELLS as f64);
    m.push(mass);
    mom.push(p);
    ParticleState::new(q, mom).with_masses(m).unwrap()
}

fn step_error<L: Density<1>>(dens: L, s: &ParticleState<1>) -> StepError {
    let grid = Grid::new([CELLS], [1.0]).unwrap();
    let lag = DensityLagrangian::new(&grid, dens, DensityParams::default()).unwrap();
    let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
    let solver = SolverParams { kind: SolverKind::Newton, ..Default::default() };
    let mut integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap();
    let mut s = s.clone();
    integ.step(&mut s, 1e-3).expect_err("the step must fail")
}

fn lagrangian_error(e: &StepError) -> &LagrangianError {
    match &e.source {
        SolveError::Map { error: MapError::Lagrangian(l), .. } => l,
        other => panic!("not a Lagrangian error: {other}"),
    }
}

/// ρ₅ = 1 + ⅔·1.2 = 1.8 > 1.5 at node 5 alone (ρ₄ = ρ₆ = 1.2): the step fails at node 5 with
/// the value NaN, on the lumped path (shallow-water-like), the circulant path (β = 0) and
/// Newton–Krylov (β = 4).
#[test]
fn a_nan_density_fails_the_step_with_its_node_and_value() {
    let h = 1.0 / CELLS as f64;
    let s = state(1.2 * h, 0.0);
    let paths = [("lumped", None, (true, false)), ("circulant", Some(0.0), (false, true))];
    for (label, beta, path) in paths.into_iter().chain([("Newton–Krylov", Some(4.0), (false, false))]) {
        let grid = Grid::new([CELLS], [1.0]).unwrap();
        let lag = DensityLagrangian::new(&grid, NanAbove { beta }, DensityParams::default()).unwrap();
        assert_eq!((lag.is_lumped(), lag.circulant_operator().is_some()), path, "{label}");
        let e = step_error(NanAbove { beta }, &s);
        println!("{label}: {e}");
        assert!(
            matches!(lagrangian_error(&e), LagrangianError::NonFiniteAt { node: 5, value } if value.is_nan()),
            "{label}: {e}"
        );
    }
}

/// b₅/V = ⅔·3 = 2 > ρ₅ at node 5 (b₄/V = b₆/V = ½ < ρ, solvable): the map does not converge,
/// and says so at node 5, with the residual there; directly with a Newton budget of 3, and
/// through the step with the default budget (after 5 iterations Newton's steps there have
/// grown until the Hessian underflows: no further step).
#[test]
fn a_legendre_map_that_cannot_converge_fails_with_its_node() {
    let grid = Grid::new([CELLS], [1.0]).unwrap();
    let h = grid.spacing()[0];
    let mut params = DensityParams::default();
    params.newton.max_newton = 3;
    let mut lag = DensityLagrangian::new(&grid, Saturating, params).unwrap();
    assert!(lag.is_lumped());
    let mut b = GridField::<1>::zeros(CELLS);
    b.as_mut_slice()[5] = 2.0 * h;
    let mut u = GridField::zeros(CELLS);
    let e = lag.velocity(&b, &[1.0; CELLS], &mut u).unwrap_err();
    println!("budget 3: {e}");
    assert!(
        matches!(e, LagrangianError::NotConvergedAt { iterations: 3, node: 5, value, .. } if value > 0.1 * h),
        "{e}"
    );
    let e = step_error(Saturating, &state(1e-3 * h, 3.0 * h));
    println!("step: {e}");
    assert!(matches!(lagrangian_error(&e), LagrangianError::NotConvergedAt { node: 5, .. }), "{e}");
}
