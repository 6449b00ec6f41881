//! The run itself: the outputs due at each step ([`emit`], at the scene's cadence), then
//! the loop of steps from a fresh or resumed start to "finished", or to a failure or an
//! interruption that writes `run.json` (and a checkpoint where the state is sound) first.

use std::path::PathBuf;
use std::time::{Instant, SystemTime};

use vpm::prelude::*;
use vpm::{FluidLagrangian, SolveInfo};

use super::{collision_hint, max_abs, open_logs, resume_into, scene_hash, setup, RunOpts, Start, Summary};
use crate::diag::Loop;
use crate::error::{CliError, CliResult};
use crate::model::{Configured, DynLagrangian, ModelFor, RunLog};
use crate::output::{self, step_tag, write_file};
use crate::outputs::{Fields, Outputs};
use crate::progress::{Progress, RunInfo};
use crate::scene::Resolved;

/// Steps at which the outputs of a run happen besides the regular cadence.
struct Cadence {
    u_plot: Vec<u64>,
    loop_plot: Vec<u64>,
}

impl Cadence {
    fn of(res: &Resolved) -> Self {
        let grid_plots = res.needs_u_plot_snapshots() || res.has_plot("rho") || res.has_plot("density");
        Self {
            u_plot: if grid_plots { res.plot_steps(false) } else { Vec::new() },
            loop_plot: if res.has_plot("loop") || res.has_plot("line-elements") {
                res.plot_steps(true)
            } else {
                Vec::new()
            },
        }
    }
}

/// Every output due at the state's step (after the step is taken, or at the start).
fn emit<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
    res: &Resolved,
    cadence: &Cadence,
    out: &mut Outputs<D>,
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
    info: &SolveInfo,
    (verbose, hash, elapsed): (bool, u64, f64),
) -> CliResult<()> {
    let s = state.step();
    let is_out = s % res.every == 0 || s == res.steps;
    out.energy_row(integ, state)?;
    if is_out {
        out.row(res, integ, state, info)?;
        out.snapshot(res, state, Fields::of(integ))?;
        if res.scene.output.vtk {
            out.vtk(state, Fields::of(integ))?;
        }
        if verbose {
            eprintln!(
                "step {s} t={} iterations={} residual={}",
                crate::outputs::short(state.t()),
                info.iterations,
                crate::outputs::approx(info.residual)
            );
        }
    }
    let fields_current = is_out || out.energy.is_some();
    if cadence.u_plot.binary_search(&s).is_ok() {
        if !fields_current {
            out.fields(integ, state)?;
        }
        let snap = out.dir.join("snapshots");
        if res.needs_u_plot_snapshots() {
            out.write_u(&snap.join(format!("u_{}.npy", step_tag(s))), Fields::of(integ).u)?;
        }
        if res.has_plot("rho") || res.has_plot("density") {
            out.write_rho(&snap.join(format!("rho_{}.npy", step_tag(s))), Fields::of(integ).rho)?;
        }
    }
    if cadence.loop_plot.binary_search(&s).is_ok() {
        out.loop_snapshot(state)?;
    }
    if s == res.steps {
        if !fields_current {
            out.fields(integ, state)?;
        }
        out.final_files(res, state, Fields::of(integ))?;
    }
    if s % res.checkpoint_every == 0 || s == res.steps {
        out.checkpoint(state, integ.guess_history(), hash, elapsed)?;
    }
    Ok(())
}

/// A run between its start and its end: what the stepping loop reads and writes.
struct Live<const D: usize, K: Basis1d> {
    integ: Integrator<D, DynLagrangian<D>, BSplineDistribution<D, K>>,
    state: ParticleState<D>,
    out: Outputs<D>,
    info: RunInfo,
    cadence: Cadence,
    dir: PathBuf,
    hash: u64,
    /// Wall seconds of the runs this one resumes.
    wall_before: f64,
    first_step: u64,
    /// The largest |P| at the start, for the collision hint.
    p0_max: f64,
    t0: Instant,
    progress: Progress,
    /// The largest stage residual of this run's steps (for the summary).
    max_residual: f64,
    /// The folder's manifest records files while the run lives.
    _files: crate::manifest::Tracked,
}

impl<const D: usize, K: Basis1d> Live<D, K> {
    /// Wall seconds of this run and of all its runs.
    fn walls(&self) -> (f64, f64) {
        let wall = self.t0.elapsed().as_secs_f64();
        (wall, self.wall_before + wall)
    }

    /// End the run with `status` in `run.json`, after a checkpoint of the current state if
    /// `checkpoint`; the wall seconds of this run.
    fn stop(&mut self, status: &str, checkpoint: bool) -> CliResult<f64> {
        self.stop_with(status, checkpoint, None)
    }

    /// [`stop`](Self::stop) recording why in `run.json` (`"error"`); returns the error.
    fn fail(&mut self, status: &str, checkpoint: bool, e: CliError) -> CliError {
        match self.stop_with(status, checkpoint, Some(&e.msg)) {
            Ok(_) => e,
            Err(write) => CliError { code: e.code, msg: format!("{}; and {}", e.msg, write.msg) },
        }
    }

    fn stop_with(&mut self, status: &str, checkpoint: bool, error: Option<&str>) -> CliResult<f64> {
        self.progress.finish();
        let (wall, total) = self.walls();
        if checkpoint {
            self.out.checkpoint(&self.state, self.integ.guess_history(), self.hash, total)?;
        }
        self.info.write(&self.dir, status, (self.state.step() - self.first_step, wall, total), error)?;
        Ok(wall)
    }
}

/// The whole run for one dimension and basis.
pub fn run_typed<const D: usize, K: Basis1d>(res: &Resolved, opts: &RunOpts) -> CliResult<Summary>
where
    dyn Configured: ModelFor<D>,
{
    let mut live = begin::<D, K>(res, opts)?;
    while live.state.step() < res.steps {
        step_once(res, opts, &mut live)?;
    }
    let Live { state, progress, .. } = &mut live;
    progress.update(state.step(), state.t(), 0, true);
    let wall = live.stop("finished", false)?;
    let e0 = live.out.e0;
    Ok(Summary {
        steps_done: live.state.step() - live.first_step,
        wall_s: wall,
        particles_total: live.info.particles_total,
        particles_integrated: live.out.idx.len(),
        energy_drift: if e0 != 0.0 {
            (live.out.last_energy - e0).abs() / e0.abs()
        } else {
            live.out.last_energy.abs()
        },
        pj_drift: live.out.last_pj_drift,
        max_residual: live.max_residual,
    })
}

/// Build the run (fresh, or resumed from the newest checkpoint), write `run.json` as
/// "running" and the outputs of the start.
fn begin<const D: usize, K: Basis1d>(res: &Resolved, opts: &RunOpts) -> CliResult<Live<D, K>>
where
    dyn Configured: ModelFor<D>,
{
    let (grid, mut integ, mut start) = setup::<D, K>(res).map_err(|e| res.in_scene(e))?;
    // P₀ is kept only for the P·J drift (J₀ = I); the collision hint needs its largest entry.
    let p0 = if res.diag.pj { start.state.p().to_vec() } else { Vec::new() };
    let p0_max = max_abs(start.state.p());
    let nodes = grid.nodes();
    let dir = opts.out.clone();
    let hash = scene_hash(res);
    let model_diags: Vec<Box<dyn RunLog<D>>> = res
        .diag
        .model
        .iter()
        .map(|name| ModelFor::<D>::log(res.model.as_ref(), name, res))
        .collect::<CliResult<_>>()?;
    // The initial energy, for the energy guard (before a resume replaces the state).
    let e0 =
        super::start_check::initial_energy(res, &mut integ, &start.state).map_err(|e| res.in_scene(e))?;
    let started = SystemTime::now();
    // Every file written from here on is listed in the folder's manifest.
    let (resumed, files) = if opts.resume {
        let files = crate::manifest::Tracked::new(&dir)?;
        let c = resume_into(res, &dir, &mut start)?;
        // The scene as resumed (its end moved by `resume --set`, else unchanged).
        write_file(&dir.join("scene.toml"), res.scene.to_toml().as_bytes())?;
        (Some(c), files)
    } else {
        let files = output::prepare_dir(&dir)?;
        write_file(&dir.join("scene.toml"), res.scene.to_toml().as_bytes())?;
        (None, files)
    };
    let logs = open_logs(res, &dir, &start, resumed.as_ref(), model_diags)?;
    let wall_before = resumed.as_ref().map_or(0.0, |c| c.wall_s);
    let info = RunInfo {
        command_line: opts.command_line.clone(),
        start: started,
        resumed_from: resumed.as_ref().map(|c| c.step),
        particles_total: start.n_all,
        particles_integrated: start.idx.len(),
        nodes,
        steps: res.steps,
    };
    info.write(&dir, "running", (0, 0.0, wall_before), None)?;
    write_loops(&dir, &start.loops)?;

    let Start { state, n_all, idx, loops, pj_sample } = start;
    let all_integrated = idx.len() == n_all;
    let mut out = Outputs::<D> {
        dir: dir.clone(),
        grid,
        diag: logs.diag,
        pj: logs.pj,
        model_logs: logs.model,
        energy: logs.energy,
        loops,
        idx,
        all_integrated,
        p0,
        e0,
        pj_sample,
        loop_q: Vec::new(),
        loop_dx: Vec::new(),
        vtk_steps: Vec::new(),
        last_energy: e0,
        last_pj_drift: None,
    };
    if res.scene.output.vtk {
        // Rebuild the time-series index up to the resume point.
        let mut s = 0;
        while s < state.step() {
            out.vtk_steps.push((s, s as f64 * res.scene.time.dt));
            s += res.every;
        }
    }
    let cadence = Cadence::of(res);
    let t0 = Instant::now();
    match resumed {
        Some(c) => integ.set_guess_history(c.guess),
        None => emit(
            res,
            &cadence,
            &mut out,
            &mut integ,
            &state,
            &SolveInfo::default(),
            (opts.verbose, hash, 0.0),
        )?,
    }
    let progress = Progress::new(res.steps, state.step(), opts.quiet);
    let first_step = state.step();
    Ok(Live {
        integ,
        state,
        out,
        info,
        cadence,
        dir,
        hash,
        wall_before,
        first_step,
        p0_max,
        t0,
        progress,
        max_residual: 0.0,
        _files: files,
    })
}

/// One step and the outputs due after it. A failure (of the solver, of the state, of an
/// output) or an interruption ends the run with `run.json` saying so and, where the state
/// is sound, a checkpoint of it.
fn step_once<const D: usize, K: Basis1d>(
    res: &Resolved,
    opts: &RunOpts,
    live: &mut Live<D, K>,
) -> CliResult<()> {
    let dt = res.scene.time.dt;
    let step_info = match live.integ.step(&mut live.state, dt) {
        Ok(i) => i,
        Err(e) => {
            let e = CliError::run(format!(
                "solver failure at {e}{}; diagnostics are flushed and a checkpoint of step {} is in {}",
                collision_hint(live.p0_max, live.state.p()),
                live.state.step(),
                live.dir.join("checkpoints").display()
            ));
            return Err(live.fail("failed", true, e));
        }
    };
    // Keep positions in the box; a step that made the solution non-finite is a failure
    // (the last checkpoint, of a finite state, is kept).
    if let Err(e) = live.state.wrap(live.out.grid.length()) {
        let e = CliError::run(format!(
            "step {} (t = {}): {e}; diagnostics are flushed and the last checkpoint (of a finite state) is in {}",
            live.state.step() - 1,
            crate::outputs::short(live.state.t() - dt),
            live.dir.join("checkpoints").display()
        ));
        return Err(live.fail("failed", false, e));
    }
    let elapsed = live.walls().1;
    let Live { integ, state, out, cadence, hash, .. } = &mut *live;
    if let Err(e) = emit(res, cadence, out, integ, state, &step_info, (opts.verbose, *hash, elapsed)) {
        return Err(live.fail("failed", false, e));
    }
    live.max_residual = live.max_residual.max(step_info.residual);
    live.progress.update(live.state.step(), live.state.t(), step_info.iterations, false);
    let signal = crate::signals::received();
    if signal.is_some() || opts.on_step.as_ref().is_some_and(|h| !h(live.state.step(), res.steps)) {
        let msg = format!(
            "interrupted{} at step {} (t = {}); a checkpoint of step {} is in {} (vpm resume continues)",
            signal.map_or(String::new(), |s| format!(" by {}", crate::signals::name(s))),
            live.state.step(),
            crate::outputs::short(live.state.t()),
            live.state.step(),
            live.dir.join("checkpoints").display()
        );
        let e = match signal {
            Some(s) => CliError { code: 128 + s, msg },
            None => CliError::run(msg),
        };
        return Err(live.fail("interrupted", true, e));
    }
    Ok(())
}

fn write_loops<const D: usize>(dir: &std::path::Path, loops: &[Loop<D>]) -> CliResult<()> {
    if loops.is_empty() {
        return Ok(());
    }
    let lj: Vec<serde_json::Value> = loops
        .iter()
        .map(|l| serde_json::json!({ "particles": l.input, "dx0": l.path.dx0.concat() }))
        .collect();
    write_file(&dir.join("loops.json"), serde_json::to_string(&lj).expect("json").as_bytes())
}
