//! A discrete φ map defined outside the framework, in one file: the difference quotient
//! $\phi = (Q^{n+1} - Q^n)/\Delta t$ with the VPM constraint (and the density) sampled at
//! $\bar Q = (1 - \theta) Q^n + \theta Q^{n+1}$. The framework's generic stage derives the
//! scheme from the discrete action; θ = 0.3 gives a first-order symplectic method between
//! symplectic Euler A (θ = 0) and the implicit midpoint (θ = ½). `tests/structure.rs`
//! includes this file and checks that the scheme is symplectic and conserves P·J.
//!
//! Run: `cargo run --release -p vpm --example theta_phi`

use std::sync::Arc;

use vpm::prelude::*;
use vpm::Stage;

/// The constraint sampled at $\bar Q = (1-\theta)Q^n + \theta Q^{n+1}$.
#[derive(Debug)]
pub struct Sampled {
    pub theta: f64,
}

impl DiscretePhi for Sampled {
    fn name(&self) -> String {
        format!("sampled({})", self.theta)
    }
    fn sample(&self, q0: &[f64], q1: &[f64], qbar: &mut [f64]) {
        for ((o, a), b) in qbar.iter_mut().zip(q0).zip(q1) {
            *o = (1.0 - self.theta) * a + self.theta * b;
        }
    }
    fn sample_jacobians(&self, q0: &[f64], _q1: &[f64], c0: &mut [f64], c1: &mut [f64]) {
        let d = q0.len();
        for i in 0..d {
            for j in 0..d {
                let id = if i == j { 1.0 } else { 0.0 };
                c0[i * d + j] = (1.0 - self.theta) * id;
                c1[i * d + j] = self.theta * id;
            }
        }
    }
    // `velocity`, `velocity_jacobians` and `position`: the difference quotient (defaults).
}

/// The one-stage scheme of [`Sampled`] at `theta`. Order 1 unless θ = ½.
pub fn scheme(theta: f64) -> Scheme {
    let stage = Stage { sample: ConstraintSample::Custom(Arc::new(Sampled { theta })), fraction: 1.0 };
    Scheme::new(format!("sampled-{theta}"), if theta == 0.5 { 2 } else { 1 }, theta == 0.5, vec![stage])
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Two peakon-like particles on the H¹ metric, α = 0.1, on [0, 1).
    let grid = Grid::new([64], [1.0])?;
    let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(&grid, 0.01));
    let lag = CirculantLagrangian::new(grid.clone(), terms)?;
    let dist = BSplineDistribution::<1, BSpline3>::new(grid);
    let solver = SolverParams { kind: SolverKind::Newton, tol: 1e-13, ..Default::default() };
    let mut integ = Integrator::new(lag, dist, scheme(0.3), solver).expect("valid integrator");
    let mut state = ParticleState::<1>::new(vec![0.3, 0.5], vec![0.2, 0.1]).with_deformation();
    let (pj0, e0) = (state.p_dot_j().unwrap(), integ.energy(&state)?);
    for _ in 0..500 {
        integ.step(&mut state, 2e-3)?;
    }
    let pj = state.p_dot_j().unwrap();
    let drift = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!("scheme {}: {}", integ.scheme().name(), integ.scheme().describe());
    println!("t = {:.3}: q = {:?}", state.t(), state.q());
    println!("P·J drift {drift:.2e}, relative energy error {:.2e}", (integ.energy(&state)? - e0) / e0);
    Ok(())
}
