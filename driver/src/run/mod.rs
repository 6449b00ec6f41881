//! The run driver: one generic [`run_typed`] over dimension × basis × the model's
//! Lagrangian, owning the loop, the outputs at their cadence ([`crate::outputs`]),
//! checkpoints and resume, the progress bar and `run.json` ([`crate::progress`]). This file
//! builds a run (grid, integrator, the integrated particles, logs, resume); `live.rs` runs it.

mod live;
mod start_check;

pub use live::run_typed;

use std::fmt::Write as _;
use std::path::PathBuf;

use vpm::prelude::*;

use crate::checkpoint::{self, Checkpoint};
use crate::diag::{self, Loop};
use crate::dispatch::Generic;
use crate::error::{CliError, CliResult};
use crate::index::InputIndex;
use crate::init;
use crate::model::{Configured, DynLagrangian, ModelFor, RunLog};
use crate::output::{self, CsvLog};
use crate::outputs::{diag_header, ModelLog};
use crate::scene::Resolved;

/// Called after every step with (step, total steps); `false` stops the run there, with a
/// checkpoint of that step (`vpm resume` continues it) and a run error saying so.
pub type StepHook = std::sync::Arc<dyn Fn(u64, u64) -> bool + Send + Sync>;

/// How a run is started.
pub struct RunOpts {
    pub out: PathBuf,
    pub quiet: bool,
    pub verbose: bool,
    pub resume: bool,
    pub command_line: Vec<String>,
    pub on_step: Option<StepHook>,
}

/// What a finished run did.
pub struct Summary {
    pub steps_done: u64,
    pub wall_s: f64,
    pub particles_total: usize,
    pub particles_integrated: usize,
    /// |E − E₀| / |E₀| at the last logged row (|E| when E₀ = 0).
    pub energy_drift: f64,
    /// The P·J drift at the last logged row, when it is logged.
    pub pj_drift: Option<f64>,
    /// The largest stage residual of this process's steps.
    pub max_residual: f64,
}

/// Run a resolved scene, dispatching on dimension and basis.
pub fn run(res: &Resolved, opts: &RunOpts) -> CliResult<Summary> {
    struct Run<'a>(&'a Resolved, &'a RunOpts);
    impl Generic for Run<'_> {
        type Output = CliResult<Summary>;
        fn call<const D: usize, K: Basis1d>(self) -> CliResult<Summary>
        where
            dyn Configured: ModelFor<D>,
        {
            run_typed::<D, K>(self.0, self.1)
        }
    }
    res.dispatch(Run(res, opts))?
}

impl Resolved {
    /// The scene's grid.
    pub fn grid<const D: usize>(&self) -> CliResult<Grid<D>> {
        let d = &self.scene.domain;
        let cells: [usize; D] = std::array::from_fn(|a| d.cells[a] as usize);
        let length: [f64; D] = std::array::from_fn(|a| d.length[a]);
        Grid::new(cells, length).map_err(|e| CliError::input(format!("domain: {e}")))
    }
    /// Check `grid` against the support of basis `K` (used by `vpm check` too).
    pub fn check_grid<const D: usize, K: Basis1d>(&self, grid: &Grid<D>) -> CliResult<()> {
        BSplineDistribution::<D, K>::check_grid(grid)
            .map_err(|e| CliError::input(format!("domain.cells = {:?}: {e}", self.scene.domain.cells)))
    }
    /// The scheme (`time.scheme`).
    pub fn scheme(&self) -> CliResult<Scheme> {
        Scheme::by_name(&self.scene.time.scheme).map_err(|e| CliError::input(format!("time.scheme: {e}")))
    }
}

/// The error of a scene in which no particle carries momentum (and no output asks for any).
pub fn nothing_moves() -> CliError {
    CliError::input("every particle has zero momentum: nothing would move (check initial.momentum / p_file)")
}

/// (all particles, integrated particles) of a scene, as `vpm check` reports them; the
/// model is built on the grid too, so that `check` refuses what `run` would.
pub fn particle_counts<const D: usize, K: Basis1d>(res: &Resolved) -> CliResult<(usize, usize)>
where
    dyn Configured: ModelFor<D>,
{
    let (_, mut integ, start) = setup::<D, K>(res)?;
    start_check::initial_energy(res, &mut integ, &start.state)?;
    Ok((start.n_all, start.idx.len()))
}

/// Which particles are integrated: those with momentum, loop members, or all when an
/// output needs every position or particles carry mass. Zero momentum is invariant under
/// every scheme of a Lagrangian without density and adds nothing to the grid momentum, so
/// dropping the others is exact.
pub fn integrated_set<const D: usize>(
    res: &Resolved,
    all: &ParticleState<D>,
    loops: &[Loop<D>],
) -> Vec<usize> {
    let n = all.len();
    if res.needs_all_particles() {
        return (0..n).collect();
    }
    let mut keep: Vec<bool> = (0..n).map(|b| all.p()[b * D..b * D + D].iter().any(|&x| x != 0.0)).collect();
    for lp in loops {
        for &b in &lp.input {
            keep[b] = true;
        }
    }
    (0..n).filter(|&b| keep[b]).collect()
}

/// Scene hash stored in checkpoints: resuming with a different scene is refused.
pub fn scene_hash(res: &Resolved) -> u64 {
    // Without the end (time.steps / time.t_end): `resume --set time.t_end=…` extends a run.
    let mut scene = res.scene.clone();
    scene.time.steps = None;
    scene.time.t_end = None;
    checkpoint::fnv1a(scene.to_toml().as_bytes())
}

/// The hash checkpoints of a vpm before `resume --set` carry: the whole resolved scene.
fn whole_scene_hash(res: &Resolved) -> u64 {
    checkpoint::fnv1a(res.scene.to_toml().as_bytes())
}

/// The integrated particles of a scene, its loops and the P·J sample.
struct Start<const D: usize> {
    state: ParticleState<D>,
    n_all: usize,
    idx: InputIndex,
    loops: Vec<Loop<D>>,
    pj_sample: Vec<usize>,
}

fn start_state<const D: usize>(res: &Resolved, grid: &Grid<D>) -> CliResult<Start<D>> {
    let all = init::build(res, grid)?;
    let n_all = all.len();
    let mut loops = diag::build_loops(res, &all)?;
    let idx = integrated_set(res, &all, &loops);
    if idx.is_empty() {
        return Err(nothing_moves());
    }
    diag::localize(&mut loops, &idx);
    let pick =
        |v: &[f64]| -> Vec<f64> { idx.iter().flat_map(|&b| v[b * D..b * D + D].iter().copied()).collect() };
    let mut state = ParticleState::<D>::new(pick(all.q()), pick(all.p()));
    if let Some(m) = all.m() {
        let m: Vec<f64> = idx.iter().map(|&b| m[b]).collect();
        state = state.with_masses(m).map_err(|e| CliError::input(format!("initial masses: {e}")))?;
    }
    if res.needs_j() {
        state = state.with_deformation();
    }
    // Positions live in the box from the start (input positions may lie outside it); the
    // image counts keep the continuous positions.
    state.wrap(grid.length()).map_err(|e| CliError::input(format!("initial condition: {e}")))?;
    let carriers: Vec<usize> =
        (0..idx.len()).filter(|&b| state.p()[b * D..b * D + D].iter().any(|&x| x != 0.0)).collect();
    let ns = (res.scene.output.pj_sample as usize).min(carriers.len());
    let pj_sample: Vec<usize> = (0..ns).map(|k| carriers[k * carriers.len() / ns.max(1)]).collect();
    let idx = InputIndex::from_vec(idx);
    Ok(Start { state, n_all, idx, loops, pj_sample })
}

/// Growth of max |P| since the start beyond which a solver failure is explained as a
/// collision of particles.
const COLLISION_GROWTH: f64 = 1e3;

/// The largest |x|.
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Why a stage may have become unsolvable: when max |P| has grown by more than
/// [`COLLISION_GROWTH`], particles are colliding. P·J is conserved per particle, so where
/// two fronts of opposite momentum meet (a peakon–antipeakon collision; in 2D often a
/// filament meeting its own periodic image) J → 0 and |P| diverges while u stays bounded;
/// the grid momentum is then a cancellation of particle momenta many orders larger than
/// itself, and no fixed step solves the stage to the tolerance.
fn collision_hint(m0: f64, p: &[f64]) -> String {
    let m = max_abs(p);
    if m0 > 0.0 && m > COLLISION_GROWTH * m0 {
        format!(
            " (max |P| has grown {:.1e}x since t = 0, to {:.1e}: particles are colliding; the momenta of colliding fronts diverge while u stays bounded, so the stage cannot be solved to the tolerance; in a periodic domain a larger domain.length delays a front meeting its own image)",
            m / m0,
            m
        )
    } else {
        String::new()
    }
}

/// The grid, the integrator and the initial particles of a scene.
#[allow(clippy::type_complexity)]
fn setup<const D: usize, K: Basis1d>(
    res: &Resolved,
) -> CliResult<(Grid<D>, Integrator<D, DynLagrangian<D>, BSplineDistribution<D, K>>, Start<D>)>
where
    dyn Configured: ModelFor<D>,
{
    let grid = res.grid::<D>()?;
    res.check_grid::<D, K>(&grid)?;
    let mut lag: DynLagrangian<D> = res.lagrangian(&grid)?;
    let near = match res.scene.discretization.near_field() {
        Some(params) => {
            let kernel = ModelFor::<D>::exact_kernel(res.model.as_ref(), &grid)?;
            let near = vpm::nearfield::NearField::new::<K, _>(&mut lag, kernel, params)
                .map_err(|e| CliError::input(format!("discretization.correction: {e}")))?;
            Some(near)
        }
        None => None,
    };
    let scheme = res.scheme()?;
    let params = res.solver.clone();
    let start = start_state::<D>(res, &grid)?;
    // Counted now: particles from initial.q_file, or only those that carry momentum.
    let what = format!("{} integrated particles", start.idx.len());
    crate::limits::check_memory(res.memory_need(start.idx.len() as f64), &what)?;
    let dist = BSplineDistribution::<D, K>::try_new(grid.clone())
        .map_err(|e| CliError::input(format!("domain.cells: {e}")))?;
    let mut integ = Integrator::new(lag, dist, scheme, params).map_err(|e| CliError::input(e.to_string()))?;
    integ.set_near_field(near);
    Ok((grid, integ, start))
}

/// The logs of a run: created fresh, or reopened at the checkpoint's lengths.
struct Logs<const D: usize> {
    diag: CsvLog,
    pj: Option<CsvLog>,
    model: Vec<ModelLog<D>>,
    energy: Option<CsvLog>,
}

fn open_logs<const D: usize>(
    res: &Resolved,
    dir: &std::path::Path,
    start: &Start<D>,
    resumed: Option<&Checkpoint>,
    model_diags: Vec<Box<dyn RunLog<D>>>,
) -> CliResult<Logs<D>> {
    let pj_header = || {
        let mut h = String::from("step,t");
        for &b in &start.pj_sample {
            for c in 0..D {
                let _ = write!(h, ",pj_{}_{c}", start.idx.get(b));
            }
        }
        h
    };
    let open = |name: &str, header: &str, slot: usize| -> CliResult<CsvLog> {
        match resumed {
            Some(c) => {
                let len = *c.logs.get(slot).ok_or_else(|| {
                    CliError::input(format!("{}: the checkpoint has no length for {name}", dir.display()))
                })?;
                CsvLog::reopen(dir.join(name), len, header, c.step)
            }
            None => CsvLog::create(dir.join(name), header),
        }
    };
    let diag = open("diagnostics.csv", &diag_header(res, D, start.loops.len()), 0)?;
    let pj = if res.diag.pj { Some(open("pj.csv", &pj_header(), 1)?) } else { None };
    let mut model = Vec::new();
    for (k, d) in model_diags.into_iter().enumerate() {
        let header = format!("step,t,{}", d.header());
        model.push(ModelLog { log: open(d.file_name(), &header, 2 + k)?, diag: d });
    }
    let slot = 2 + model.len();
    let energy = if res.has_plot("energy") { Some(open("energy.csv", "step,t,energy", slot)?) } else { None };
    Ok(Logs { diag, pj, model, energy })
}

/// Load the newest checkpoint of `dir` into `state` after checking it belongs to this scene.
/// A checkpoint's clock must be one this run could have written: a step within the scene's,
/// the time exactly step · Δt (as every run keeps it), a finite wall time.
fn check_clock(res: &Resolved, c: &Checkpoint, dir: &std::path::Path) -> CliResult<()> {
    let dt = res.scene.time.dt;
    let why = if c.step > res.steps {
        Some(format!("it is at step {} but the scene has {} steps", c.step, res.steps))
    } else if c.t != c.step as f64 * dt {
        Some(format!(
            "it says t = {} at step {}, where this run's time is step · time.dt = {}",
            crate::outputs::short(c.t),
            c.step,
            crate::outputs::short(c.step as f64 * dt)
        ))
    } else if !(c.wall_s.is_finite() && c.wall_s >= 0.0) {
        Some(format!("its wall time is {}", c.wall_s))
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(w) => Err(CliError::input(format!(
            "{}: the newest checkpoint is inconsistent with its run ({w}); cannot resume from it",
            dir.display()
        ))),
    }
}

fn resume_into<const D: usize>(
    res: &Resolved,
    dir: &std::path::Path,
    start: &mut Start<D>,
) -> CliResult<Checkpoint> {
    let max = checkpoint::max_bytes(start.idx.len(), D, res.scheme()?.stages().len());
    let mut c = checkpoint::load_newest(dir, max)?;
    if c.scene_hash != scene_hash(res) && c.scene_hash != whole_scene_hash(res) {
        return Err(CliError::input(format!(
            "{}: the checkpoint was written for a different scene.toml; cannot resume",
            dir.display()
        )));
    }
    check_clock(res, &c, dir)?;
    let state = &mut start.state;
    let ok = c.dim == D && c.idx == start.idx && c.j.is_some() == state.j().is_some();
    if !ok {
        return Err(CliError::input(format!(
            "{}: the checkpoint's particles do not match the scene's initial condition",
            dir.display()
        )));
    }
    let bad =
        |e: vpm::StateError| CliError::input(format!("{}: the checkpoint's particles: {e}", dir.display()));
    let mut restored =
        ParticleState::<D>::try_new(std::mem::take(&mut c.q), std::mem::take(&mut c.p)).map_err(bad)?;
    if let Some(j) = c.j.take() {
        restored = restored.with_deformation_values(j).map_err(bad)?;
    }
    if let Some(n) = c.images.take() {
        restored = restored.with_images(n).map_err(bad)?;
    }
    if let Some(m) = state.m() {
        restored = restored.with_masses(m.to_vec()).map_err(bad)?;
    }
    *state = restored.at(c.t, c.step);
    output::remove_temporaries(dir);
    for sub in ["snapshots", "final", "checkpoints", "vtk"] {
        output::remove_temporaries(&dir.join(sub));
    }
    output::ensure_subfolders(dir)?;
    Ok(c)
}
