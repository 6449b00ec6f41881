//! Scene files: the TOML schema, `--set` overrides, validation and resolution.
//!
//! A scene is read as a TOML table, overridden key by key (`--set a.b=value`), deserialized
//! into [`Scene`] (unknown keys rejected with the nearest valid key suggested, type errors
//! naming the dotted key), then checked value by value ([`Scene::resolve`]) and resolved
//! (defaults filled, relative paths made absolute against the scene file's folder).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::{suggestion, CliError, CliResult};
use super::limits::{check_memory, MAX_KEY_DEPTH, MAX_LOOP_POINTS, MAX_PEAKONS, MAX_PLOT_TIMES};

pub const MODELS: [&str; 1] = ["epdiff-h1"];
pub const BASES: [&str; 4] = ["bspline1", "bspline2", "bspline3", "bspline4"];
pub const FES: [&str; 1] = ["p1"];
pub const SOLVERS: [&str; 3] = ["fixed-point", "newton", "auto"];
pub const PREDICTORS: [&str; 3] = ["none", "linear", "quadratic"];
pub const LAYOUTS: [&str; 2] = ["lattice", "jittered"];
pub const PROFILES: [&str; 4] = ["sech2", "gaussian", "tophat", "constant"];
pub const FIELDS: [&str; 4] = ["q", "p", "u", "j"];
pub const DIAGNOSTICS: [&str; 5] = ["energy", "momentum", "pj", "circulation", "peakons"];
pub const PLOTS: [&str; 7] = ["u", "speed", "pj", "circulation", "loop", "line-elements", "energy"];

/// A whole scene file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-text title (shown by `vpm check`).
    #[serde(default)]
    pub title: String,
    pub model: Model,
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
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    #[serde(default = "default_model")]
    pub name: String,
    #[serde(default = "one")]
    pub alpha: f64,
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

fn default_model() -> String {
    "epdiff-h1".into()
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
fn one() -> f64 {
    1.0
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
    super::output::regular_file(path, "scene file")?;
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
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() > MAX_KEY_DEPTH {
        return Err(CliError::input(format!(
            "--set: key has {} dotted parts; scene keys have at most {MAX_KEY_DEPTH}",
            parts.len()
        )));
    }
    let mut cur = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(CliError::input(format!("--set {key}: {} is not a table", parts[..=i].join("."))))
            }
        };
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Deserialize a table into a scene; errors name the dotted key and suggest the nearest
/// valid key for a misspelt one.
pub fn from_table(table: toml::Table, origin: &str) -> CliResult<Scene> {
    let value = toml::Value::Table(table);
    serde_path_to_error::deserialize::<_, Scene>(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        // toml appends "in `key`" / "for key `key`" on a new line; the path says it already.
        let inner = inner.lines().next().unwrap_or("").trim().to_string();
        let inner = match inner.find(" for key `") {
            Some(i) => inner[..i].to_string(),
            None => inner,
        };
        let msg = describe_serde_error(&path, &inner);
        CliError::input(format!("{origin}: {msg}"))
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
        let hint = match super::error::nearest(field, expected.iter().copied()) {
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

/// Quantities every part of the program derives from a validated scene.
#[derive(Clone, Debug)]
pub struct Resolved {
    pub scene: Scene,
    pub dim: usize,
    pub degree: usize,
    pub steps: u64,
    pub every: u64,
    pub checkpoint_every: u64,
    pub fields: Fields,
    pub diag: Diags,
    pub plots: Vec<String>,
    pub plot_times: Vec<f64>,
    pub loop_plot_times: Vec<f64>,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Fields {
    pub q: bool,
    pub p: bool,
    pub u: bool,
    pub j: bool,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Diags {
    pub pj: bool,
    pub circulation: bool,
    pub peakons: bool,
}

impl Resolved {
    /// J is integrated (P·J, circulation, loops or the `j` field asked for).
    pub fn needs_j(&self) -> bool {
        self.fields.j || self.diag.pj || self.diag.circulation || self.needs_loops()
    }
    /// Circulation loops are built.
    pub fn needs_loops(&self) -> bool {
        self.diag.circulation || self.has_plot("loop") || self.has_plot("line-elements")
    }
    /// Every particle is advected (positions of zero-momentum particles are an output).
    pub fn needs_all_particles(&self) -> bool {
        self.fields.q || self.fields.j || self.scene.output.tracers
    }
    pub fn has_plot(&self, name: &str) -> bool {
        self.plots.iter().any(|p| p == name)
    }
    /// Grid-velocity plot snapshots are written.
    pub fn needs_u_plot_snapshots(&self) -> bool {
        self.has_plot("u") || self.has_plot("speed")
    }
    /// Step nearest time `t`, clamped to the run.
    pub fn step_of(&self, t: f64) -> u64 {
        let s = (t / self.scene.time.dt).round();
        if s <= 0.0 {
            0
        } else {
            (s as u64).min(self.steps)
        }
    }
    /// Steps at which plot snapshots are written (sorted, deduplicated).
    pub fn plot_steps(&self, loops: bool) -> Vec<u64> {
        let times = if loops { &self.loop_plot_times } else { &self.plot_times };
        let mut s: Vec<u64> = times.iter().map(|&t| self.step_of(t)).collect();
        s.sort_unstable();
        s.dedup();
        s
    }
    /// Final time.
    pub fn t_end(&self) -> f64 {
        self.steps as f64 * self.scene.time.dt
    }
}

fn check_names(key: &str, values: &[String], allowed: &[&str]) -> CliResult<()> {
    for v in values {
        check_name(key, v, allowed)?;
    }
    Ok(())
}

fn check_name(key: &str, v: &str, allowed: &[&str]) -> CliResult<()> {
    if allowed.contains(&v) {
        return Ok(());
    }
    Err(CliError::input(format!(
        "{key} = {v:?}: unknown name{}; allowed: {}",
        suggestion(v, allowed.iter().copied()),
        allowed.join(", ")
    )))
}

fn positive(key: &str, v: f64) -> CliResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CliError::input(format!("{key} = {v}: must be a positive finite number")))
    }
}

fn positive_int(key: &str, v: i64) -> CliResult<()> {
    if v > 0 {
        Ok(())
    } else {
        Err(CliError::input(format!("{key} = {v}: must be a positive integer")))
    }
}

fn check_len(key: &str, v: &[f64], dim: usize) -> CliResult<()> {
    if v.len() != dim {
        return Err(CliError::input(format!(
            "{key} has {} entries but the domain is {dim}-dimensional (domain.length has {dim}); give {dim}",
            v.len()
        )));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(CliError::input(format!("{key} contains {x}; entries must be finite numbers")));
    }
    Ok(())
}

impl Scene {
    /// Check every value; resolve defaults and relative paths against `base` (the scene
    /// file's folder).
    pub fn resolve(mut self, base: &Path) -> CliResult<Resolved> {
        check_name("model.name", &self.model.name, &MODELS)?;
        positive("model.alpha", self.model.alpha)?;
        let dim = self.domain.length.len();
        if dim == 0 || dim > 2 {
            return Err(CliError::input(format!(
                "domain.length has {dim} entries; the dimension must be 1 or 2 (one length per axis)"
            )));
        }
        if self.domain.cells.len() != dim {
            return Err(CliError::input(format!(
                "domain.cells has {} entries but domain.length has {dim}: give one cell count per axis",
                self.domain.cells.len()
            )));
        }
        for (a, &l) in self.domain.length.iter().enumerate() {
            positive(&format!("domain.length[{a}]"), l)?;
        }
        for (a, &n) in self.domain.cells.iter().enumerate() {
            positive_int(&format!("domain.cells[{a}]"), n)?;
            if n > 1 << 24 {
                return Err(CliError::input(format!("domain.cells[{a}] = {n}: at most {}", 1 << 24)));
            }
        }
        check_name("discretization.basis", &self.discretization.basis, &BASES)?;
        check_name("discretization.fe", &self.discretization.fe, &FES)?;
        let degree = BASES.iter().position(|b| *b == self.discretization.basis).unwrap() + 1;
        for (a, &n) in self.domain.cells.iter().enumerate() {
            if (n as usize) < degree + 1 {
                return Err(CliError::input(format!(
                    "domain.cells[{a}] = {n}: too small for basis {} (support width {}); need at least {} cells",
                    self.discretization.basis,
                    degree + 1,
                    degree + 1
                )));
            }
        }

        // Particles.
        let pa = &self.particles;
        check_name("particles.layout", &pa.layout, &LAYOUTS)?;
        if let Some(per) = &pa.per_axis {
            if per.len() != dim {
                return Err(CliError::input(format!(
                    "particles.per_axis has {} entries but the domain is {dim}-dimensional",
                    per.len()
                )));
            }
            for (a, &n) in per.iter().enumerate() {
                positive_int(&format!("particles.per_axis[{a}]"), n)?;
            }
            let total: f64 = per.iter().map(|&n| n as f64).product();
            if total > 1e9 {
                return Err(CliError::input(format!(
                    "particles.per_axis gives {total} particles; at most 1e9"
                )));
            }
        }
        {
            let nodes: f64 = self.domain.cells.iter().map(|&n| n as f64).product();
            let (particles, what) = match &pa.per_axis {
                Some(per) => (per.iter().map(|&n| n as f64).product(), "particles.per_axis"),
                // The default lattice: 2 per cell per axis.
                None => {
                    (nodes * 2f64.powi(dim as i32), "domain.cells (default particles.per_axis = 2 per cell)")
                }
            };
            check_memory(particles, nodes, what)?;
        }
        if !(pa.offset.is_finite() && (0.0..1.0).contains(&pa.offset)) {
            return Err(CliError::input(format!("particles.offset = {}: must be in [0, 1)", pa.offset)));
        }
        if !(pa.jitter.is_finite() && (0.0..=1.0).contains(&pa.jitter)) {
            return Err(CliError::input(format!("particles.jitter = {}: must be in [0, 1]", pa.jitter)));
        }

        // Initial conditions.
        let ini = &mut self.initial;
        match (&ini.q_file, &ini.p_file) {
            (Some(_), None) => {
                return Err(CliError::input("initial.q_file is given without initial.p_file: give both"))
            }
            (None, Some(_)) => {
                return Err(CliError::input("initial.p_file is given without initial.q_file: give both"))
            }
            _ => {}
        }
        for f in [&mut ini.q_file, &mut ini.p_file].into_iter().flatten() {
            let p = PathBuf::from(&*f);
            if p.is_relative() {
                *f = base.join(p).to_string_lossy().into_owned();
            }
        }
        for (i, pr) in ini.momentum.iter().enumerate() {
            let k = format!("initial.momentum[{i}]");
            check_name(&format!("{k}.profile"), &pr.profile, &PROFILES)?;
            check_len(&format!("{k}.amplitude"), &pr.amplitude, dim)?;
            match pr.profile.as_str() {
                "sech2" | "gaussian" => {
                    let c = pr.center.as_ref().ok_or_else(|| {
                        CliError::input(format!(
                            "{k}.center is missing: profile {:?} needs a center",
                            pr.profile
                        ))
                    })?;
                    check_len(&format!("{k}.center"), c, dim)?;
                    positive(&format!("{k}.width"), pr.width.unwrap_or(f64::NAN)).map_err(|_| {
                        CliError::input(format!(
                            "{k}.width = {}: profile {:?} needs a positive width",
                            pr.width.map_or("missing".into(), |w| w.to_string()),
                            pr.profile
                        ))
                    })?;
                }
                "tophat" => {
                    let lo = pr.lower.as_ref().ok_or_else(|| {
                        CliError::input(format!(
                            "{k}.lower is missing: profile \"tophat\" needs lower and upper"
                        ))
                    })?;
                    let hi = pr.upper.as_ref().ok_or_else(|| {
                        CliError::input(format!(
                            "{k}.upper is missing: profile \"tophat\" needs lower and upper"
                        ))
                    })?;
                    check_len(&format!("{k}.lower"), lo, dim)?;
                    check_len(&format!("{k}.upper"), hi, dim)?;
                    if lo.iter().zip(hi).any(|(a, b)| a >= b) {
                        return Err(CliError::input(format!(
                            "{k}: lower = {lo:?} must be below upper = {hi:?} on every axis"
                        )));
                    }
                }
                _ => {}
            }
        }
        for (i, pk) in ini.peakons.iter().enumerate() {
            let k = format!("initial.peakons[{i}]");
            check_len(&format!("{k}.position"), &pk.position, dim)?;
            match (&pk.momentum, pk.height) {
                (Some(m), None) => check_len(&format!("{k}.momentum"), m, dim)?,
                (None, Some(h)) => {
                    if dim != 1 {
                        return Err(CliError::input(format!(
                            "{k}.height: only for 1D scenes; give {k}.momentum = [..] in {dim}D"
                        )));
                    }
                    if !h.is_finite() {
                        return Err(CliError::input(format!("{k}.height = {h}: must be finite")));
                    }
                }
                _ => return Err(CliError::input(format!("{k}: give exactly one of momentum or height"))),
            }
        }
        if ini.q_file.is_none() && ini.momentum.is_empty() && ini.peakons.is_empty() {
            return Err(CliError::input(
                "no initial condition: give initial.q_file and initial.p_file, [[initial.momentum]] profiles or [[initial.peakons]]",
            ));
        }

        // Time.
        crate::cli::check_scheme(&self.time.scheme)?;
        positive("time.dt", self.time.dt)?;
        let steps = match (self.time.steps, self.time.t_end) {
            (Some(s), None) => {
                positive_int("time.steps", s)?;
                s as u64
            }
            (None, Some(t)) => {
                positive("time.t_end", t)?;
                let s = (t / self.time.dt - 1e-9).ceil();
                if s > 1e12 {
                    return Err(CliError::input(format!("time.t_end / time.dt = {s} steps: too many")));
                }
                s.max(1.0) as u64
            }
            (Some(_), Some(_)) => {
                return Err(CliError::input("time.steps and time.t_end are both given: give one of them"))
            }
            (None, None) => return Err(CliError::input("missing time.steps (or time.t_end)")),
        };

        // Solver.
        check_name("solver.kind", &self.solver.kind, &SOLVERS)?;
        check_name("solver.predictor", &self.solver.predictor, &PREDICTORS)?;
        positive("solver.tol", self.solver.tol)?;
        positive_int("solver.max_iter", self.solver.max_iter)?;
        if self.solver.anderson_depth < 0 {
            return Err(CliError::input(format!(
                "solver.anderson_depth = {}: must be 0 or more",
                self.solver.anderson_depth
            )));
        }

        // Output.
        let o = &mut self.output;
        positive_int("output.every", o.every)?;
        if let Some(c) = o.checkpoint_every {
            positive_int("output.checkpoint_every", c)?;
        }
        check_names("output.fields", &o.fields, &FIELDS)?;
        check_names("output.diagnostics", &o.diagnostics, &DIAGNOSTICS)?;
        check_names("output.plots", &o.plots, &PLOTS)?;
        if o.pj_sample < 0 {
            return Err(CliError::input(format!("output.pj_sample = {}: must be 0 or more", o.pj_sample)));
        }
        positive_int("output.peakons_max", o.peakons_max)?;
        if o.peakons_max > MAX_PEAKONS {
            return Err(CliError::input(format!(
                "output.peakons_max = {}: at most {MAX_PEAKONS}",
                o.peakons_max
            )));
        }
        if o.plot_times.len() > MAX_PLOT_TIMES {
            return Err(CliError::input(format!(
                "output.plot_times has {} times: at most {MAX_PLOT_TIMES}",
                o.plot_times.len()
            )));
        }
        for &t in &o.plot_times {
            if !(t.is_finite() && t >= 0.0) {
                return Err(CliError::input(format!("output.plot_times contains {t}: times must be >= 0")));
            }
        }
        if let Some(d) = &mut o.dir {
            let p = PathBuf::from(&*d);
            if p.is_relative() {
                *d = base.join(p).to_string_lossy().into_owned();
            }
        }
        for (i, l) in o.loops.iter().enumerate() {
            let k = format!("output.loops[{i}]");
            if dim != 2 {
                return Err(CliError::input(format!("{k}: circulation loops need a 2D domain")));
            }
            check_len(&format!("{k}.center"), &l.center, dim)?;
            positive(&format!("{k}.radius"), l.radius)?;
            if l.points < 3 {
                return Err(CliError::input(format!("{k}.points = {}: need at least 3", l.points)));
            }
            if l.points > MAX_LOOP_POINTS {
                return Err(CliError::input(format!("{k}.points = {}: at most {MAX_LOOP_POINTS}", l.points)));
            }
        }
        let has = |list: &[String], n: &str| list.iter().any(|x| x == n);
        let fields = Fields {
            q: has(&o.fields, "q"),
            p: has(&o.fields, "p"),
            u: has(&o.fields, "u"),
            j: has(&o.fields, "j"),
        };
        let mut diag = Diags {
            pj: has(&o.diagnostics, "pj") || has(&o.plots, "pj"),
            circulation: has(&o.diagnostics, "circulation") || has(&o.plots, "circulation"),
            peakons: has(&o.diagnostics, "peakons"),
        };
        for (name, needs2) in [("speed", true), ("loop", true), ("line-elements", true), ("u", false)] {
            if has(&o.plots, name) && (dim == 2) != needs2 {
                return Err(CliError::input(format!(
                    "output.plots = {name:?}: this plot is for {}D scenes; the domain is {dim}D",
                    if needs2 { 2 } else { 1 }
                )));
            }
        }
        if diag.circulation && dim != 2 {
            return Err(CliError::input("output.diagnostics = \"circulation\": needs a 2D domain"));
        }
        if diag.peakons && dim != 1 {
            return Err(CliError::input("output.diagnostics = \"peakons\": needs a 1D domain"));
        }
        let loops_needed = diag.circulation || has(&o.plots, "loop") || has(&o.plots, "line-elements");
        if loops_needed && o.loops.is_empty() {
            let l = &self.domain.length;
            o.loops.push(LoopSpec {
                center: vec![0.5 * l[0], 0.5 * l[1]],
                radius: 0.25 * l[0].min(l[1]),
                points: 64,
            });
        }
        diag.circulation |= loops_needed;
        let t_end = steps as f64 * self.time.dt;
        let even = |n: usize| -> Vec<f64> { (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect() };
        let plot_times = if o.plot_times.is_empty() { even(4) } else { o.plot_times.clone() };
        let loop_plot_times = if o.plot_times.is_empty() { even(9) } else { o.plot_times.clone() };
        let plots = o.plots.clone();
        let every = o.every as u64;
        let checkpoint_every = o.checkpoint_every.map_or(every, |c| c as u64);
        Ok(Resolved {
            scene: self,
            dim,
            degree,
            steps,
            every,
            checkpoint_every,
            fields,
            diag,
            plots,
            plot_times,
            loop_plot_times,
        })
    }

    /// The scene as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scene serializes")
    }
}

/// Load, override, deserialize, validate and resolve a scene file.
pub fn load(path: &Path, overrides: &[String]) -> CliResult<Resolved> {
    let mut table = read_table(path)?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let scene = from_table(table, &format!("scene file {}", path.display()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    scene.resolve(&base).map_err(|e| CliError::input(format!("scene file {}: {}", path.display(), e.msg)))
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
        from_table(t, "test")?.resolve(Path::new("/tmp"))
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
}
