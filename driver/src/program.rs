//! What a program is made of: its models ([`Model`]) and its plugin commands ([`Command`]).
//!
//! The driver owns the commands every program has — `run`, `check`, `resume`, `plot`,
//! `sweep`, `list` — and knows no model and no other command. A plugin adds a command the
//! way it adds a model: one static value implementing [`Command`], listed in the program's
//! [`Program`] (the composition root, `registry/src/lib.rs`). A plugin command is a *scene
//! command*,
//!
//! ```text
//! vpm NAME SCENE [--out DIR] [--set KEY=VALUE]... [--quiet]
//! ```
//!
//! reading the scene as `vpm run` does plus a section of its own ([`Command::section`],
//! e.g. `[matching]` for `vpm match`). The driver
//!
//! - sets that section aside when it reads a scene (so the scene's own keys stay checked
//!   key by key) and hands it to [`Command::resolve_section`] once the rest is resolved;
//! - relaxes the scene's rules the command asks for ([`SceneRules`]: no `[initial]`, a
//!   default `time.t_end`);
//! - sends `vpm check` of a scene with the section and no `[initial]` to
//!   [`Command::check`], refuses `vpm run` of it (naming the command), refuses
//!   `vpm resume` of a folder the command wrote ([`Command::marker`]) and sends `vpm plot`
//!   of such a folder to [`Command::plot`];
//! - lists the command and its keys in `vpm list` and `vpm --help`.
//!
//! A command's run uses the driver's toolkit for run folders ([`crate::kit`]): the lock, the
//! folder rules, the NPY and text writers, the progress bar and `run.json`'s fields.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::{suggestion, CliError, CliResult};
use crate::model::{Configured, KeyDoc, Model};
use crate::run::StepHook;
use crate::scene::Resolved;

/// How a scene with a command's section differs from a `vpm run` scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneRules {
    /// Whether `[initial]` must give an initial condition.
    pub needs_initial: bool,
    /// `time.t_end` when the scene gives neither it nor `time.steps`.
    pub default_t_end: Option<f64>,
}

impl Default for SceneRules {
    fn default() -> Self {
        Self { needs_initial: true, default_t_end: None }
    }
}

/// What a command's section is checked against: the parts of the scene resolved before it.
pub struct SectionContext<'a> {
    /// The domain's dimension.
    pub dim: usize,
    /// `model.name`.
    pub model_name: &'static str,
    /// The configured model.
    pub model: &'a dyn Configured,
    /// The scene file's folder (relative paths resolve against it).
    pub base: &'a Path,
}

/// How a command is run.
#[derive(Clone, Default)]
pub struct CommandOpts {
    /// No progress bar and no summary.
    pub quiet: bool,
    /// Called after each iteration with (iteration, most iterations); `false` stops the
    /// command there (the Python package's progress bar and Ctrl-C).
    pub on_iter: Option<StepHook>,
}

/// A program command of a plugin (`vpm match`): one static value.
pub trait Command: Sync + fmt::Debug {
    /// The command's name on the command line, e.g. `"match"`.
    fn name(&self) -> &'static str;
    /// One line for `vpm --help` and `vpm list`.
    fn about(&self) -> &'static str;
    /// The scene section it reads, e.g. `"matching"`.
    fn section(&self) -> &'static str;
    /// The keys of its section (for `vpm list`).
    fn keys(&self) -> &'static [KeyDoc];
    /// How a scene with the section differs from a `vpm run` scene.
    fn rules(&self) -> SceneRules {
        SceneRules::default()
    }
    /// Check the section against the scene ([`SectionContext`]) and return it resolved
    /// (defaults filled, relative paths absolute against the scene file's folder); errors
    /// name the key as `SECTION.key`.
    fn resolve_section(&self, section: &toml::Table, scene: &SectionContext) -> CliResult<toml::Table>;
    /// `vpm check` of a scene with the section and no initial condition: read and check its
    /// inputs, build the model on the grid, and return the lines to print after the scene.
    fn check(&self, res: &Resolved) -> CliResult<String>;
    /// `vpm NAME`: run the resolved scene into the run folder `out`.
    fn run(&self, res: &Resolved, out: PathBuf, opts: CommandOpts) -> CliResult<()>;
    /// The file whose presence (with the section in the folder's `scene.toml`) marks a run
    /// folder as this command's, e.g. `"matching.csv"`.
    fn marker(&self) -> &'static str;
    /// Render the plots of a folder this command wrote; returns the files.
    fn plot(&self, dir: &Path, res: &Resolved) -> CliResult<Vec<PathBuf>>;
}

/// The models and plugin commands of a program.
#[derive(Clone, Copy)]
pub struct Program {
    pub models: &'static [&'static dyn Model],
    pub commands: &'static [&'static dyn Command],
    /// The model of a scene without `model.name` (`None`: such a scene is an error that
    /// lists the models).
    pub default_model: Option<&'static str>,
}

impl Program {
    /// The model called `name`.
    pub fn model(&self, name: &str) -> CliResult<&'static dyn Model> {
        self.models.iter().copied().find(|m| m.name() == name).ok_or_else(|| {
            CliError::input(format!(
                "model.name = {name:?}: unknown model{}; allowed: {}",
                suggestion(name, self.model_names()),
                self.model_names().collect::<Vec<_>>().join(", ")
            ))
        })
    }
    /// Every model's name.
    pub fn model_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.models.iter().map(|m| m.name())
    }
    /// The command called `name`.
    pub fn command(&self, name: &str) -> Option<&'static dyn Command> {
        self.commands.iter().copied().find(|c| c.name() == name)
    }
    /// The command whose section is `section`.
    pub fn section_owner(&self, section: &str) -> Option<&'static dyn Command> {
        self.commands.iter().copied().find(|c| c.section() == section)
    }
    /// The command of a resolved scene: the one whose section the scene has (at most one).
    pub fn command_of(&self, res: &Resolved) -> Option<&'static dyn Command> {
        res.scene.sections.keys().find_map(|s| self.section_owner(s))
    }
    /// The command that wrote run folder `dir` of scene `res`, if any.
    pub fn folder_owner(&self, dir: &Path, res: &Resolved) -> Option<&'static dyn Command> {
        self.command_of(res).filter(|c| dir.join(c.marker()).exists())
    }
}

impl fmt::Debug for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Program")
            .field("models", &self.model_names().collect::<Vec<_>>())
            .field("commands", &self.commands.iter().map(|c| c.name()).collect::<Vec<_>>())
            .finish()
    }
}
