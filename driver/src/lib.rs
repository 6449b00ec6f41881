//! # vpm-driver — the model-agnostic driver of the `vpm` program
//!
//! Scene files (TOML) with `--set` overrides, validated key by key; particles, momenta and
//! masses from lattices, profiles and NPY files; the time loop with outputs at their
//! cadence, checkpoints and a bit-identical resume, progress and `run.json`; sweeps over
//! scene keys with a fitted order; plots. Models come from plugins through the [`Model`]
//! interface ([`model`]); a program registers its models and calls [`main`]:
//!
//! ```no_run
//! static MODELS: &[&dyn vpm_driver::Model] = &[/* &epdiff::program::EPDIFF_H1, ... */];
//! std::process::exit(vpm_driver::main(vpm_driver::Models(MODELS)));
//! ```
//!
//! Exit status: 0 success, 2 invalid input (scene, file, folder), 3 a run that failed
//! part-way (solver failure, I/O while running).

mod app;
mod checkpoint;
mod diag;
pub mod dispatch;
mod error;
mod init;
mod limits;
mod list;
mod lock;
pub mod matching;
pub mod model;
mod npy;
mod output;
mod outputs;
mod plot;
mod progress;
mod run;
pub mod scene;
mod sweep;
mod vtk;

pub use app::{main, run_resolved, run_resolved_with};
pub use dispatch::{dispatch, Generic, Unsupported};
pub use error::{CliError, CliResult, EXIT_INPUT, EXIT_RUN};
pub use matching::{match_resolved, match_resolved_with, MatchSummary};
pub use model::{Configured, DynLagrangian, KeyDoc, Model, ModelFor, Models, NameDoc, RunLog, View};
pub use outputs::num;
pub use plot::Csv;
pub use run::StepHook;
pub use scene::Resolved;
