//! Scene validation and resolution: every value checked with a message naming its key,
//! defaults filled, relative paths made absolute against the scene file's folder, the model
//! configured by its plugin.

use std::path::Path;
use std::sync::Arc;

use super::*;
use crate::dispatch::Generic;
use crate::error::{suggestion, CliError, CliResult, EXIT_INPUT};
use crate::limits::{self, MemoryNeed, MAX_LOOP_POINTS, MAX_PLOT_TIMES};
use crate::model::{positive, Configured, DynLagrangian, Model, ModelFor};
use crate::outputs::short;
use crate::program::{Program, SceneRules, SectionContext};
use vpm::{Grid, Predictor, SolverKind, SolverParams};

use super::checks::{check_len, check_name, check_names, positive_int};
use super::initial::{absolute, resolve_initial, InitialSpec};

/// Quantities every part of the program derives from a validated scene.
#[derive(Clone, Debug)]
pub struct Resolved {
    pub scene: Scene,
    /// The initial condition's profiles and point particles, checked and typed.
    pub initial: InitialSpec,
    /// The stage solver's parameters (`[solver]`), checked.
    pub solver: SolverParams,
    /// The model (its name, diagnostics and results).
    pub kind: &'static dyn Model,
    /// The configured model.
    pub model: Arc<dyn Configured>,
    pub dim: usize,
    pub degree: usize,
    pub steps: u64,
    pub every: u64,
    pub checkpoint_every: u64,
    /// Particles carry masses (the model has an advected density).
    pub masses: bool,
    pub fields: Fields,
    pub diag: Diags,
    pub plots: Vec<String>,
    pub plot_times: Vec<f64>,
    pub loop_plot_times: Vec<f64>,
    /// Where the scene came from ("scene file PATH"; empty for a table built in code).
    pub origin: String,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Fields {
    pub q: bool,
    pub p: bool,
    pub u: bool,
    pub j: bool,
    pub rho: bool,
}

#[derive(Clone, Debug, Default)]
pub struct Diags {
    pub pj: bool,
    pub circulation: bool,
    /// The model's own diagnostics asked for, in scene order.
    pub model: Vec<String>,
}

impl Resolved {
    /// An input error found after the scene was read (the initial condition, the model
    /// build) with the scene file named in front, as the parser's own errors are.
    pub fn in_scene(&self, e: CliError) -> CliError {
        if e.code != EXIT_INPUT || self.origin.is_empty() || e.msg.starts_with(&self.origin) {
            return e;
        }
        CliError { code: e.code, msg: format!("{}: {}", self.origin, e.msg) }
    }
    /// J is integrated (P·J, circulation, loops or the `j` field asked for).
    pub fn needs_j(&self) -> bool {
        self.fields.j || self.diag.pj || self.diag.circulation || self.needs_loops()
    }
    /// Circulation loops are built.
    pub fn needs_loops(&self) -> bool {
        self.diag.circulation || self.has_plot("loop") || self.has_plot("line-elements")
    }
    /// Every particle is advected (positions of zero-momentum particles are an output, or
    /// masses make every particle part of the dynamics).
    pub fn needs_all_particles(&self) -> bool {
        self.masses || self.fields.q || self.fields.j || self.scene.output.tracers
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
    /// Grid nodes.
    pub fn nodes(&self) -> f64 {
        self.scene.domain.cells.iter().map(|&n| n as f64).product()
    }
    /// The estimated peak memory of this scene's run with `particles` integrated particles
    /// ([`limits::estimate`]); `vpm check` prints it, the run is refused above the machine's.
    pub fn memory_need(&self, particles: f64) -> MemoryNeed {
        limits::estimate(
            self.dim,
            &self.scene.time.scheme,
            self.masses,
            self.needs_j(),
            particles,
            self.nodes(),
        )
    }
    /// Final time.
    pub fn t_end(&self) -> f64 {
        self.steps as f64 * self.scene.time.dt
    }
    /// Run `g` for this scene's dimension and basis ([`crate::dispatch()`]).
    pub fn dispatch<G: Generic>(&self, g: G) -> CliResult<G::Output> {
        crate::dispatch::dispatch(self.dim, self.degree, g)
            .map_err(|e| CliError::input(format!("domain / discretization.basis: {e}")))
    }
    /// The model's Lagrangian on `grid`.
    pub fn lagrangian<const D: usize>(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>>
    where
        dyn Configured: ModelFor<D>,
    {
        ModelFor::<D>::lagrangian(self.model.as_ref(), grid)
    }
}

impl Scene {
    /// Check every value; resolve defaults and relative paths against `base` (the scene
    /// file's folder); configure the model from `models`.
    pub fn resolve(mut self, base: &Path, program: Program) -> CliResult<Resolved> {
        let (kind, model) = configure_model(&mut self.model, program)?;
        let (dim, degree) = resolve_domain(&self)?;
        model.check_dimension(dim)?;
        super::correction::check_correction(&self, model.as_ref(), dim)?;
        check_particles(&self, dim)?;
        let mut rules = SceneRules::default();
        let ctx = SectionContext { dim, model_name: kind.name(), model: model.as_ref(), base };
        for (name, table) in self.sections.iter_mut() {
            let command = program.section_owner(name).ok_or_else(|| {
                CliError::input(format!("[{name}]: no command of this program reads this section"))
            })?;
            *table = command.resolve_section(table, &ctx)?;
            rules = command.rules();
        }
        let initial =
            resolve_initial(&mut self, base, dim, kind.name(), (kind, model.as_ref()), rules.needs_initial)?;
        if let Some(t) =
            rules.default_t_end.filter(|_| self.time.steps.is_none() && self.time.t_end.is_none())
        {
            self.time.t_end = Some(t);
        }
        let steps = resolve_steps(&self)?;
        let solver = resolve_solver(&self)?;
        let out = resolve_output(&mut self, base, dim, steps, kind, model.as_ref())?;
        let every = self.output.every as u64;
        let checkpoint_every = self.output.checkpoint_every.map_or(every, |c| c as u64);
        let masses = model.needs_mass();
        let res = Resolved {
            scene: self,
            initial,
            solver,
            kind,
            model,
            dim,
            degree,
            steps,
            every,
            checkpoint_every,
            masses,
            fields: out.fields,
            diag: out.diag,
            plots: out.plots,
            plot_times: out.plot_times,
            loop_plot_times: out.loop_plot_times,
            origin: String::new(),
        };
        // Before a particle exists: a lattice the machine cannot hold is refused here (the
        // integrated particles are counted again at the start of the run).
        if res.scene.initial.q_file.is_none() {
            let (particles, what) = match &res.scene.particles.per_axis {
                Some(per) => (per.iter().map(|&n| n as f64).product(), "particles.per_axis"),
                // The default lattice: 2 per cell per axis.
                None => (
                    res.nodes() * 2f64.powi(dim as i32),
                    "domain.cells (default particles.per_axis = 2 per cell)",
                ),
            };
            limits::check_memory(res.memory_need(particles), what)?;
        }
        Ok(res)
    }

    /// The scene as TOML text.
    pub fn to_toml(&self) -> String {
        let mut text = toml::to_string(self).expect("scene serializes");
        for (name, table) in &self.sections {
            let one = toml::Table::from_iter([(name.clone(), toml::Value::Table(table.clone()))]);
            text.push('\n');
            text.push_str(&toml::to_string(&one).expect("section serializes"));
        }
        text
    }
}

/// Configure the model named by `model.name` (default: the program's
/// [`Program::default_model`]) from the rest of the table, which is replaced by its resolved
/// keys.
fn configure_model(
    table: &mut toml::Table,
    program: Program,
) -> CliResult<(&'static dyn Model, Arc<dyn Configured>)> {
    let name = match table.get("name") {
        None => program.default_model.map(str::to_string).ok_or_else(|| {
            CliError::input(format!(
                "model.name: missing; name the scene's model (one of: {})",
                program.model_names().collect::<Vec<_>>().join(", ")
            ))
        })?,
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(CliError::input(format!("model.name = {v}: must be a string (a model name)"))),
    };
    let model = program.model(&name)?;
    let mut keys = table.clone();
    keys.remove("name");
    let configured: Arc<dyn Configured> = Arc::from(model.configure(&keys)?);
    let mut resolved = toml::Table::new();
    resolved.insert("name".into(), toml::Value::String(name));
    resolved.extend(configured.table());
    *table = resolved;
    Ok((model, configured))
}

/// `(dimension, basis degree)`; the domain and discretization checked.
fn resolve_domain(sc: &Scene) -> CliResult<(usize, usize)> {
    let dim = sc.domain.length.len();
    if !crate::dispatch::DIMENSIONS.contains(&dim) {
        return Err(CliError::input(format!(
            "domain.length has {dim} entries; the dimension must be {} (one length per axis)",
            crate::dispatch::dimensions_in_words()
        )));
    }
    if sc.domain.cells.len() != dim {
        return Err(CliError::input(format!(
            "domain.cells has {} entries but domain.length has {dim}: give one cell count per axis",
            sc.domain.cells.len()
        )));
    }
    for (a, &l) in sc.domain.length.iter().enumerate() {
        positive(&format!("domain.length[{a}]"), l)?;
    }
    for (a, &n) in sc.domain.cells.iter().enumerate() {
        positive_int(&format!("domain.cells[{a}]"), n)?;
        if n > 1 << 24 {
            return Err(CliError::input(format!("domain.cells[{a}] = {n}: at most {}", 1 << 24)));
        }
        check_spacing(a, sc.domain.length[a], n)?;
    }
    check_name("discretization.basis", &sc.discretization.basis, &BASES)?;
    let degree = BASES.iter().position(|b| *b == sc.discretization.basis).unwrap() + 1;
    for (a, &n) in sc.domain.cells.iter().enumerate() {
        if (n as usize) < degree + 1 {
            return Err(CliError::input(format!(
                "domain.cells[{a}] = {n}: too small for basis {} (support width {}); need at least {} cells",
                sc.discretization.basis,
                degree + 1,
                degree + 1
            )));
        }
    }

    Ok((dim, degree))
}

/// The grid spacing h = L/n must keep the discrete operators in double precision's range:
/// cell volumes h^D, stencils 1/h² and their products with α² stay finite and normal.
pub const SPACING_RANGE: (f64, f64) = (1e-100, 1e100);

fn check_spacing(a: usize, length: f64, cells: i64) -> CliResult<()> {
    let h = length / cells as f64;
    let (lo, hi) = SPACING_RANGE;
    if h < lo || h > hi {
        return Err(CliError::input(format!(
            "domain.length[{a}] = {}: with domain.cells[{a}] = {cells} the grid spacing is h = {}, outside [{}, {}] where the discrete operators (volumes h^D, stencils 1/h²) stay in double precision's range; rescale the problem's units",
            short(length),
            short(h),
            short(lo),
            short(hi)
        )));
    }
    Ok(())
}

fn check_particles(sc: &Scene, dim: usize) -> CliResult<()> {
    let pa = &sc.particles;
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
            return Err(CliError::input(format!("particles.per_axis gives {total} particles; at most 1e9")));
        }
    }
    if !(pa.offset.is_finite() && (0.0..1.0).contains(&pa.offset)) {
        return Err(CliError::input(format!("particles.offset = {}: must be in [0, 1)", pa.offset)));
    }
    if !(pa.jitter.is_finite() && (0.0..=1.0).contains(&pa.jitter)) {
        return Err(CliError::input(format!("particles.jitter = {}: must be in [0, 1]", pa.jitter)));
    }

    Ok(())
}

fn resolve_steps(sc: &Scene) -> CliResult<u64> {
    check_scheme(&sc.time.scheme)?;
    positive("time.dt", sc.time.dt)?;
    let steps = match (sc.time.steps, sc.time.t_end) {
        (Some(s), None) => {
            positive_int("time.steps", s)?;
            s as u64
        }
        (None, Some(t)) => {
            positive("time.t_end", t)?;
            let s = (t / sc.time.dt - 1e-9).ceil();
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
    Ok(steps)
}

/// The stage solver's parameters (`[solver]`), checked.
fn resolve_solver(sc: &Scene) -> CliResult<SolverParams> {
    let s = &sc.solver;
    let unknown = |key: &str, v: &str, allowed: &[&str]| {
        check_name(key, v, allowed).err().unwrap_or_else(|| {
            CliError::input(format!("{key} = {v:?}: not known to this build of the library"))
        })
    };
    let kind = SolverKind::from_name(&s.kind).ok_or_else(|| unknown("solver.kind", &s.kind, &SOLVERS))?;
    let predictor = Predictor::from_name(&s.predictor)
        .ok_or_else(|| unknown("solver.predictor", &s.predictor, &PREDICTORS))?;
    positive("solver.tol", s.tol)?;
    positive_int("solver.max_iter", s.max_iter)?;
    if s.anderson_depth < 0 {
        return Err(CliError::input(format!(
            "solver.anderson_depth = {}: must be 0 or more",
            s.anderson_depth
        )));
    }
    let params = SolverParams {
        kind,
        tol: s.tol,
        max_iter: s.max_iter as usize,
        anderson_depth: s.anderson_depth as usize,
        predictor,
        ..SolverParams::default()
    };
    params.validate().map_err(|e| CliError::input(format!("solver.{} {}", e.field(), e.reason())))?;
    Ok(params)
}

/// Check a scheme name.
pub fn check_scheme(name: &str) -> CliResult<()> {
    if vpm::Scheme::by_name(name).is_ok() {
        return Ok(());
    }
    Err(CliError::input(format!(
        "time.scheme = {name:?}: unknown scheme{}; allowed: {}",
        suggestion(name, vpm::Scheme::NAMES.iter().copied()),
        vpm::Scheme::NAMES.join(", ")
    )))
}

/// What the output section resolves to.
struct ResolvedOutput {
    fields: Fields,
    diag: Diags,
    plots: Vec<String>,
    plot_times: Vec<f64>,
    loop_plot_times: Vec<f64>,
}

fn check_output_values(o: &Output, lengths: &[f64], model: &dyn Model) -> CliResult<()> {
    let dim = lengths.len();
    positive_int("output.every", o.every)?;
    if let Some(c) = o.checkpoint_every {
        positive_int("output.checkpoint_every", c)?;
    }
    check_names("output.fields", &o.fields, &FIELDS)?;
    let mut diagnostics: Vec<&str> = DIAGNOSTICS.to_vec();
    diagnostics.extend(model.diagnostics().iter().map(|d| d.name));
    check_names("output.diagnostics", &o.diagnostics, &diagnostics)?;
    check_names("output.plots", &o.plots, &PLOTS)?;
    if let Some(s) = &o.map_scale {
        check_name("output.map_scale", s, &["shared", "per-panel"])?;
    }
    if o.pj_sample < 0 {
        return Err(CliError::input(format!("output.pj_sample = {}: must be 0 or more", o.pj_sample)));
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
    for (i, l) in o.loops.iter().enumerate() {
        let k = format!("output.loops[{i}]");
        if dim < 2 {
            return Err(CliError::input(format!("{k}: circulation loops need a 2D or 3D domain")));
        }
        check_len(&format!("{k}.center"), &l.center, dim)?;
        check_loop_normal(&k, l.normal.as_deref(), dim)?;
        positive(&format!("{k}.radius"), l.radius)?;
        let fit = 0.5 * lengths.iter().copied().fold(f64::INFINITY, f64::min);
        if l.radius >= fit {
            return Err(CliError::input(format!(
                "{k}.radius = {}: the loop must fit in the periodic box (radius < min(domain.length)/2 = {}); a larger circle overlaps its own periodic images",
                short(l.radius),
                short(fit)
            )));
        }
        if l.points < 3 {
            return Err(CliError::input(format!("{k}.points = {}: need at least 3", l.points)));
        }
        if l.points > MAX_LOOP_POINTS {
            return Err(CliError::input(format!("{k}.points = {}: at most {MAX_LOOP_POINTS}", l.points)));
        }
    }
    Ok(())
}

/// A loop's `normal`: 3D only, three finite entries, not all zero.
fn check_loop_normal(k: &str, normal: Option<&[f64]>, dim: usize) -> CliResult<()> {
    let Some(n) = normal else { return Ok(()) };
    if dim != 3 {
        return Err(CliError::input(format!(
            "{k}.normal: only for 3D domains (a {dim}D loop lies in the plane of the domain)"
        )));
    }
    check_len(&format!("{k}.normal"), n, 3)?;
    let len = n.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(len.is_finite() && len > 0.0) {
        return Err(CliError::input(format!(
            "{k}.normal = [{}]: must be a finite vector of non-zero length (the circle's plane is normal to it)",
            n.iter().map(|&x| short(x)).collect::<Vec<_>>().join(", ")
        )));
    }
    Ok(())
}

/// Which outputs need which dimension and masses.
fn check_output_fit(o: &Output, dim: usize, masses: bool) -> CliResult<()> {
    let has = |list: &[String], n: &str| list.iter().any(|x| x == n);
    // The dimension of each plot's scenes (the time series `pj`, `circulation`, `energy`
    // have none).
    for (name, dims, words) in [
        ("speed", &[2, 3][..], "2D and 3D"),
        ("density", &[2, 3], "2D and 3D"),
        ("loop", &[2], "2D"),
        ("line-elements", &[2], "2D"),
        ("u", &[1], "1D"),
        ("rho", &[1], "1D"),
    ] {
        if has(&o.plots, name) && !dims.contains(&dim) {
            return Err(CliError::input(format!(
                "output.plots = {name:?}: this plot is for {words} scenes; the domain is {dim}D"
            )));
        }
    }
    if !masses {
        let what = [("fields", &o.fields, "rho"), ("diagnostics", &o.diagnostics, "mass")]
            .into_iter()
            .chain([("plots", &o.plots, "rho"), ("plots", &o.plots, "density")])
            .find(|(_, list, n)| has(list, n));
        if let Some((key, _, n)) = what {
            return Err(CliError::input(format!(
                "output.{key} = {n:?}: needs particle masses (a model with an advected density)"
            )));
        }
    }
    if has(&o.diagnostics, "circulation") && dim < 2 {
        return Err(CliError::input("output.diagnostics = \"circulation\": needs a 2D or 3D domain"));
    }
    Ok(())
}

fn resolve_output(
    sc: &mut Scene,
    base: &Path,
    dim: usize,
    steps: u64,
    kind: &dyn Model,
    model: &dyn Configured,
) -> CliResult<ResolvedOutput> {
    check_output_values(&sc.output, &sc.domain.length, kind)?;
    check_output_fit(&sc.output, dim, model.needs_mass())?;
    let o = &mut sc.output;
    if let Some(d) = &mut o.dir {
        absolute(base, "output.dir", d)?;
    }
    let has = |list: &[String], n: &str| list.iter().any(|x| x == n);
    let fields = Fields {
        q: has(&o.fields, "q"),
        p: has(&o.fields, "p"),
        u: has(&o.fields, "u"),
        j: has(&o.fields, "j"),
        rho: has(&o.fields, "rho"),
    };
    let loops_needed = has(&o.diagnostics, "circulation")
        || has(&o.plots, "circulation")
        || has(&o.plots, "loop")
        || has(&o.plots, "line-elements");
    if loops_needed && o.loops.is_empty() {
        let l = &sc.domain.length;
        o.loops.push(LoopSpec {
            center: l.iter().map(|x| 0.5 * x).collect(),
            radius: 0.25 * l[0].min(l[1]),
            normal: None,
            points: 64,
        });
    }
    let own = kind.diagnostics();
    let diag = Diags {
        pj: has(&o.diagnostics, "pj") || has(&o.plots, "pj"),
        circulation: loops_needed,
        model: o.diagnostics.iter().filter(|d| own.iter().any(|x| x.name == d.as_str())).cloned().collect(),
    };
    for d in &diag.model {
        model.check_diagnostic(d, dim)?;
    }
    let t_end = steps as f64 * sc.time.dt;
    let even = |n: usize| -> Vec<f64> { (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect() };
    let plot_times = if o.plot_times.is_empty() { even(4) } else { o.plot_times.clone() };
    let loop_plot_times = if o.plot_times.is_empty() { even(9) } else { o.plot_times.clone() };
    Ok(ResolvedOutput { fields, diag, plots: o.plots.clone(), plot_times, loop_plot_times })
}
