//! The `vpm` command line: `run`, `check`, `list`, `resume`, `plot`, `sweep`, the plugin
//! commands of the [`Program`] (`vpm match`), and a demo when called without arguments.

use std::path::{Path, PathBuf};

use clap::{value_parser, Arg, ArgAction, ArgMatches, CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::error::{CliError, CliResult};
use crate::lock::FolderLock;
use crate::program::{Command as PluginCommand, CommandOpts, Program};
use crate::scene::{self, Resolved};
use crate::session::{render_plots, run_resolved};
use crate::sweep;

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
    /// Validate a scene and print it resolved, with a cost estimate.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key, as for `run` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List models (with their keys), schemes, solvers, bases, profiles, fields, diagnostics and plots.
    List,
    /// Continue a run from its newest checkpoint to the scene's end.
    Resume {
        /// The run folder to continue (its scene.toml and newest checkpoint).
        dir: PathBuf,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Print one line per output step.
        #[arg(long, short)]
        verbose: bool,
        /// Extend the run: `--set time.t_end=VALUE` or `--set time.steps=N` (no other key);
        /// a finished run continues from its newest checkpoint to the new end.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Render the plots of a finished run.
    Plot {
        /// The run folder (its scene.toml says which plots; they go to DIR/plots).
        dir: PathBuf,
        /// Plot otherwise: `--set output.plot_times=[…]` (times the run has snapshots of),
        /// `--set output.plots=[…]`, `--set output.map_scale=per-panel` (no other key; the
        /// run's scene.toml stays as it is).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run the scene's [sweep]: one run per value of the swept keys, a table of the result,
    /// its error and the fitted order, and a log-log plot.
    Sweep {
        /// Scene file (TOML) with a [sweep] section.
        scene: PathBuf,
        /// Output folder (default: runs/<scene name>-sweep).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key of the scene before the sweep varies it (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

/// The scene of run folder `sp`'s run, its end moved by `set` (`time.t_end` or `time.steps`
/// only; the one replaces the other). A new end before the old one is refused: resume
/// extends a run.
fn load_extended(sp: &Path, set: &[String], program: Program) -> CliResult<Resolved> {
    let before = scene::load(sp, &[], program)?;
    if set.is_empty() {
        return Ok(before);
    }
    let mut table = scene::read_table(sp)?;
    for o in set {
        let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k).trim();
        let other = match key {
            "time.t_end" => "steps",
            "time.steps" => "t_end",
            _ => {
                return Err(CliError::input(format!(
                    "resume --set {o}: only time.t_end or time.steps can change when a run is resumed (to extend it); start a new run to change {key}"
                )))
            }
        };
        if let Some(toml::Value::Table(time)) = table.get_mut("time") {
            time.remove(other);
        }
        scene::apply_override(&mut table, o)?;
    }
    let origin = format!("scene file {}", sp.display());
    let base = sp.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut res = scene::from_table(table, &origin, program)?
        .resolve(&base, program)
        .map_err(|e| CliError::input(format!("{origin}: {}", e.msg)))?;
    res.origin = origin;
    if res.steps < before.steps {
        return Err(CliError::input(format!(
            "resume --set: the new end is step {} (t = {}), before the run's end at step {}; resume extends a run, it cannot shorten it",
            res.steps,
            crate::outputs::short(res.t_end()),
            before.steps
        )));
    }
    Ok(res)
}

/// Entry point of a program: its built-in commands plus `program`'s plugin commands;
/// returns the exit status.
pub fn main(program: Program) -> i32 {
    if let Err(e) = crate::signals::install() {
        eprintln!("warning: cannot install the SIGINT/SIGTERM handlers ({e}): a signal ends vpm without a checkpoint");
    }
    let cli = program.commands.iter().fold(Cli::command(), |cli, c| cli.subcommand(scene_command(*c)));
    let matches = match cli.try_get_matches() {
        Ok(m) => m,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let plugin = matches.subcommand().and_then(|(name, sub)| Some((program.command(name)?, sub)));
    let result = match plugin {
        Some((command, sub)) => run_command(command, sub, program),
        None => match Cli::from_arg_matches(&matches) {
            Ok(cli) => dispatch(cli, program),
            Err(e) => {
                let _ = e.print();
                return 2;
            }
        },
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.code
        }
    }
}

/// The command line of a plugin command: `NAME SCENE [--out DIR] [--set KEY=VALUE]... [--quiet]`.
fn scene_command(c: &dyn PluginCommand) -> clap::Command {
    clap::Command::new(c.name())
        .about(c.about())
        .arg(
            Arg::new("scene")
                .required(true)
                .value_parser(value_parser!(PathBuf))
                .help(format!("Scene file (TOML) with a [{}] section.", c.section())),
        )
        .arg(
            Arg::new("out")
                .long("out")
                .value_parser(value_parser!(PathBuf))
                .help("Output folder (default: output.dir, else runs/<scene name>)."),
        )
        .arg(Arg::new("set").long("set").value_name("KEY=VALUE").action(ArgAction::Append).help(format!(
            "Override a scene key: --set {}.<key>=VALUE (TOML value syntax; repeatable).",
            c.section()
        )))
        .arg(
            Arg::new("quiet")
                .long("quiet")
                .short('q')
                .action(ArgAction::SetTrue)
                .help("No progress bar and no summary."),
        )
}

/// `vpm NAME SCENE ...` of a plugin command.
fn run_command(command: &dyn PluginCommand, m: &ArgMatches, program: Program) -> CliResult<()> {
    let scene: &PathBuf = m.get_one("scene").expect("required");
    let set: Vec<String> = m.get_many::<String>("set").map(|v| v.cloned().collect()).unwrap_or_default();
    let res = scene::load(scene, &set, program)?;
    if !res.scene.sections.contains_key(command.section()) {
        return Err(CliError::input(format!(
            "scene file {}: no [{}] section; vpm {} needs one (see vpm list for its keys)",
            scene.display(),
            command.section(),
            command.name()
        )));
    }
    let out = m.get_one::<PathBuf>("out").cloned().unwrap_or_else(|| default_out(&res, scene));
    command.run(&res, out, CommandOpts { quiet: m.get_flag("quiet"), on_iter: None })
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

fn dispatch(cli: Cli, program: Program) -> CliResult<()> {
    match cli.command {
        None => demo(program),
        Some(Command::Run { scene, out, set, quiet, verbose }) => {
            let res = scene::load(&scene, &set, program)?;
            if let Some(c) = program.command_of(&res).filter(|_| !scene::has_initial(&res.scene.initial)) {
                return Err(CliError::input(format!(
                    "scene file {}: a scene of vpm {} ([{}], no [initial]): run it with `vpm {}`",
                    scene.display(),
                    c.name(),
                    c.section(),
                    c.name()
                )));
            }
            let out = out.unwrap_or_else(|| default_out(&res, &scene));
            run_resolved(&res, out, quiet, verbose, false, program)
        }
        Some(Command::Check { scene, set }) => crate::list::check(&scene, &set, program),
        Some(Command::List) => {
            crate::list::list(program);
            Ok(())
        }
        Some(Command::Resume { dir, quiet, verbose, set }) => {
            let sp = dir.join("scene.toml");
            if !crate::output::is_run_folder(&dir) || !sp.exists() {
                return Err(CliError::input(format!(
                    "{}: not a vpm run folder (no run.json and scene.toml written by vpm)",
                    dir.display()
                )));
            }
            let res = load_extended(&sp, &set, program)?;
            if let Some(c) = program.folder_owner(&dir, &res) {
                return Err(CliError::input(format!(
                    "{}: a vpm {} folder; it has no checkpoints to resume (run vpm {} again)",
                    dir.display(),
                    c.name(),
                    c.name()
                )));
            }
            run_resolved(&res, dir, quiet, verbose, true, program)
        }
        Some(Command::Plot { dir, set }) => {
            if !dir.is_dir() {
                return Err(CliError::input(format!(
                    "{}: not a vpm run folder (no such folder)",
                    dir.display()
                )));
            }
            let _lock = FolderLock::acquire(&dir, "plot")?;
            for p in render_plots(&dir, &set, program)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Some(Command::Sweep { scene, out, set }) => {
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-sweep", stem(&scene))));
            sweep::run(&scene, &set, &out, program)
        }
    }
}

fn demo(program: Program) -> CliResult<()> {
    let table: toml::Table = DEMO.parse().map_err(|e| CliError::input(format!("demo scene: {e}")))?;
    let sc = scene::from_table(table, "demo scene", program)?;
    let res = sc.resolve(Path::new("."), program)?;
    let out = PathBuf::from("runs").join("demo");
    println!("vpm: running the demo scene (scenes/demo.toml) — see `vpm --help` for the commands");
    run_resolved(&res, out.clone(), false, false, false, program)?;
    println!("plots: {}", out.join("plots").display());
    Ok(())
}
