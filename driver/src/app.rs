//! The `vpm` command line: `run`, `match`, `check`, `list`, `resume`, `plot`, `sweep`, and a demo
//! when called without arguments.

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use crate::error::{CliError, CliResult};
use crate::lock::FolderLock;
use crate::model::Models;
use crate::run::{self as driver, RunOpts, StepHook};
use crate::scene::{self, Resolved};
use crate::{plot, sweep};

/// The demo scene, built into the binary (also in `scenes/demo.toml`).
const DEMO: &str = include_str!("../../scenes/demo.toml");

#[derive(Parser, Debug)]
#[command(
    name = "vpm",
    version,
    about = "Variational particle-mesh integrators (Cotter & Holm): EPDiff, shallow water and other particle-mesh Lagrangians",
    long_about = "Variational particle-mesh integrators (Cotter & Holm): EPDiff, shallow water and other particle-mesh Lagrangians.\n\
                  Without a command, runs the demo scene into runs/demo."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder (default: output.dir, else runs/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene key: --set domain.cells=[256] (TOML value syntax; repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Print one line per output step.
        #[arg(long, short)]
        verbose: bool,
    },
    /// Match a template to a target by geodesic shooting: the scene's [matching] section
    /// (template_file, target_file, kind, sigma, max_iter, gtol, initial_p_file).
    Match {
        /// Scene file (TOML) with a [matching] section.
        scene: PathBuf,
        /// Output folder (default: output.dir, else runs/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene key: --set matching.sigma=0.05 (TOML value syntax; repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a scene and print it resolved, with a cost estimate.
    Check {
        scene: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List models (with their keys), schemes, solvers, bases, profiles, fields, diagnostics and plots.
    List,
    /// Continue a run from its newest checkpoint to the scene's end.
    Resume {
        dir: PathBuf,
        #[arg(long, short)]
        quiet: bool,
        #[arg(long, short)]
        verbose: bool,
    },
    /// Render the plots of a finished run.
    Plot { dir: PathBuf },
    /// Run the scene's [sweep]: one run per value of the swept keys, a table of the result,
    /// its error and the fitted order, and a log-log plot.
    Sweep {
        scene: PathBuf,
        /// Output folder (default: runs/<scene name>-sweep).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

/// Entry point of a program with `models` registered; returns the exit status.
pub fn main(models: Models) -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match dispatch(cli, models) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.code
        }
    }
}

fn command_line() -> Vec<String> {
    std::env::args().collect()
}

fn stem(scene: &Path) -> String {
    scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into())
}

fn default_out(res: &Resolved, scene: &Path) -> PathBuf {
    match &res.scene.output.dir {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from("runs").join(stem(scene)),
    }
}

fn dispatch(cli: Cli, models: Models) -> CliResult<()> {
    match cli.command {
        None => demo(models),
        Some(Command::Run { scene, out, set, quiet, verbose }) => {
            let res = scene::load(&scene, &set, models)?;
            if res.scene.matching.is_some() && !scene::has_initial(&res.scene.initial) {
                return Err(CliError::input(format!(
                    "scene file {}: a matching scene ([matching], no [initial]): run it with `vpm match`",
                    scene.display()
                )));
            }
            let out = out.unwrap_or_else(|| default_out(&res, &scene));
            run_resolved(&res, out, quiet, verbose, false, models)
        }
        Some(Command::Match { scene, out, set, quiet }) => {
            let res = scene::load(&scene, &set, models)?;
            if res.scene.matching.is_none() {
                return Err(CliError::input(format!(
                    "scene file {}: no [matching] section; vpm match needs matching.template_file, matching.target_file and matching.sigma",
                    scene.display()
                )));
            }
            let out = out.unwrap_or_else(|| default_out(&res, &scene));
            crate::matching::match_resolved(&res, out, quiet).map(|_| ())
        }
        Some(Command::Check { scene, set }) => crate::list::check(&scene, &set, models),
        Some(Command::List) => {
            crate::list::list(models);
            Ok(())
        }
        Some(Command::Resume { dir, quiet, verbose }) => {
            let sp = dir.join("scene.toml");
            if !crate::output::is_run_folder(&dir) || !sp.exists() {
                return Err(CliError::input(format!(
                    "{}: not a vpm run folder (no run.json and scene.toml written by vpm)",
                    dir.display()
                )));
            }
            let res = scene::load(&sp, &[], models)?;
            if dir.join("matching.csv").exists() && res.scene.matching.is_some() {
                return Err(CliError::input(format!(
                    "{}: a vpm match folder; a match has no checkpoints to resume (run vpm match again)",
                    dir.display()
                )));
            }
            run_resolved(&res, dir, quiet, verbose, true, models)
        }
        Some(Command::Plot { dir }) => {
            if !dir.is_dir() {
                return Err(CliError::input(format!(
                    "{}: not a vpm run folder (no such folder)",
                    dir.display()
                )));
            }
            let _lock = FolderLock::acquire(&dir, "plot")?;
            for p in plot::render(&dir, models)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Some(Command::Sweep { scene, out, set }) => {
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-sweep", stem(&scene))));
            sweep::run(&scene, &set, &out, models)
        }
    }
}

/// Run (or resume) a resolved scene into `out`, then render its plots.
pub fn run_resolved(
    res: &Resolved,
    out: PathBuf,
    quiet: bool,
    verbose: bool,
    resume: bool,
    models: Models,
) -> CliResult<()> {
    run_resolved_with(res, out, (quiet, verbose, resume), models, None)
}

/// [`run_resolved`] with `(quiet, verbose, resume)` and a hook called after every step
/// ([`StepHook`]: the Python package's progress bar and Ctrl-C).
pub fn run_resolved_with(
    res: &Resolved,
    out: PathBuf,
    (quiet, verbose, resume): (bool, bool, bool),
    models: Models,
    on_step: Option<StepHook>,
) -> CliResult<()> {
    if out.exists() && !out.is_dir() {
        return Err(CliError::input(format!("output folder {}: exists and is not a folder", out.display())));
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", out.display())))?;
    let _lock = FolderLock::acquire(&out, if resume { "resume" } else { "run" })?;
    let opts = RunOpts { out: out.clone(), quiet, verbose, resume, command_line: command_line(), on_step };
    let s = driver::run(res, &opts)?;
    if !res.plots.is_empty() {
        plot::render(&out, models)?;
    }
    if !quiet {
        println!(
            "{} steps in {:.2} s ({:.1} steps/s), {} of {} particles integrated; results in {}",
            s.steps_done,
            s.wall_s,
            if s.wall_s > 0.0 { s.steps_done as f64 / s.wall_s } else { 0.0 },
            s.particles_integrated,
            s.particles_total,
            out.display()
        );
    }
    Ok(())
}

fn demo(models: Models) -> CliResult<()> {
    let table: toml::Table = DEMO.parse().map_err(|e| CliError::input(format!("demo scene: {e}")))?;
    let sc = scene::from_table(table, "demo scene")?;
    let res = sc.resolve(Path::new("."), models)?;
    let out = PathBuf::from("runs").join("demo");
    println!("vpm: running the demo scene (scenes/demo.toml) — see `vpm --help` for the commands");
    run_resolved(&res, out.clone(), false, false, false, models)?;
    println!("plots: {}", out.join("plots").display());
    Ok(())
}
