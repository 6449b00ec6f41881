//! `vpm match`: the matching plugin's command of the `vpm` program ([`vpm_driver::Command`]),
//! behind the cargo feature `program`.
//!
//! A scene with a `[matching]` section (`section.rs`) and no `[initial]`: the template's
//! points are the shot particles (with a model with density, landmarks only: the fluid's
//! particles, with the masses of `matching.mass_file`); the scene's `model`, `domain`,
//! `discretization`, `time` (T = `time.t_end`, default 1) and `solver` give the shooting map
//! exactly as `vpm run` integrates it.
//!
//! - `section.rs`: the `[matching]` keys, checked and resolved;
//! - `inputs.rs`: the section's files read and checked against the domain;
//! - `run.rs`: the run folder, `run.json`, the outputs, the summary;
//! - `solve.rs`: the problem built for the scene's dimension and basis and optimised;
//! - `plot.rs`: the shapes and the convergence; `plot_surface.rs`: surfaces from two views.

pub mod inputs;
pub mod plot;
mod plot_surface;
pub mod run;
pub mod section;
mod solve;

use std::path::{Path, PathBuf};

use vpm_driver::model::KeyDoc;
use vpm_driver::{CliResult, Command, CommandOpts, Resolved, SceneRules, SectionContext};

pub use run::{match_resolved, match_resolved_with, MatchSummary};
pub use section::Matching;
pub use solve::Outcome;

/// `vpm match`.
pub static MATCH: MatchCommand = MatchCommand;

/// Matching a template to a target by geodesic shooting.
#[derive(Debug)]
pub struct MatchCommand;

impl Command for MatchCommand {
    fn name(&self) -> &'static str {
        "match"
    }
    fn about(&self) -> &'static str {
        "Match a template to a target by geodesic shooting: the scene's [matching] section (template_file, target_file, kind, sigma, optimizer, max_iter, gtol, initial_p_file, closed, template_faces_file, target_faces_file, mass_file)"
    }
    fn section(&self) -> &'static str {
        section::SECTION
    }
    fn keys(&self) -> &'static [KeyDoc] {
        &section::KEYS
    }
    fn rules(&self) -> SceneRules {
        SceneRules { needs_initial: false, default_t_end: Some(1.0) }
    }
    fn resolve_section(&self, table: &toml::Table, scene: &SectionContext) -> CliResult<toml::Table> {
        section::resolve(table, scene)
    }
    fn check(&self, res: &Resolved) -> CliResult<String> {
        let (n, m) = run::check(res)?;
        let nodes: i64 = res.scene.domain.cells.iter().product();
        Ok(format!(
            "# dimension       {}\n# kind            {}\n# template points {n}\n# target points   {m}\n# grid nodes      {nodes}\n# steps           {} (t_end = {})\n",
            res.dim,
            Matching::of(res)?.kind,
            res.steps,
            res.t_end()
        ))
    }
    fn run(&self, res: &Resolved, out: PathBuf, opts: CommandOpts) -> CliResult<()> {
        match_resolved_with(res, out, opts.quiet, opts.on_iter).map(drop)
    }
    fn marker(&self) -> &'static str {
        "matching.csv"
    }
    fn plot(&self, dir: &Path, res: &Resolved) -> CliResult<Vec<PathBuf>> {
        plot::render(dir, res)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    //! A program with the real EPDiff-H¹ model (a dev-dependency) and `vpm match`.
    use vpm_driver::Program;

    pub(crate) const PROGRAM: Program = Program {
        models: &[&epdiff::program::EPDIFF_H1],
        commands: &[&super::MATCH],
        default_model: Some("epdiff-h1"),
    };
}
