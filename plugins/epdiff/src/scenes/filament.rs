//! The paper's 2D experiments (Figs 8–13): a top-hat momentum patch on the periodic unit
//! square that sharpens into momentum filaments, with $P\cdot J$, a Kelvin loop and energy
//! monitored.

use std::time::Instant;

use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverParams};

use super::RunError;
use crate::diagnostics::{self, circle_points, nearest_particles, MaterialLoop};
use crate::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use crate::model::h1_lagrangian;

/// Parameters of the 2D filament scene. The paper's Fig 8: `cells = 128`, `per_cell = 2`
/// (65536 particles), cubic B-splines, Q1, `dt = 1e-3`, `alpha = 0.2`, `m = (1, 0)` in a box.
#[derive(Clone, Debug)]
pub struct FilamentScene {
    /// Nodes per axis on $[0, 1)^2$.
    pub cells: usize,
    /// Particles per cell per axis.
    pub per_cell: usize,
    /// H¹ length scale.
    pub alpha: f64,
    /// Time step.
    pub dt: f64,
    /// Steps.
    pub steps: usize,
    /// Diagnostics every this many steps.
    pub every: usize,
    /// Initial momentum profile.
    pub profile: MomentumProfile<2>,
    /// Kelvin loop: circle centre, radius, points (through the nearest lattice particles).
    pub loop_circle: ([f64; 2], f64, usize),
    /// Scheme.
    pub scheme: Scheme,
    /// Solver.
    pub solver: SolverParams,
}

impl FilamentScene {
    /// The Fig 8 scene: top hat $m = (1, 0)$ on $0.3 < x < 0.5$, $0.3 < y < 0.7$
    /// (the paper does not give the box); Kelvin loop of radius 0.1 about $(0.4, 0.7)$,
    /// straddling the top edge of the patch so that its circulation is not zero ($\approx 0.2$).
    pub fn fig8() -> Self {
        Self {
            cells: 128,
            per_cell: 2,
            alpha: 0.2,
            dt: 1e-3,
            steps: 1500,
            every: 50,
            profile: MomentumProfile::TopHat { lo: [0.3, 0.3], hi: [0.5, 0.7], value: [1.0, 0.0] },
            loop_circle: ([0.4, 0.7], 0.1, 200),
            scheme: Scheme::symplectic_euler_a(),
            solver: SolverParams::default(),
        }
    }
}

/// Measurements of a filament run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilamentReport {
    /// Particles.
    pub particles: usize,
    /// Times of the samples.
    pub t: Vec<f64>,
    /// $\max_k |u_k|$ per sample.
    pub max_u: Vec<f64>,
    /// $\max_k |b_k| / (h_1 h_2)$ per sample: peak grid momentum density (momentum
    /// concentrating on filaments of width $\sim h$ makes it grow).
    pub max_m: Vec<f64>,
    /// $\max_k |\nabla u|$ per sample (filament sharpness).
    pub max_grad_u: Vec<f64>,
    /// Relative energy error $|H - H_0|/H_0$ per sample.
    pub energy_error: Vec<f64>,
    /// $\max_\beta |P_\beta J_\beta - P^0_\beta| / \max_\beta |P^0_\beta|$ per sample.
    pub pj_error: Vec<f64>,
    /// $|I - I_0| / \text{scale}$ of the loop circulation per sample.
    pub circulation_error: Vec<f64>,
    /// Initial circulation.
    pub circulation0: f64,
    /// Loop particles.
    pub loop_len: usize,
    /// Wall-clock seconds per step.
    pub seconds_per_step: f64,
    /// Nonlinear iterations in total.
    pub iterations: usize,
}

/// Run the scene, returning the diagnostics and the final state.
pub fn filament_2d(scene: &FilamentScene) -> Result<(FilamentReport, ParticleState<2>), RunError> {
    scene.solver.validate().map_err(|e| RunError::BadParameter { reason: format!("solver.{e}") })?;
    if scene.every == 0 {
        return Err(RunError::BadParameter { reason: "every must be >= 1".into() });
    }
    let grid = Grid::new([scene.cells; 2], [1.0; 2])
        .map_err(|e| RunError::BadParameter { reason: format!("grid: {e}") })?;
    BSplineDistribution::<2, BSpline3>::check_grid(&grid)
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    let q = lattice(&grid, scene.per_cell)?;
    let p = momenta_from_profile(&grid, &q, &scene.profile, particle_volume(&grid, scene.per_cell))?;
    let mut state = ParticleState::<2>::new(q, p).with_deformation();
    let (c, r, count) = scene.loop_circle;
    let pts = circle_points(c, r, count)?;
    let kelvin = MaterialLoop::new(&state, nearest_particles(&state, &pts, grid.length()))?;
    let lag = h1_lagrangian(&grid, scene.alpha)?;
    let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let mut integ = Integrator::new(lag, dist, scene.scheme.clone(), scene.solver.clone())
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;

    let pj0 = diagnostics::p_dot_j(&state)?;
    let pj_scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let circ0 = kelvin.circulation(&state)?;
    let circ_scale = kelvin.circulation_scale(&state)?;
    let e0 = integ.energy(&state).map_err(diagnostics::DiagnosticsError::from)?;
    let mut rep = FilamentReport {
        particles: state.len(),
        circulation0: circ0,
        loop_len: kelvin.len(),
        ..Default::default()
    };
    let record = |integ: &mut Integrator<2, _, _>, state: &ParticleState<2>, rep: &mut FilamentReport| {
        let (b, u) = integ.grid_fields(state).map_err(diagnostics::DiagnosticsError::from)?;
        rep.max_m.push(diagnostics::speed_max(b) / grid.cell_volume());
        rep.max_u.push(diagnostics::speed_max(u));
        rep.max_grad_u.push(diagnostics::max_velocity_gradient(&grid, u));
        let e = integ.energy(state).map_err(diagnostics::DiagnosticsError::from)?;
        rep.energy_error.push(((e - e0) / e0).abs());
        let pj = diagnostics::p_dot_j(state)?;
        let d = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        rep.pj_error.push(d / pj_scale);
        rep.circulation_error.push((kelvin.circulation(state)? - circ0).abs() / circ_scale);
        rep.t.push(state.t());
        Ok::<(), RunError>(())
    };
    record(&mut integ, &state, &mut rep)?;
    let mut stepping = 0.0;
    for s in 1..=scene.steps {
        let t0 = Instant::now();
        let info = integ.step(&mut state, scene.dt)?;
        stepping += t0.elapsed().as_secs_f64();
        rep.iterations += info.iterations;
        if s % scene.every == 0 || s == scene.steps {
            record(&mut integ, &state, &mut rep)?;
        }
    }
    rep.seconds_per_step = stepping / scene.steps.max(1) as f64;
    Ok((rep, state))
}
