//! Scene files: the TOML schema, `--set` overrides, validation and resolution.
//!
//! A scene is read as a TOML table, overridden key by key (`--set a.b=value`), deserialized
//! into [`Scene`] (unknown keys rejected with the nearest valid key suggested, type errors
//! naming the dotted key), then checked value by value ([`Scene::resolve`]) and resolved
//! (defaults filled, relative paths made absolute against the scene file's folder).

use serde::{Deserialize, Serialize};

mod checks;
mod correction;
mod initial;
mod resolve;
mod table;

pub use checks::check_name;
pub use initial::{absolute, has_initial, DensitySpec, InitialSpec, MomentumSpec, PointSpec, Shape};
pub use resolve::{Diags, Fields, Resolved};
pub use table::{apply_override, blame_overrides, deserialize_at, from_table, load, read_table, set_key};

pub const BASES: [&str; 4] = ["bspline1", "bspline2", "bspline3", "bspline4"];
pub const SOLVERS: [&str; 3] = ["fixed-point", "newton", "auto"];
pub const PREDICTORS: [&str; 3] = ["none", "linear", "quadratic"];
pub const LAYOUTS: [&str; 2] = ["lattice", "jittered"];
pub const PROFILES: [&str; 4] = ["sech2", "gaussian", "tophat", "constant"];
pub const DENSITY_PROFILES: [&str; 6] = ["sech2", "gaussian", "tophat", "constant", "step", "wave"];
pub const FIELDS: [&str; 5] = ["q", "p", "u", "j", "rho"];
/// Diagnostics of every model (models add their own).
pub const DIAGNOSTICS: [&str; 5] = ["energy", "momentum", "mass", "pj", "circulation"];
pub const PLOTS: [&str; 9] =
    ["u", "speed", "rho", "density", "pj", "circulation", "loop", "line-elements", "energy"];

/// A whole scene file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-text title (shown by `vpm check`).
    #[serde(default)]
    pub title: String,
    /// `name` plus the model's own keys (validated by the model, [`super::model::Model`]).
    pub model: toml::Table,
    pub domain: Domain,
    #[serde(default)]
    pub discretization: Discretization,
    #[serde(default)]
    pub particles: Particles,
    #[serde(default)]
    pub initial: Initial,
    pub time: Time,
    #[serde(default)]
    pub solver: Solver,
    #[serde(default)]
    pub output: Output,
    /// `vpm sweep`: runs of this scene over values of some keys (the `sweep` command).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Sweep>,
    /// The sections of plugin commands ([`crate::Command::section`]: `[matching]` for
    /// `vpm match`), set aside when the scene is read and resolved by their command.
    #[serde(skip)]
    pub sections: std::collections::BTreeMap<String, toml::Table>,
}

/// A `[sweep]` section.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Scene keys (dotted, e.g. `domain.cells`) and their values, one per run; every list
    /// has the same length.
    pub vary: toml::Table,
    /// One more scene key with its values, each a series of its own over the same `vary`
    /// runs (e.g. `"discretization.correction" = ["none", "p3m"]`): one curve, table and fit
    /// per value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<toml::Table>,
    /// The scalar result of each run (`vpm list` shows the names).
    pub result: String,
    /// Its exact value: the error is |result − exact| (without it the result itself is
    /// plotted and fitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exact: Option<f64>,
    /// The key on the x axis (default: the first swept key); an array's first entry is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<String>,
    /// Label of the x axis (default: the key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_label: Option<String>,
    /// x is the swept value times this (e.g. α/L turns cells into grid points per α).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_scale: Option<f64>,
    /// Label of the y axis (default: `|result − exact|` or the result's name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_label: Option<String>,
    /// The expected order p: the plot draws a dashed reference line of slope ±p (the sign of
    /// the fitted slope: −p for x a resolution, +p for x a step) through the first run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    pub length: Vec<f64>,
    pub cells: Vec<i64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Discretization {
    #[serde(default = "default_basis")]
    pub basis: String,
    /// `"none"` or `"p3m"`: the exact near field of [`vpm::nearfield`] on top of the mesh.
    #[serde(default = "default_correction")]
    pub correction: String,
    /// The near field's cutoff radius, in cells.
    #[serde(default = "default_cutoff")]
    pub cutoff: f64,
    /// Where its switch starts to fall from 1, in cells (below `cutoff`).
    #[serde(default = "default_switch_from")]
    pub switch_from: f64,
    /// `"auto"`, `"line"` or `"pairs"`: how the near sums are formed ([`vpm::nearfield::Summation`]).
    #[serde(default = "default_summation")]
    pub summation: String,
    /// `"pair"` or `"grid"`: where the mesh kernel's part of the correction is taken
    /// ([`vpm::nearfield::NearForm`]).
    #[serde(default = "default_near_form")]
    pub near_form: String,
}

impl Default for Discretization {
    fn default() -> Self {
        Self {
            basis: default_basis(),
            correction: default_correction(),
            cutoff: default_cutoff(),
            switch_from: default_switch_from(),
            summation: default_summation(),
            near_form: default_near_form(),
        }
    }
}

/// `discretization.correction` values.
pub const CORRECTIONS: [&str; 2] = ["none", "p3m"];

/// `discretization.summation` values.
pub const SUMMATIONS: [&str; 3] = ["auto", "line", "pairs"];

fn default_correction() -> String {
    "none".into()
}

fn default_cutoff() -> f64 {
    vpm::nearfield::NearFieldParams::default().cutoff
}

fn default_switch_from() -> f64 {
    vpm::nearfield::NearFieldParams::default().switch_from
}

fn default_summation() -> String {
    "auto".into()
}

/// `discretization.near_form` values.
pub const NEAR_FORMS: [&str; 2] = ["pair", "grid"];

fn default_near_form() -> String {
    "pair".into()
}

impl Discretization {
    /// The near field's parameters when `correction = "p3m"`.
    pub fn near_field(&self) -> Option<vpm::nearfield::NearFieldParams> {
        use vpm::nearfield::{NearFieldParams, NearForm, Summation};
        let summation = match self.summation.as_str() {
            "pairs" => Summation::Pairs,
            "line" => Summation::Line,
            _ => Summation::Auto,
        };
        (self.correction == "p3m").then_some(NearFieldParams {
            cutoff: self.cutoff,
            switch_from: self.switch_from,
            summation,
            form: if self.near_form == "grid" { NearForm::Grid } else { NearForm::Pair },
        })
    }
}

/// The particle generator (used unless `initial.q_file` is given).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    #[serde(default = "default_layout")]
    pub layout: String,
    /// Particles per axis; default twice the cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per_axis: Option<Vec<i64>>,
    /// Offset of the lattice inside its cell, as a fraction of the lattice spacing.
    #[serde(default = "half")]
    pub offset: f64,
    /// Jitter amplitude (fraction of the lattice spacing) for `layout = "jittered"`.
    #[serde(default = "quarter")]
    pub jitter: f64,
    #[serde(default = "one_u")]
    pub seed: u64,
}

impl Default for Particles {
    fn default() -> Self {
        Self { layout: default_layout(), per_axis: None, offset: 0.5, jitter: 0.25, seed: 1 }
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_file: Option<String>,
    /// Particle masses (NPY float64, shape (n_p,), each >= 0), with `q_file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_file: Option<String>,
    /// Density profiles rho(x), summed; a lattice particle gets m = rho(Q) · (volume per particle).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub density: Vec<DensityProfile>,
    /// Momentum-density profiles m(x), summed; a particle gets P = m(Q) · (volume per particle).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub momentum: Vec<Profile>,
    /// Point peakons: extra particles carrying momentum.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub peakons: Vec<Peakon>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub profile: String,
    /// Vector amplitude (length d).
    pub amplitude: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<Vec<f64>>,
}

/// A `[[initial.density]]` table: the momentum profiles' shapes with a scalar amplitude,
/// plus `step` (amplitude where `x[axis] < position`: a dam on `[0, position)`) and `wave`
/// (amplitude · cos(2π n·x/L + phase), a linear wave of mode n).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityProfile {
    pub profile: String,
    pub amplitude: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<Vec<f64>>,
    /// `step`: the position of the step on `axis`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<f64>,
    /// `step`: the axis (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<i64>,
    /// `wave`: the Fourier mode n (one integer per axis): amplitude · cos(2π n·x/L + phase).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<Vec<i64>>,
    /// `wave`: the phase (radians, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
}

/// A `[[initial.peakons]]` table: one point particle at `position`, its momentum given as
/// `momentum` or by the model's own keys ([`crate::Model::point_keys`], e.g. EPDiff's
/// `height`), which the model checks and converts.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Peakon {
    pub position: Vec<f64>,
    /// Particle momentum P (length d); or the model's own keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum: Option<Vec<f64>>,
    /// The other keys: the model's ([`crate::Model::point_keys`]); any other is an error.
    #[serde(flatten)]
    pub model_keys: toml::Table,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    #[serde(default = "default_scheme")]
    pub scheme: String,
    pub dt: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    #[serde(default = "default_solver")]
    pub kind: String,
    #[serde(default = "default_tol")]
    pub tol: f64,
    #[serde(default = "default_max_iter")]
    pub max_iter: i64,
    #[serde(default)]
    pub anderson_depth: i64,
    #[serde(default = "default_predictor")]
    pub predictor: String,
}

impl Default for Solver {
    fn default() -> Self {
        Self {
            kind: default_solver(),
            tol: default_tol(),
            max_iter: default_max_iter(),
            anderson_depth: 0,
            predictor: default_predictor(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Default output folder (relative to the scene file); `--out` wins.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<String>,
    #[serde(default = "default_every")]
    pub every: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every: Option<i64>,
    #[serde(default)]
    pub fields: Vec<String>,
    #[serde(default = "default_diagnostics")]
    pub diagnostics: Vec<String>,
    #[serde(default)]
    pub plots: Vec<String>,
    /// Times of the u / |u| / loop plots (default: 4 evenly spaced, loop plots 9).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plot_times: Vec<f64>,
    /// The colour maps' scale: `"shared"` (default, one bar for every panel) or
    /// `"per-panel"` (each panel its own range and bar: a wave that weakens stays visible).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map_scale: Option<String>,
    #[serde(default)]
    pub vtk: bool,
    /// Advect zero-momentum particles too, and write every particle in `final/`.
    #[serde(default)]
    pub tracers: bool,
    /// Particles whose P·J is recorded in `pj.csv` (for the P·J plot).
    #[serde(default = "default_pj_sample")]
    pub pj_sample: i64,
    /// Circulation loops (2D, 3D): closed chains of particles nearest a circle.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loops: Vec<LoopSpec>,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            dir: None,
            every: default_every(),
            checkpoint_every: None,
            fields: Vec::new(),
            diagnostics: default_diagnostics(),
            plots: Vec::new(),
            plot_times: Vec::new(),
            map_scale: None,
            vtk: false,
            tracers: false,
            pj_sample: default_pj_sample(),
            loops: Vec::new(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopSpec {
    pub center: Vec<f64>,
    pub radius: f64,
    /// 3D: the normal of the circle's plane (default the z axis); the loop turns
    /// counter-clockwise about it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<Vec<f64>>,
    #[serde(default = "default_loop_points")]
    pub points: i64,
}

fn default_basis() -> String {
    "bspline3".into()
}
fn default_layout() -> String {
    "lattice".into()
}
fn default_scheme() -> String {
    "symplectic-euler-a".into()
}
fn default_solver() -> String {
    "fixed-point".into()
}
fn default_predictor() -> String {
    "quadratic".into()
}
fn default_tol() -> f64 {
    1e-12
}
fn default_max_iter() -> i64 {
    100
}
fn default_every() -> i64 {
    10
}
fn default_diagnostics() -> Vec<String> {
    vec!["energy".into(), "momentum".into()]
}
fn default_pj_sample() -> i64 {
    8
}
fn default_loop_points() -> i64 {
    64
}
fn one_u() -> u64 {
    1
}
fn half() -> f64 {
    0.5
}
fn quarter() -> f64 {
    0.25
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::error::CliResult;
    use crate::model::tests::PROGRAM;

    const MIN: &str = "[model]\nalpha = 1.0\n[domain]\nlength = [10.0]\ncells = [32]\n\
        [time]\ndt = 0.1\nsteps = 5\n[[initial.peakons]]\nposition = [2.0]\nheight = 1.0\n";

    fn scene(text: &str, sets: &[&str]) -> CliResult<Resolved> {
        let mut t: toml::Table = text.parse().unwrap();
        for s in sets {
            apply_override(&mut t, s)?;
        }
        from_table(t, "test", PROGRAM)?.resolve(Path::new("/tmp"), PROGRAM)
    }

    #[test]
    fn minimal_scene_resolves() {
        let r = scene(MIN, &[]).unwrap();
        assert_eq!(r.dim, 1);
        assert_eq!(r.steps, 5);
        assert_eq!(r.degree, 3);
    }

    #[test]
    fn overrides_and_suggestions() {
        let r = scene(MIN, &["domain.cells=[64]", "time.scheme=stormer-verlet"]).unwrap();
        assert_eq!(r.scene.domain.cells, vec![64]);
        assert_eq!(r.scene.time.scheme, "stormer-verlet");
        let e = scene(MIN, &["time.dtt=0.1"]).unwrap_err();
        assert!(e.msg.contains("did you mean \"time.dt\""), "{}", e.msg);
        let e = scene(MIN, &["time.dt=\"x\""]).unwrap_err();
        assert!(e.msg.contains("time.dt"), "{}", e.msg);
        let e = scene(MIN, &["time.scheme=stormer-verlett"]).unwrap_err();
        assert!(e.msg.contains("did you mean \"stormer-verlet\""), "{}", e.msg);
    }

    #[test]
    fn point_particles_take_the_models_own_keys_and_no_other() {
        let e = scene(MIN, &["initial.peakons[0].heigth=2"]).unwrap_err();
        assert!(e.msg.contains("initial.peakons[0].heigth: unknown key"), "{}", e.msg);
        assert!(e.msg.contains("did you mean \"height\""), "{}", e.msg);
        let e = scene(MIN, &["initial.peakons[0].momentum=[1.0]"]).unwrap_err();
        assert!(e.msg.contains("give the momentum once"), "{}", e.msg);
        let e = scene(MIN, &["initial.peakons[0].height=inf"]).unwrap_err();
        assert!(e.msg.contains("initial.peakons[0].height = inf: must be finite"), "{}", e.msg);
        let e = scene(MIN, &["initial.peakons[0].height=\"tall\""]).unwrap_err();
        assert!(e.msg.contains("must be a number"), "{}", e.msg);
        let r = scene(MIN, &["initial.peakons[0].height=-1"]).unwrap();
        assert_eq!(r.initial.peakons[0], PointSpec { position: vec![2.0], momentum: vec![-2.0] });
    }

    #[test]
    fn overrides_index_arrays_of_tables() {
        let r = scene(MIN, &["initial.peakons[0].height=2.5"]).unwrap();
        assert_eq!(r.scene.initial.peakons[0].model_keys["height"].as_float(), Some(2.5));
        assert_eq!(r.initial.peakons[0].momentum, vec![2.0 * 1.0 * 2.5]);
        let e = scene(MIN, &["initial.peakons[3].height=1"]).unwrap_err();
        assert!(e.msg.contains("has 1 entries, so index 3 does not exist"), "{}", e.msg);
        let e = scene(MIN, &["time[0].dt=1"]).unwrap_err();
        assert!(e.msg.contains("time is not an array"), "{}", e.msg);
        let e = scene(MIN, &["initial.peakons[x].height=1"]).unwrap_err();
        assert!(e.msg.contains("expected name or name[index]"), "{}", e.msg);
    }

    #[test]
    fn a_set_typo_is_the_sets_fault_and_types_read_in_the_scenes_words() {
        let dir = std::env::temp_dir().join(format!("vpm-blame-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("s.toml");
        std::fs::write(&file, MIN).unwrap();
        let load = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            load(&file, &sets, PROGRAM).unwrap_err().msg
        };
        let origin = format!("scene file {}", file.display());
        // The typo, a bad value and a refused value of a --set key name the --set.
        let m = load(&["time.steps=7", "time.dtt=0.1"]);
        assert!(m.starts_with(&format!("--set time.dtt=0.1 ({origin}): unknown key \"time.dtt\"")), "{m}");
        let m = load(&["time.dt=abc"]);
        assert!(m.starts_with("--set time.dt=abc ("), "{m}");
        assert!(m.ends_with("key \"time.dt\" must be a number, not the string \"abc\""), "{m}");
        let m = load(&["time.dt=-1e300"]);
        assert!(m.starts_with("--set time.dt=-1e300 ("), "{m}");
        assert!(m.contains("time.dt = -1e300: must be"), "{m}");
        // An error about a key the file gave stays the file's, even with --set given.
        std::fs::write(&file, MIN.replace("dt = 0.1", "dt = \"x\"")).unwrap();
        let m = load(&["time.steps=7"]);
        assert!(m.starts_with(&format!("{origin}: key \"time.dt\" must be a number")), "{m}");
        std::fs::remove_dir_all(&dir).unwrap();
        // serde's jargon is gone from the type errors.
        for (set, plain) in [
            ("time.steps=1.5", "key \"time.steps\" must be a whole number, not 1.5"),
            ("domain.cells=3", "key \"domain.cells\" must be an array, e.g. [1, 2], not 3"),
            ("time.scheme=3", "key \"time.scheme\" must be a string in quotes, not 3"),
            ("domain.length=[true]", "key \"domain.length[0]\" must be a number, not true"),
            ("time.dt={a=1}", "key \"time.dt\" must be a number, not a table"),
            ("initial.peakons=[[1]]", "must be a table, not an array"),
            (
                "initial.peakons={position=[1.0]}",
                "must be an array of tables (written [[initial.peakons]]), not one table ([initial.peakons])",
            ),
        ] {
            let m = scene(MIN, &[set]).unwrap_err().msg;
            assert!(m.contains(plain), "{set}: {m}");
            for jargon in ["expected", "f64", "i64", "sequence", "invalid type"] {
                assert!(!m.contains(jargon), "{set}: {m}");
            }
        }
    }
}
