//! A new fluid from its Lagrangian density, quoted verbatim in the README (a test checks):
//! the isentropic gas, written once for any scalar; vpm derives the rest by AD.
//! `cargo run --release --example density_gas`
use vpm::density::{Density, DensityLagrangian, DensityParams, Parts, Point, Real};
use vpm::prelude::*;

/// The isentropic gas ℓ = ½ρ|u|² − ρ^γ/(γ − 1) at the grid nodes (γ = 2: shallow water).
struct Gas(f64);

impl<const D: usize> Density<D> for Gas {
    fn parts(&self) -> Parts {
        Parts::NODE
    }
    fn node<T: Real>(&self, p: &Point<T, D>) -> T {
        let u2 = p.u.iter().fold(T::zero(), |s, &x| s + x * x);
        (p.rho * u2).scale(0.5) - p.rho.powf(self.0).scale(1.0 / (self.0 - 1.0))
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let grid = Grid::new([32, 32], [1.0, 1.0])?;
    let lag = DensityLagrangian::new(&grid, Gas(1.4), DensityParams::default())?;
    let (q, vol) = (vpm::init::lattice(&grid, 2)?, vpm::init::particle_volume(&grid, 2));
    let rho = |x: &[f64]| 1.0 + 0.2 * (-((x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2)) / 0.01).exp();
    let m: Vec<f64> = q.chunks(2).map(|x| rho(x) * vol).collect(); // mass = density × volume
    let p = q.chunks(2).zip(&m).flat_map(|(x, m)| [m * 0.05, m * (rho(x) - 1.0)]).collect();
    let mut state = ParticleState::<2>::new(q, p).with_masses(m)?; // P = m·velocity
    let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let mut integ = Integrator::new(lag, dist, Scheme::stormer_verlet(), SolverParams::default())?;
    println!("action stationary to {:.1e}", vpm::check_discrete_action(&mut integ, &state, 1e-3, 3)?.worst());
    let e0 = integ.energy(&state)?;
    for _ in 0..100 {
        integ.step(&mut state, 1e-3)?;
    }
    println!("t = {:.1}: energy error {:.1e}", state.t(), (integ.energy(&state)? - e0) / e0);
    Ok(())
}
