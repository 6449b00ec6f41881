//! Checks of the initial state that need the grid fields, run before anything is written
//! (by `vpm run` and `vpm check` alike), each an input error naming the scene key to change:
//!
//! - no mass is subnormal (below `f64::MIN_POSITIVE`, where it keeps too few digits);
//! - the initial energy $E_0 = L(u_0)$ and the velocity $u_0$ are finite: amplitudes,
//!   densities or masses that overflow double precision are the initial condition's fault,
//!   not the time step's;
//! - $\Delta t \max|u_0| \le \tfrac12 \min_a L_a$: a step that carries a particle across half
//!   the periodic box leaves positions with no meaning (the grid samples u locally), however
//!   the stage solver converges.

use vpm::prelude::*;

use crate::error::{CliError, CliResult};
use crate::model::DynLagrangian;
use crate::outputs::{approx, short};
use crate::scene::Resolved;

/// The initial energy, after the checks of the module doc.
pub fn initial_energy<const D: usize, X: VpmDistribution<D>>(
    res: &Resolved,
    integ: &mut Integrator<D, DynLagrangian<D>, X>,
    state: &ParticleState<D>,
) -> CliResult<f64> {
    if let Some((b, &m)) =
        state.m().and_then(|m| m.iter().enumerate().find(|(_, &x)| x > 0.0 && x < f64::MIN_POSITIVE))
    {
        return Err(CliError::input(format!(
            "the initial mass of particle {b} is {m:e}, below double precision's normal range ({:e}), where it keeps too few digits; scale up {}",
            f64::MIN_POSITIVE,
            initial_keys(res)
        )));
    }
    // One inverse Legendre solve gives both u₀ and E₀ = L(u₀) (Integrator::energy would
    // solve again).
    let (b, u, rho) = integ.grid_state(state).map_err(|e| CliError::input(format!("initial state: {e}")))?;
    let u_max = u.as_slice().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (b, u, rho) = (b.clone(), u.clone(), rho.to_vec());
    let e0 = integ.lagrangian().energy(&b, &u, &rho) + integ.near_energy(state);
    if !e0.is_finite() || !u_max.is_finite() {
        return Err(CliError::input(format!(
            "the initial energy is {} and the largest grid velocity {}: the initial condition overflows double precision; scale down {}",
            approx(e0),
            approx(u_max),
            initial_keys(res)
        )));
    }
    let half = 0.5 * res.scene.domain.length.iter().fold(f64::INFINITY, |m, &l| m.min(l));
    let dt = res.scene.time.dt;
    if u_max * dt > half {
        return Err(CliError::input(format!(
            "time.dt = {}: the initial velocity (max |u| = {}) carries a particle {} in one step, more than half the box ({}), which leaves the positions meaningless; take time.dt below {}",
            short(dt),
            approx(u_max),
            approx(u_max * dt),
            approx(half),
            approx(half / u_max)
        )));
    }
    Ok(e0)
}

/// The scene keys that set the initial momenta and masses, as a phrase.
fn initial_keys(res: &Resolved) -> String {
    let ini = &res.scene.initial;
    let mut keys = Vec::new();
    if !ini.momentum.is_empty() {
        keys.push("initial.momentum[].amplitude");
    }
    if !ini.density.is_empty() {
        keys.push("initial.density[].amplitude");
    }
    if ini.p_file.is_some() {
        keys.push("the momenta of initial.p_file");
    }
    if ini.m_file.is_some() {
        keys.push("the masses of initial.m_file");
    }
    if !ini.peakons.is_empty() {
        keys.push("the momenta of [[initial.peakons]]");
    }
    match keys.len() {
        0 => "the initial condition".to_string(),
        _ => keys.join(" / "),
    }
}
