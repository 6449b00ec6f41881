//! The `vpm` command-line program: `run`, `check`, `list`, `resume`, `plot`, and a demo
//! when called without arguments.

mod checkpoint;
mod diag;
mod driver;
mod error;
mod init;
mod limits;
mod npy;
mod output;
mod plot;
mod scene;
mod vtk;

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

pub use error::{CliError, CliResult};
use scene::Resolved;

/// The demo scene, built into the binary (also in `scenes/demo.toml`).
const DEMO: &str = include_str!("../../../../scenes/demo.toml");

#[derive(Parser, Debug)]
#[command(
    name = "vpm",
    version,
    about = "Variational particle-mesh integrators for EPDiff (Cotter & Holm)",
    long_about = "Variational particle-mesh integrators for EPDiff (Cotter & Holm).\n\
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
        scene: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List schemes, solvers, bases, profiles, fields, diagnostics and plots.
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
}

/// Check a scheme name (used by scene validation).
pub fn check_scheme(name: &str) -> CliResult<()> {
    if vpm::Scheme::by_name(name).is_ok() {
        return Ok(());
    }
    Err(CliError::input(format!(
        "time.scheme = {name:?}: unknown scheme{}; allowed: {}",
        error::suggestion(name, vpm::Scheme::NAMES.iter().copied()),
        vpm::Scheme::NAMES.join(", ")
    )))
}

/// Entry point; returns the exit status.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match dispatch(cli) {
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

fn default_out(res: &Resolved, scene: &Path) -> PathBuf {
    if let Some(d) = &res.scene.output.dir {
        return PathBuf::from(d);
    }
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    PathBuf::from("runs").join(stem)
}

fn dispatch(cli: Cli) -> CliResult<()> {
    match cli.command {
        None => demo(),
        Some(Command::Run { scene, out, set, quiet, verbose }) => {
            let res = scene::load(&scene, &set)?;
            let out = out.unwrap_or_else(|| default_out(&res, &scene));
            run_resolved(&res, out, quiet, verbose, false)
        }
        Some(Command::Check { scene, set }) => check(&scene, &set),
        Some(Command::List) => {
            list();
            Ok(())
        }
        Some(Command::Resume { dir, quiet, verbose }) => {
            let sp = dir.join("scene.toml");
            if !sp.exists() {
                return Err(CliError::input(format!(
                    "{}: not a vpm run folder (no scene.toml)",
                    dir.display()
                )));
            }
            let res = scene::load(&sp, &[])?;
            run_resolved(&res, dir, quiet, verbose, true)
        }
        Some(Command::Plot { dir }) => {
            for p in plot::render(&dir)? {
                println!("{}", p.display());
            }
            Ok(())
        }
    }
}

fn run_resolved(res: &Resolved, out: PathBuf, quiet: bool, verbose: bool, resume: bool) -> CliResult<()> {
    let opts = driver::RunOpts { out: out.clone(), quiet, verbose, resume, command_line: command_line() };
    let s = driver::run(res, &opts)?;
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

fn demo() -> CliResult<()> {
    let table: toml::Table = DEMO.parse().map_err(|e| CliError::input(format!("demo scene: {e}")))?;
    let sc = scene::from_table(table, "demo scene")?;
    let res = sc.resolve(Path::new("."))?;
    let out = PathBuf::from("runs").join("demo");
    println!("vpm: running the demo scene (scenes/demo.toml) — see `vpm --help` for the commands");
    run_resolved(&res, out.clone(), false, false, false)?;
    println!("plots: {}", out.join("plots").display());
    Ok(())
}

fn human_bytes(b: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b;
    let mut i = 0;
    while v >= 1024.0 && i < units.len() - 1 {
        v /= 1024.0;
        i += 1;
    }
    format!("{v:.1} {}", units[i])
}

fn check(path: &Path, set: &[String]) -> CliResult<()> {
    let res = scene::load(path, set)?;
    driver::check_grid(&res)?;
    let d = res.dim;
    let (n_all, active) = match d {
        1 => driver::particle_counts::<1>(&res)?,
        _ => driver::particle_counts::<2>(&res)?,
    };
    if active == 0 {
        return Err(driver::nothing_moves());
    }
    let nodes: usize = res.scene.domain.cells.iter().map(|&c| c as usize).product();
    let j = res.needs_j();
    let per_particle = 8.0 * (12 * d + if j { 3 * d * d } else { 0 } + 4 * d * d) as f64;
    let mem = active as f64 * per_particle + nodes as f64 * 8.0 * (14 * d) as f64;
    let outputs = res.steps / res.every + 1;
    let f = res.fields;
    let snap_bytes = outputs as f64
        * 8.0
        * ((usize::from(f.q) + usize::from(f.p)) * active * d
            + usize::from(f.u) * nodes * d
            + usize::from(f.j) * active * d * d) as f64;
    print!("{}", res.scene.to_toml());
    println!();
    println!("# cost estimate");
    println!("# dimension       {d}");
    println!("# particles       {} ({} integrated{})", n_all, active, if j { ", with J" } else { "" });
    println!("# grid nodes      {nodes}");
    println!("# steps           {} (t_end = {})", res.steps, res.t_end());
    println!(
        "# output rows     {outputs} (every {} steps), checkpoints every {}",
        res.every, res.checkpoint_every
    );
    println!("# memory          ~{}", human_bytes(mem));
    println!("# snapshot disk   ~{}", human_bytes(snap_bytes));
    println!("# particle-steps  {:.3e}", active as f64 * res.steps as f64);
    Ok(())
}

fn list() {
    use vpm::{Predictor, Scheme, SolverKind};
    println!("schemes:");
    for n in Scheme::NAMES {
        let s = Scheme::by_name(n).expect("listed scheme");
        println!("  {n:<22} {}", s.describe());
    }
    println!("solvers:");
    for k in SolverKind::ALL {
        println!("  {:<22} {}", k.name(), k.describe());
    }
    println!("predictors (solver.predictor: each stage's starting guess):");
    for k in Predictor::ALL {
        println!("  {:<22} {}", k.name(), k.describe());
    }
    println!("bases:");
    for (i, b) in scene::BASES.iter().enumerate() {
        println!("  {b:<22} B-spline of degree {}, {} nodes per axis", i + 1, i + 2);
    }
    println!("finite elements:");
    println!("  {:<22} P1 hats (1D), Q1 bilinear (2D): H = M + alpha^2 K", "p1");
    println!("models:");
    println!("  {:<22} EPDiff with the H1 metric, L = 1/2 |u|^2 + alpha^2/2 |grad u|^2", "epdiff-h1");
    println!("particle layouts:");
    println!("  {:<22} particles.per_axis on a regular lattice (offset in the cell)", "lattice");
    println!("  {:<22} lattice plus uniform jitter (particles.jitter, particles.seed)", "jittered");
    println!("initial-condition profiles ([[initial.momentum]], m(x), P = m(Q) * volume):");
    println!("  {:<22} amplitude * sech^2(|x - center| / width)", "sech2");
    println!("  {:<22} amplitude * exp(-|x - center|^2 / (2 width^2))", "gaussian");
    println!("  {:<22} amplitude inside lower < x < upper", "tophat");
    println!("  {:<22} amplitude everywhere", "constant");
    println!("  {:<22} [[initial.peakons]]: one particle at position with momentum (or 1D height c, P = 2 alpha c)", "peakons");
    println!("  {:<22} initial.q_file / initial.p_file: NPY float64 arrays of shape (n_p, d)", "files");
    println!("fields (output.fields, snapshots/*.npy):");
    println!("  {:<22} particle positions, (n_p, d)", "q");
    println!("  {:<22} particle momenta, (n_p, d)", "p");
    println!("  {:<22} grid velocity, (n1[, n2], d)", "u");
    println!("  {:<22} deformation gradients, (n_p, d, d); turns on J tracking", "j");
    println!("diagnostics (output.diagnostics):");
    println!("  {:<22} Hamiltonian 1/2 b.u (always in diagnostics.csv)", "energy");
    println!("  {:<22} total momentum sum P (always in diagnostics.csv)", "momentum");
    println!("  {:<22} pj_drift column and pj.csv (P.J of output.pj_sample particles); tracks J", "pj");
    println!("  {:<22} Kelvin circulation of output.loops (2D); tracks J", "circulation");
    println!("  {:<22} peakons.csv: positions and heights of the highest peaks of u (1D)", "peakons");
    println!("plots (output.plots, plots/*.png):");
    println!("  {:<22} 1D u(x) at output.plot_times (Figs 4, 6)", "u");
    println!("  {:<22} 2D |u| maps at output.plot_times (Figs 8, 9)", "speed");
    println!("  {:<22} P.J - (P.J)_0 of sampled particles against t (Fig 10)", "pj");
    println!("  {:<22} circulation change against t (Fig 13)", "circulation");
    println!("  {:<22} the advected loop at output.plot_times (Fig 11)", "loop");
    println!("  {:<22} initial and final line elements J dx0 (Fig 12)", "line-elements");
    println!("  {:<22} relative energy error against t", "energy");
}
