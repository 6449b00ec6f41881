//! # vpm-driver — the model-agnostic driver of the `vpm` program
//!
//! Scene files (TOML) with `--set` overrides, validated key by key; particles, momenta and
//! masses from lattices, profiles and NPY files; the time loop with outputs at their
//! cadence, checkpoints and a bit-identical resume, progress and `run.json`; sweeps over
//! scene keys with a fitted order; plots (cargo feature `plot`). Models come from plugins
//! through the [`Model`] interface ([`model`]), and so do commands besides the driver's own
//! ([`Command`], [`program`]: `vpm match` is the matching plugin's); a program lists both
//! in a [`Program`] (the composition root is the `vpm-registry` crate) and calls [`main`]:
//!
//! ```no_run
//! static PROGRAM: vpm_driver::Program = vpm_driver::Program {
//!     models: &[/* &epdiff::program::EPDIFF_H1, ... */],
//!     commands: &[/* &vpm_matching::program::MATCH */],
//!     default_model: None,
//! };
//! std::process::exit(vpm_driver::main(PROGRAM));
//! ```
//!
//! Exit status: 0 success, 2 invalid input (scene, file, folder), 3 a run that failed
//! part-way (solver failure, I/O while running).
#![forbid(unsafe_code)]

mod app;
mod checkpoint;
mod csv;
mod diag;
pub mod dispatch;
mod error;
mod index;
mod init;
mod input;
pub mod kit;
pub mod limits;
mod list;
mod lock;
mod manifest;
pub mod model;
mod npy;
mod output;
mod outputs;
#[cfg(feature = "plot")]
pub mod plot;
pub mod program;
mod progress;
mod run;
pub mod scene;
mod session;
mod signals;
mod sweep;
mod vtk;

pub use app::main;
pub use csv::Csv;
pub use dispatch::{dispatch, Generic, Unsupported};
pub use error::{CliError, CliResult, EXIT_INPUT, EXIT_RUN};
pub use model::{Configured, DynLagrangian, KeyDoc, Model, ModelFor, NameDoc, RunLog, View};
pub use outputs::num;
pub use program::{Command, CommandOpts, Program, SceneRules, SectionContext};
pub use run::StepHook;
pub use scene::Resolved;
pub use session::{run_resolved, run_resolved_with};
