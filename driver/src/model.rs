//! The model interface: what a plugin implements to run under the `vpm` program.
//!
//! The driver owns everything generic — the scene file and `--set`, the particles and their
//! initial momenta and masses, the time loop, outputs, checkpoints and resume, progress,
//! `run.json`, sweeps and plots. A model owns its `[model]` section and its physics:
//!
//! - [`Model`] (one static value per model, listed in the program's [`crate::Program`])
//!   names the model, documents its keys for `vpm list`, and validates a scene's `[model]`
//!   table into a [`Configured`] model (typed keys, defaults, nearest-key suggestions: use
//!   [`section`]);
//! - [`Configured`] says whether particles need masses, checks its diagnostics against the
//!   scene and computes named scalar results of a finished run for `vpm sweep`
//!   ([`Configured::result`]);
//! - [`ModelFor<D>`], implemented once generically over `D`, builds the grid Lagrangian
//!   $L(u, \rho)$ for the scene's grid ([`vpm::FluidLagrangian`], boxed) and the logs of its
//!   diagnostics ([`RunLog`]), and may give reference curves for the plots.
//!
//! A new model is a plugin crate implementing these traits (see `plugins/swe/src/program.rs`)
//! plus one line in the composition root (`registry/src/lib.rs`).

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;
use vpm::{FluidLagrangian, Grid, GridField, ParticleState};

use crate::error::{CliError, CliResult};
use crate::scene::Resolved;

/// A grid Lagrangian chosen at run time (the driver's time loop is generic over it).
pub type DynLagrangian<const D: usize> = Box<dyn FluidLagrangian<D>>;

/// One documented key of a model's `[model]` section (for `vpm list`).
#[derive(Clone, Copy, Debug)]
pub struct KeyDoc {
    /// Key name inside `[model]`.
    pub key: &'static str,
    /// Its TOML type and constraint, e.g. `"float > 0"`.
    pub kind: &'static str,
    /// Default (`"required"` when it has none).
    pub default: &'static str,
    /// What it means.
    pub doc: &'static str,
}

/// The `smoothing` key of a model with the smoothed potential of an advected density
/// ([`vpm::linalg::smoothing`]).
pub const SMOOTHING_KEY: KeyDoc = KeyDoc {
    key: "smoothing",
    kind: "float >= 0",
    default: "0.0",
    doc: "smoothing length l of S = (I - l^2 Laplacian)^-1",
};

/// A named output a model contributes (a diagnostic or a sweep result), with its meaning.
#[derive(Clone, Copy, Debug)]
pub struct NameDoc {
    pub name: &'static str,
    pub doc: &'static str,
}

/// A model of the `vpm` program (a static value in a plugin).
pub trait Model: Sync + fmt::Debug {
    /// `model.name` in scenes, e.g. `"shallow-water"`.
    fn name(&self) -> &'static str;
    /// One line for `vpm list`.
    fn about(&self) -> &'static str;
    /// The keys of `[model]` besides `name`.
    fn keys(&self) -> &'static [KeyDoc];
    /// Validate the `[model]` table (`name` removed) and fill its defaults. Errors name the
    /// key as `model.<key>`; [`section`] does the deserialization with suggestions.
    fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>>;
    /// Extra diagnostics this model offers for `output.diagnostics` (each writes a log).
    fn diagnostics(&self) -> &'static [NameDoc] {
        &[]
    }
    /// Named scalar results of a finished run (for `[sweep] result`).
    fn results(&self) -> &'static [NameDoc] {
        &[]
    }
    /// Keys of a `[[initial.peakons]]` table, besides `position` and `momentum`, by which
    /// this model gives a point particle's momentum in its own terms (EPDiff's `height`);
    /// [`Configured::point_momentum`] converts them.
    fn point_keys(&self) -> &'static [KeyDoc] {
        &[]
    }
}

/// A model with its keys resolved: what a run is built from. Its per-dimension part is
/// [`ModelFor`], implemented once generically over `D`; the supertraits list the dimensions
/// the program runs (the one other place that names them is [`crate::dispatch`](mod@crate::dispatch)).
pub trait Configured: ModelFor<1> + ModelFor<2> + ModelFor<3> + Send + Sync + fmt::Debug {
    /// The resolved `[model]` keys (defaults filled; without `name`), as written to the run's
    /// `scene.toml`.
    fn table(&self) -> toml::Table;
    /// Whether particles carry masses (an advected density); a scene without masses is then
    /// an error.
    fn needs_mass(&self) -> bool {
        false
    }
    /// What the advected density ρ is in this model, for plot titles and labels ("density";
    /// shallow water's is the fluid's "depth").
    fn density_name(&self) -> &'static str {
        "density"
    }
    /// The momentum (length `dim`) of the point particle `at` (`initial.peakons[i]`) given by
    /// the model's own keys: `keys` is non-empty and holds only [`Model::point_keys`]. Errors
    /// name the key as `{at}.<key>`.
    fn point_momentum(&self, _keys: &toml::Table, _dim: usize, at: &str) -> CliResult<Vec<f64>> {
        Err(CliError::input(format!(
            "{at}: this model reads no keys of its own here; give {at}.momentum = [..]"
        )))
    }
    /// Check that the model is defined in `dim` dimensions (the program runs 1D to 3D);
    /// errors name `domain.length`.
    fn check_dimension(&self, _dim: usize) -> CliResult<()> {
        Ok(())
    }
    /// The dimensions in which [`ModelFor::exact_kernel`] gives the exact near field
    /// (`discretization.correction = "p3m"`); none by default.
    fn near_field_dims(&self) -> &'static [usize] {
        &[]
    }
    /// Check that a diagnostic of [`Model::diagnostics`] fits the scene (e.g. its dimension).
    fn check_diagnostic(&self, _name: &str, _dim: usize) -> CliResult<()> {
        Ok(())
    }
    /// Compute result `name` (one of [`Model::results`]) from the finished run in `dir`.
    fn result(&self, name: &str, _dir: &Path, _res: &Resolved) -> CliResult<f64> {
        Err(CliError::input(format!("result {name:?}: not offered by this model")))
    }
}

/// What a configured model builds for a run in `D` dimensions. Write it once for every `D`
/// (`impl<const D: usize> ModelFor<D> for MyKeys { ... }`): a new dimension of the program
/// then needs nothing from the model.
pub trait ModelFor<const D: usize> {
    /// The Lagrangian on the scene's grid.
    fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>>;
    /// The exact Green's function of the Lagrangian's metric on `grid`, for the near field
    /// (in the dimensions of [`Configured::near_field_dims`]).
    fn exact_kernel(&self, _grid: &Grid<D>) -> CliResult<Box<dyn vpm::nearfield::ExactKernel<D>>> {
        Err(CliError::input(format!("discretization.correction: this model has no exact kernel in {D}D")))
    }
    /// The log of diagnostic `name` (one of [`Model::diagnostics`], checked by
    /// [`Configured::check_diagnostic`]).
    fn log(&self, name: &str, _res: &Resolved) -> CliResult<Box<dyn RunLog<D>>> {
        Err(CliError::input(format!("output.diagnostics = {name:?}: not available in {D}D for this model")))
    }
    /// An exact or reference solution of snapshot field `field` (`"u"`, `"rho"`) at time `t`
    /// at the points `x`, drawn dashed over the run's line plot (1D; e.g. Stoker's dam
    /// break); `None` when the model has none for this scene.
    fn reference(&self, _field: &str, _res: &Resolved, _t: f64, _x: &[[f64; D]]) -> Option<Vec<f64>> {
        None
    }
}

/// What a diagnostic sees at an output step.
pub struct View<'a, const D: usize> {
    pub state: &'a ParticleState<D>,
    pub grid: &'a Grid<D>,
    /// Grid momentum $b$.
    pub b: &'a GridField<D>,
    /// Grid velocity $u$.
    pub u: &'a GridField<D>,
    /// Grid density $\rho$ (empty without masses).
    pub rho: &'a [f64],
}

/// A model diagnostic written as one CSV log (`step,t,` then its own columns).
pub trait RunLog<const D: usize>: Send {
    /// File name in the run folder, e.g. `"peakons.csv"`.
    fn file_name(&self) -> &'static str;
    /// Its own header columns (after `step,t`), comma-separated.
    fn header(&self) -> String;
    /// Append its own columns (after `step,t`, each preceded by a comma) to `row`.
    fn row(&mut self, view: &View<D>, row: &mut String) -> CliResult<()>;
}

/// Deserialize a model's `[model]` table into its typed keys (`#[serde(deny_unknown_fields)]`
/// gives the nearest-key suggestion); errors name the key as `model.<key>`.
pub fn section<T: DeserializeOwned>(table: &toml::Table) -> CliResult<T> {
    crate::scene::deserialize_at(toml::Value::Table(table.clone()), "model")
}

/// Serialize typed keys back into a table (for [`Configured::table`]).
pub fn to_table<T: serde::Serialize>(keys: &T) -> toml::Table {
    toml::Table::try_from(keys).expect("model keys serialize to a table")
}

/// `key = v` must be a positive finite number.
pub fn positive(key: &str, v: f64) -> CliResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CliError::input(format!("{key} = {v}: must be a positive finite number")))
    }
}

/// `key = v` must be finite and ≥ 0.
pub fn non_negative(key: &str, v: f64) -> CliResult<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(CliError::input(format!("{key} = {v}: must be a finite number >= 0")))
    }
}

/// The finite number `table[key]` (an integer is taken as a float); errors name it as
/// `{at}.{key}`.
pub fn finite_key(table: &toml::Table, key: &str, at: &str) -> CliResult<f64> {
    let v = match table.get(key) {
        Some(toml::Value::Float(x)) => *x,
        Some(toml::Value::Integer(i)) => *i as f64,
        Some(v) => return Err(CliError::input(format!("{at}.{key} = {v}: must be a number"))),
        None => return Err(CliError::input(format!("{at}.{key} is missing"))),
    };
    if !v.is_finite() {
        return Err(CliError::input(format!("{at}.{key} = {v}: must be finite")));
    }
    Ok(v)
}

#[cfg(test)]
pub(crate) mod tests {
    //! A stand-in EPDiff-H¹ model for the driver's own tests.
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Keys {
        #[serde(default = "one")]
        alpha: f64,
    }
    fn one() -> f64 {
        1.0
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
        fn keys(&self) -> &'static [KeyDoc] {
            &[]
        }
        fn point_keys(&self) -> &'static [KeyDoc] {
            &[KeyDoc { key: "height", kind: "float", default: "-", doc: "P = 2 alpha height" }]
        }
        fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
            let k: Keys = section(table)?;
            positive("model.alpha", k.alpha)?;
            Ok(Box::new(k))
        }
    }
    fn h1<const D: usize>(grid: &Grid<D>, alpha: f64) -> CliResult<DynLagrangian<D>> {
        let mut terms = vpm::linalg::fe::mass(grid, 1.0);
        terms.extend(vpm::linalg::fe::stiffness(grid, alpha * alpha));
        let lag =
            vpm::CirculantLagrangian::new(grid.clone(), terms).map_err(|e| CliError::input(e.to_string()))?;
        Ok(Box::new(lag))
    }
    impl Configured for Keys {
        fn table(&self) -> toml::Table {
            to_table(self)
        }
        fn point_momentum(&self, keys: &toml::Table, _dim: usize, at: &str) -> CliResult<Vec<f64>> {
            Ok(vec![2.0 * self.alpha * finite_key(keys, "height", at)?])
        }
    }
    impl<const D: usize> ModelFor<D> for Keys {
        fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
            h1(grid, self.alpha)
        }
    }
    pub(crate) const PROGRAM: crate::Program =
        crate::Program { models: &[&H1], commands: &[], default_model: Some("epdiff-h1") };
}
