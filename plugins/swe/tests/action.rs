//! The discrete-action check for shallow water and EPDiff with potential energy, every
//! scheme, 1D and 2D, with a negative control (a wrong ∂L/∂ρ).

use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;
use vpm::{check_discrete_action, FluidLagrangian, LagrangianError};

const SCHEMES: [&str; 5] =
    ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"];

fn solver() -> SolverParams {
    SolverParams { kind: SolverKind::Newton, tol: 1e-14, max_iter: 200, ..Default::default() }
}

/// A perturbed fluid with some momentum: depth 1 + 0.2 sin, velocity 0.1 cos.
fn wavy<const D: usize>(grid: &Grid<D>) -> ParticleState<D> {
    let len = grid.length();
    lattice_state(
        grid,
        2,
        |x| 1.0 + 0.2 * (2.0 * std::f64::consts::PI * x[0] / len[0]).sin(),
        |x, m| {
            std::array::from_fn(|a| {
                m * 0.1 * (2.0 * std::f64::consts::PI * x[D - 1 - a] / len[a] + a as f64).cos()
            })
        },
    )
    .unwrap()
}

fn check_all<const D: usize, L: FluidLagrangian<D>>(
    make: impl Fn() -> L,
    grid: &Grid<D>,
    dt: f64,
    label: &str,
) {
    let state = wavy(grid);
    for scheme in SCHEMES {
        let mut integ = Integrator::new(
            make(),
            BSplineDistribution::<D, BSpline3>::new(grid.clone()),
            Scheme::by_name(scheme).unwrap(),
            solver(),
        )
        .expect("valid integrator");
        let c = check_discrete_action(&mut integ, &state, dt, 3)
            .unwrap_or_else(|e| panic!("{label} {scheme}: {e}"));
        println!(
            "{label} D={D} {scheme:20} positions {:.1e} multipliers {:.1e} velocities {:.1e}",
            c.positions, c.multipliers, c.velocities
        );
        assert!(c.passes(1e-7), "{label} {scheme}: {c:?}");
    }
}

#[test]
fn shallow_water_action_is_stationary() {
    let g1 = Grid::new([16], [1.0]).unwrap();
    check_all(|| ShallowWater::new(&g1, 2.0, 0.05).unwrap(), &g1, 5e-3, "swe");
    let g2 = Grid::new([6, 6], [1.0, 1.0]).unwrap();
    check_all(|| ShallowWater::new(&g2, 2.0, 0.1).unwrap(), &g2, 5e-3, "swe");
}

#[test]
fn epdiff_potential_action_is_stationary() {
    let g1 = Grid::new([16], [1.0]).unwrap();
    check_all(|| epdiff::H1Potential::new(&g1, 0.1, 2.0, 0.05).unwrap(), &g1, 5e-3, "epdiff-potential");
    let g2 = Grid::new([6, 6], [1.0, 1.0]).unwrap();
    check_all(|| epdiff::H1Potential::new(&g2, 0.1, 2.0, 0.0).unwrap(), &g2, 5e-3, "epdiff-potential");
}

/// Shallow water whose ∂L/∂ρ is wrong by a factor 1.5 on the potential part (its value is
/// right): the trajectory it produces is not a critical point of the action.
struct WrongForce<const D: usize>(ShallowWater<D>);

impl<const D: usize> FluidLagrangian<D> for WrongForce<D> {
    fn grid(&self) -> &Grid<D> {
        self.0.grid()
    }
    fn uses_density(&self) -> bool {
        true
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        self.0.value(u, rho)
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        self.0.momentum(u, rho, b)
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        self.0.velocity(b, rho, u)
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        self.0.velocity_derivative(u, rho, db, drho, du)
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        self.0.density_derivative(u, rho, out);
        out.iter_mut().for_each(|x| *x *= 1.5);
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        self.0.density_derivative_derivative(u, rho, du, drho, out);
        out.iter_mut().for_each(|x| *x *= 1.5);
    }
}

#[test]
fn action_check_catches_a_wrong_density_derivative() {
    let g1 = Grid::new([16], [1.0]).unwrap();
    let state = wavy(&g1);
    for scheme in SCHEMES {
        let mut integ = Integrator::new(
            WrongForce(ShallowWater::new(&g1, 2.0, 0.05).unwrap()),
            BSplineDistribution::<1, BSpline3>::new(g1.clone()),
            Scheme::by_name(scheme).unwrap(),
            solver(),
        )
        .expect("valid integrator");
        let c = check_discrete_action(&mut integ, &state, 5e-3, 3).unwrap();
        println!("wrong ∂L/∂ρ {scheme:20} positions {:.1e}", c.positions);
        assert!(c.positions > 1e-3, "{scheme}: the wrong force went unnoticed: {c:?}");
    }
}
