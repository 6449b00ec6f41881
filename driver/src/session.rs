//! A run of a resolved scene into its folder, as `vpm run`, `vpm resume`, each run of a
//! sweep and the Python package's `run_scene` do it: the folder opened and locked, the time
//! loop ([`crate::run`]), the plots, the summary line.

use std::path::{Path, PathBuf};

use crate::error::CliResult;
use crate::program::Program;
use crate::run::{RunOpts, StepHook};
use crate::scene::Resolved;

/// Run (or resume) a resolved scene into `out`, then render its plots.
pub fn run_resolved(
    res: &Resolved,
    out: PathBuf,
    quiet: bool,
    verbose: bool,
    resume: bool,
    program: Program,
) -> CliResult<()> {
    run_resolved_with(res, out, (quiet, verbose, resume), program, None)
}

/// [`run_resolved`] with `(quiet, verbose, resume)` and a hook called after every step
/// ([`StepHook`]: the Python package's progress bar and Ctrl-C).
pub fn run_resolved_with(
    res: &Resolved,
    out: PathBuf,
    (quiet, verbose, resume): (bool, bool, bool),
    program: Program,
    on_step: Option<StepHook>,
) -> CliResult<()> {
    let _lock = crate::kit::open_run_folder(&out, if resume { "resume" } else { "run" })?;
    let command_line = std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect();
    let opts = RunOpts { out: out.clone(), quiet, verbose, resume, command_line, on_step };
    let s = crate::run::run(res, &opts)?;
    if !res.plots.is_empty() {
        render_plots(&out, &[], program)?;
    }
    if !quiet && resume && s.steps_done == 0 {
        // Nothing was left to integrate: the final outputs were written anew from the last
        // checkpoint.
        println!(
            "{}: the run was already finished (step {} of {}, t = {}); its final outputs are written from its last checkpoint",
            out.display(),
            res.steps,
            res.steps,
            crate::outputs::short(res.t_end())
        );
    } else if !quiet {
        use crate::outputs::approx;
        println!(
            "{} steps in {} s ({} steps/s), {} of {} particles integrated; relative energy drift {}{}, largest stage residual {} (solver.tol {}); results in {}",
            s.steps_done,
            approx(s.wall_s),
            approx(if s.wall_s > 0.0 { s.steps_done as f64 / s.wall_s } else { 0.0 }),
            s.particles_integrated,
            s.particles_total,
            approx(s.energy_drift),
            s.pj_drift.map_or(String::new(), |d| format!(", P·J drift {}", approx(d))),
            approx(s.max_residual),
            crate::outputs::short(res.solver.tol),
            out.display()
        );
    }
    Ok(())
}

/// Render the plots of run folder `dir`, with `set`'s plot keys changed (a build without the
/// `plot` feature has none and says so).
pub fn render_plots(dir: &Path, set: &[String], program: Program) -> CliResult<Vec<PathBuf>> {
    #[cfg(feature = "plot")]
    {
        let _files = crate::manifest::Tracked::new(dir)?;
        crate::plot::render(dir, set, program)
    }
    #[cfg(not(feature = "plot"))]
    {
        let _ = (dir, set, program);
        Err(crate::error::CliError::input(
            "this vpm was built without plots (cargo feature `plot` of vpm-driver)",
        ))
    }
}
