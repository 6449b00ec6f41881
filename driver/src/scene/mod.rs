//! Scene files: the TOML schema, `--set` overrides, validation and resolution.
//!
//! A scene is read as a TOML table, overridden key by key (`--set a.b=value`), deserialized
//! into [`Scene`] (unknown keys rejected with the nearest valid key suggested, type errors
//! naming the dotted key), then checked value by value ([`Scene::resolve`]) and resolved
//! (defaults filled, relative paths made absolute against the scene file's folder).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{CliError, CliResult};
use crate::limits::MAX_KEY_DEPTH;
use crate::model::Models;

mod initial;
mod matching;
mod resolve;

pub(crate) use initial::absolute;
pub use initial::has_initial;
pub use resolve::{Diags, Fields, Resolved};

/// The model of a scene without `model.name`.
pub const DEFAULT_MODEL: &str = "epdiff-h1";
pub const BASES: [&str; 4] = ["bspline1", "bspline2", "bspline3", "bspline4"];
pub const FES: [&str; 1] = ["p1"];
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
    /// `vpm sweep`: runs of this scene over values of some keys ([`crate::sweep`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Sweep>,
    /// `vpm match`: the template shot to the target ([`crate::matching`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matching: Option<Matching>,
}

/// Matching kinds (`matching.kind`).
pub const MATCH_KINDS: [&str; 2] = ["landmarks", "curves"];

/// A `[matching]` section: find the initial momenta $P_0$ on the template points whose
/// geodesic carries them to the target at $T$ = `time.t_end`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Matching {
    /// Template points, NPY float64 (n, d): the shot particles.
    pub template_file: String,
    /// Target points, NPY float64 (m, d).
    pub target_file: String,
    /// `landmarks` (m = n, point to point) or `curves` (closed polylines through currents).
    #[serde(default = "default_match_kind")]
    pub kind: String,
    /// Data-term width σ ≥ 0; 0: exact shooting (landmarks only).
    pub sigma: f64,
    /// Most optimiser (or Gauss–Newton) iterations; 0 evaluates J and its gradient only.
    #[serde(default = "default_match_iter")]
    pub max_iter: i64,
    /// Stop when |∇J|₂ ≤ gtol (exact shooting: when max |Q(T) − Y| ≤ gtol).
    #[serde(default = "default_gtol")]
    pub gtol: f64,
    /// Initial guess of P₀, NPY float64 (n, d) (default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_p_file: Option<String>,
    /// Curves: whether template and target are closed polylines.
    #[serde(default = "yes")]
    pub closed: bool,
}

/// A `[sweep]` section.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Scene keys (dotted, e.g. `domain.cells`) and their values, one per run; every list
    /// has the same length.
    pub vary: toml::Table,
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
    #[serde(default = "default_fe")]
    pub fe: String,
}

impl Default for Discretization {
    fn default() -> Self {
        Self { basis: default_basis(), fe: default_fe() }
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
/// plus `step` (amplitude where x[axis] < position: a dam on [0, position)) and `wave`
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

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Peakon {
    pub position: Vec<f64>,
    /// Particle momentum P (length d); or give `height`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum: Option<Vec<f64>>,
    /// 1D: peak velocity c of the line peakon; P = 2 α c.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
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
    #[serde(default)]
    pub vtk: bool,
    /// Advect zero-momentum particles too, and write every particle in `final/`.
    #[serde(default)]
    pub tracers: bool,
    /// Particles whose P·J is recorded in `pj.csv` (for the P·J plot).
    #[serde(default = "default_pj_sample")]
    pub pj_sample: i64,
    /// Most peaks recorded per row of `peakons.csv`.
    #[serde(default = "default_peakons_max")]
    pub peakons_max: i64,
    /// Circulation loops (2D): closed chains of particles nearest a circle.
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
            vtk: false,
            tracers: false,
            pj_sample: default_pj_sample(),
            peakons_max: default_peakons_max(),
            loops: Vec::new(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopSpec {
    pub center: Vec<f64>,
    pub radius: f64,
    #[serde(default = "default_loop_points")]
    pub points: i64,
}

fn default_basis() -> String {
    "bspline3".into()
}
fn default_fe() -> String {
    "p1".into()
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
fn default_peakons_max() -> i64 {
    4
}
fn default_loop_points() -> i64 {
    64
}
fn default_match_kind() -> String {
    "landmarks".into()
}
fn default_match_iter() -> i64 {
    200
}
fn default_gtol() -> f64 {
    1e-6
}
fn yes() -> bool {
    true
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

/// Read a scene file into a TOML table (empty and binary files rejected).
pub fn read_table(path: &Path) -> CliResult<toml::Table> {
    crate::output::regular_file(path, "scene file")?;
    let bytes = std::fs::read(path)
        .map_err(|e| CliError::input(format!("scene file {}: cannot read: {e}", path.display())))?;
    if bytes.contains(&0) {
        return Err(CliError::input(format!(
            "scene file {}: binary file (contains NUL bytes); expected a TOML text file",
            path.display()
        )));
    }
    let text = String::from_utf8(bytes).map_err(|_| {
        CliError::input(format!("scene file {}: not UTF-8 text; expected a TOML text file", path.display()))
    })?;
    if text.trim().is_empty() {
        return Err(CliError::input(format!(
            "scene file {}: empty; a scene needs at least [model], [domain] and [time]",
            path.display()
        )));
    }
    let table = text.parse::<toml::Table>().map_err(|e| {
        let msg = e.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
        CliError::input(format!("scene file {}: invalid TOML: {msg}", path.display()))
    })?;
    if table.is_empty() {
        return Err(CliError::input(format!(
            "scene file {}: empty (no keys); a scene needs at least [model], [domain] and [time]",
            path.display()
        )));
    }
    Ok(table)
}

/// Apply one `--set key.path=value` override (TOML value syntax; a bare word is a string).
pub fn apply_override(table: &mut toml::Table, spec: &str) -> CliResult<()> {
    let (key, raw) = spec.split_once('=').ok_or_else(|| {
        CliError::input(format!("--set {spec:?}: expected key=value, e.g. --set time.dt=0.01"))
    })?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(|k| k.is_empty()) {
        return Err(CliError::input(format!(
            "--set {spec:?}: empty key; expected a dotted path like time.dt"
        )));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    set_key(table, key, value, "--set")
}

/// Set dotted `key` of `table` to `value`, creating tables on the way; a part `name[i]`
/// indexes an existing array of tables (`initial.density[1].amplitude`). `what` names the
/// source in errors (`--set`, `sweep.vary`).
pub fn set_key(table: &mut toml::Table, key: &str, value: toml::Value, what: &str) -> CliResult<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() > MAX_KEY_DEPTH {
        return Err(CliError::input(format!(
            "{what}: key has {} dotted parts; scene keys have at most {MAX_KEY_DEPTH}",
            parts.len()
        )));
    }
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let here = parts[..=i].join(".");
        let (name, index) = split_index(part)
            .ok_or_else(|| CliError::input(format!("{what} {key}: {here}: expected name or name[index]")))?;
        let entry = match index {
            None if last => {
                cur.insert(name.to_string(), value);
                return Ok(());
            }
            None => cur.entry(name.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())),
            Some(k) => {
                let arr = match cur.get_mut(name) {
                    Some(toml::Value::Array(a)) => a,
                    _ => {
                        return Err(CliError::input(format!(
                            "{what} {key}: {name} is not an array in the scene"
                        )))
                    }
                };
                let n = arr.len();
                let slot = arr.get_mut(k).ok_or_else(|| {
                    CliError::input(format!(
                        "{what} {key}: {name} has {n} entries, so index {k} does not exist"
                    ))
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
        };
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(CliError::input(format!("{what} {key}: {here} is not a table"))),
        };
    }
    Ok(())
}

/// `name` or `name[index]`.
fn split_index(part: &str) -> Option<(&str, Option<usize>)> {
    match part.split_once('[') {
        None => Some((part, None)),
        Some((name, rest)) => {
            let k = rest.strip_suffix(']')?.trim().parse().ok()?;
            (!name.is_empty()).then_some((name, Some(k)))
        }
    }
}

/// Deserialize a table into a scene; errors name the dotted key and suggest the nearest
/// valid key for a misspelt one.
pub fn from_table(table: toml::Table, origin: &str) -> CliResult<Scene> {
    deserialize_at(toml::Value::Table(table), "").map_err(|e| CliError::input(format!("{origin}: {}", e.msg)))
}

/// Deserialize `value`, the table at dotted key `prefix` ("" for the whole scene); errors
/// name the full dotted key and suggest the nearest valid key for a misspelt one.
pub fn deserialize_at<T: serde::de::DeserializeOwned>(value: toml::Value, prefix: &str) -> CliResult<T> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let path = e.path().to_string();
        let path = match (prefix, path.as_str()) {
            ("", _) => path,
            (p, "." | "") => p.to_string(),
            (p, rest) => format!("{p}.{rest}"),
        };
        let inner = e.into_inner().to_string();
        // toml appends "in `key`" / "for key `key`" on a new line; the path says it already.
        let inner = inner.lines().next().unwrap_or("").trim().to_string();
        let inner = match inner.find(" for key `") {
            Some(i) => inner[..i].to_string(),
            None => inner,
        };
        CliError::input(describe_serde_error(&path, &inner))
    })
}

fn describe_serde_error(path: &str, inner: &str) -> String {
    // "unknown field `dtt`, expected one of `scheme`, `dt`, ..."
    if let Some(rest) = inner.strip_prefix("unknown field `") {
        let (field, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let parent = path.rsplit_once('.').map(|(p, _)| p).unwrap_or("");
        let full = if path == "." || path.is_empty() {
            field.to_string()
        } else if path.ends_with(field) {
            path.to_string()
        } else if parent.is_empty() {
            format!("{path}.{field}")
        } else {
            path.to_string()
        };
        let prefix = match full.rsplit_once('.') {
            Some((p, _)) => format!("{p}."),
            None => String::new(),
        };
        let hint = match crate::error::nearest(field, expected.iter().copied()) {
            Some(c) => format!("; did you mean \"{prefix}{c}\"?"),
            None => String::new(),
        };
        return format!("unknown key \"{full}\"{hint} (valid keys here: {})", expected.join(", "));
    }
    if let Some(rest) = inner.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or(rest);
        let full = if path == "." || path.is_empty() { field.to_string() } else { format!("{path}.{field}") };
        return format!("missing required key \"{full}\"");
    }
    format!("key \"{path}\": {inner}")
}

/// Load, override, deserialize, validate and resolve a scene file.
pub fn load(path: &Path, overrides: &[String], models: Models) -> CliResult<Resolved> {
    let mut table = read_table(path)?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let scene = from_table(table, &format!("scene file {}", path.display()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    let origin = format!("scene file {}", path.display());
    let mut res =
        scene.resolve(&base, models).map_err(|e| CliError::input(format!("{origin}: {}", e.msg)))?;
    res.origin = origin;
    Ok(res)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = "[model]\nalpha = 1.0\n[domain]\nlength = [10.0]\ncells = [32]\n\
        [time]\ndt = 0.1\nsteps = 5\n[[initial.peakons]]\nposition = [2.0]\nheight = 1.0\n";

    fn scene(text: &str, sets: &[&str]) -> CliResult<Resolved> {
        let mut t: toml::Table = text.parse().unwrap();
        for s in sets {
            apply_override(&mut t, s)?;
        }
        from_table(t, "test")?.resolve(Path::new("/tmp"), crate::model::tests::MODELS)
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
    fn overrides_index_arrays_of_tables() {
        let r = scene(MIN, &["initial.peakons[0].height=2.5"]).unwrap();
        assert_eq!(r.scene.initial.peakons[0].height, Some(2.5));
        let e = scene(MIN, &["initial.peakons[3].height=1"]).unwrap_err();
        assert!(e.msg.contains("has 1 entries, so index 3 does not exist"), "{}", e.msg);
        let e = scene(MIN, &["time[0].dt=1"]).unwrap_err();
        assert!(e.msg.contains("time is not an array"), "{}", e.msg);
        let e = scene(MIN, &["initial.peakons[x].height=1"]).unwrap_err();
        assert!(e.msg.contains("expected name or name[index]"), "{}", e.msg);
    }
}
