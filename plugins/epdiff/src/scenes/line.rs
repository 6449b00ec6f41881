//! A 1D EPDiff-H¹ run on a periodic line with the grid velocity sampled for peak tracking.

use vpm::nearfield::{NearField, NearFieldParams};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverParams};

use super::RunError;
use crate::model::{h1_lagrangian, H1Kernel1d};

/// Parameters of a 1D run (cubic B-splines, P1 elements, as in the paper).
#[derive(Clone, Debug)]
pub struct Line1d {
    /// H¹ length scale.
    pub alpha: f64,
    /// Box length $L$.
    pub length: f64,
    /// Grid nodes.
    pub cells: usize,
    /// Time step.
    pub dt: f64,
    /// Final time.
    pub t_end: f64,
    /// Sample the grid velocity every this much time (rounded to whole steps).
    pub sample_dt: f64,
    /// Scheme.
    pub scheme: Scheme,
    /// Implicit solver.
    pub solver: SolverParams,
    /// The exact near field ([`vpm::nearfield`]) with these radii, or none.
    pub near: Option<NearFieldParams>,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct Run1dReport {
    /// Steps taken.
    pub steps: u64,
    /// Total nonlinear iterations.
    pub iterations: usize,
    /// Energy at the start and its largest relative deviation.
    pub energy0: f64,
    /// $\max_t |H(t) - H(0)| / |H(0)|$ at the samples.
    pub energy_drift: f64,
    /// Whether `auto` ever switched to Newton.
    pub switched_to_newton: bool,
}

/// Run `state` with `cfg`, calling `observe(t, u, state)` at t = 0 and every `sample_dt`
/// with the grid velocity `u` (one value per node).
pub fn run_1d<F>(cfg: &Line1d, state: &mut ParticleState<1>, mut observe: F) -> Result<Run1dReport, RunError>
where
    F: FnMut(f64, &[f64], &ParticleState<1>),
{
    if !(cfg.dt > 0.0 && cfg.t_end >= 0.0 && cfg.sample_dt > 0.0) {
        return Err(RunError::BadParameter { reason: "dt, sample_dt must be > 0 and t_end >= 0".into() });
    }
    cfg.solver.validate().map_err(|e| RunError::BadParameter { reason: format!("solver.{e}") })?;
    let grid = Grid::new([cfg.cells], [cfg.length])
        .map_err(|e| RunError::BadParameter { reason: format!("grid: {e}") })?;
    BSplineDistribution::<1, BSpline3>::check_grid(&grid)
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    let mut lag = h1_lagrangian(&grid, cfg.alpha)?;
    let near = match cfg.near {
        Some(params) => {
            let kernel = Box::new(H1Kernel1d::new(cfg.alpha, cfg.length)?);
            Some(
                NearField::new::<BSpline3, _>(&mut lag, kernel, params)
                    .map_err(|e| RunError::BadParameter { reason: e.to_string() })?,
            )
        }
        None => None,
    };
    let dist = BSplineDistribution::<1, BSpline3>::new(grid);
    let mut integ = Integrator::new(lag, dist, cfg.scheme.clone(), cfg.solver.clone())
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    integ.set_near_field(near);
    let steps = (cfg.t_end / cfg.dt).round() as u64;
    let every = ((cfg.sample_dt / cfg.dt).round() as u64).max(1);
    let energy0 = integ.energy(state).map_err(crate::diagnostics::DiagnosticsError::from)?;
    let mut report =
        Run1dReport { steps: 0, iterations: 0, energy0, energy_drift: 0.0, switched_to_newton: false };
    let mut sample = |integ: &mut Integrator<1, _, _>, state: &ParticleState<1>, report: &mut Run1dReport| {
        let (_, u) = integ.grid_fields(state).map_err(crate::diagnostics::DiagnosticsError::from)?;
        let u = u.component(0).to_vec();
        observe(state.t(), &u, state);
        let en = integ.energy(state).map_err(crate::diagnostics::DiagnosticsError::from)?;
        let rel = ((en - report.energy0) / report.energy0).abs();
        report.energy_drift = report.energy_drift.max(rel);
        Ok::<(), RunError>(())
    };
    sample(&mut integ, state, &mut report)?;
    for s in 1..=steps {
        let info = integ.step(state, cfg.dt)?;
        report.steps += 1;
        report.iterations += info.iterations;
        report.switched_to_newton |= info.switched_to_newton;
        if s % every == 0 {
            sample(&mut integ, state, &mut report)?;
        }
    }
    Ok(report)
}
