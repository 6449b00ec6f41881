//! `vpm match`: the matching plugin's command of the `vpm` program ([`vpm_driver::Command`]),
//! behind the cargo feature `program`.
//!
//! A scene with a `[matching]` section ([`section`]) and no `[initial]`: the template's
//! points are the shot particles; the scene's `model` (without density), `domain`,
//! `discretization`, `time` (T = `time.t_end`, default 1) and `solver` give the shooting map
//! exactly as `vpm run` integrates it.
//!
//! - [`section`]: the `[matching]` keys, checked and resolved;
//! - [`inputs`]: the section's files read and checked against the domain;
//! - [`run`]: the run folder, `run.json`, the outputs, the summary;
//! - [`solve`]: the problem built for the scene's dimension and basis and optimised;
//! - [`plot`]: the shapes and the convergence.

pub mod inputs;
pub mod plot;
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
        "Match a template to a target by geodesic shooting: the scene's [matching] section (template_file, target_file, kind, sigma, max_iter, gtol, initial_p_file)"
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
    //! A stand-in EPDiff-H¹ model (the plugins do not depend on each other) and a program
    //! with it and `vpm match`.
    use serde::{Deserialize, Serialize};
    use vpm::Grid;
    use vpm_driver::model::{section, to_table};
    use vpm_driver::{CliError, CliResult, Configured, DynLagrangian, Model, ModelFor, Program};

    #[derive(Debug, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Keys {
        alpha: f64,
    }

    #[derive(Debug)]
    struct H1;
    impl Model for H1 {
        fn name(&self) -> &'static str {
            "epdiff-h1"
        }
        fn about(&self) -> &'static str {
            "test stand-in"
        }
        fn keys(&self) -> &'static [vpm_driver::KeyDoc] {
            &[]
        }
        fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
            Ok(Box::new(section::<Keys>(table)?))
        }
    }
    impl Configured for Keys {
        fn table(&self) -> toml::Table {
            to_table(self)
        }
    }
    impl<const D: usize> ModelFor<D> for Keys {
        fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
            let mut terms = vpm::linalg::fe::mass(grid, 1.0);
            terms.extend(vpm::linalg::fe::stiffness(grid, self.alpha * self.alpha));
            let lag = vpm::CirculantLagrangian::new(grid.clone(), terms)
                .map_err(|e| CliError::input(e.to_string()))?;
            Ok(Box::new(lag))
        }
    }

    pub(crate) const PROGRAM: Program =
        Program { models: &[&H1], commands: &[&super::MATCH], default_model: Some("epdiff-h1") };
}
