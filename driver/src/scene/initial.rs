//! The initial-condition keys of a scene: momentum and density profiles, particle and mass
//! files, point particles — each checked against the dimension and the model (masses
//! exactly when the model has an advected density).

use std::path::{Path, PathBuf};

use super::checks::{check_len, check_name};
use super::{DensityProfile, Initial, Peakon, Scene, DENSITY_PROFILES, PROFILES};
use crate::error::{suggestion, CliError, CliResult};
use crate::model::{Configured, Model};

/// The shape of a profile, checked: what its table's `profile`, `center`, `width`, `lower`
/// and `upper` say.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Everywhere.
    Constant,
    /// $\exp(-|x - c|^2 / (2 w^2))$.
    Gaussian { center: Vec<f64>, width: f64 },
    /// $\operatorname{sech}^2(|x - c| / w)$.
    Sech2 { center: Vec<f64>, width: f64 },
    /// 1 inside `lower < x < upper`.
    TopHat { lower: Vec<f64>, upper: Vec<f64> },
}

/// A `[[initial.momentum]]` profile, checked: a vector amplitude (length d) times a shape.
#[derive(Clone, Debug, PartialEq)]
pub struct MomentumSpec {
    pub amplitude: Vec<f64>,
    pub shape: Shape,
}

/// A `[[initial.density]]` profile, checked.
#[derive(Clone, Debug, PartialEq)]
pub enum DensitySpec {
    /// `amplitude` times a momentum profile's shape.
    Shape { amplitude: f64, shape: Shape },
    /// `amplitude` where `x[axis] < position` (a dam on `[0, position)`).
    Step { amplitude: f64, position: f64, axis: usize },
    /// `amplitude · cos(2π n·x/L + phase)`.
    Wave { amplitude: f64, mode: Vec<i64>, phase: f64 },
}

/// A `[[initial.peakons]]` particle, checked: its position and momentum (length d each).
#[derive(Clone, Debug, PartialEq)]
pub struct PointSpec {
    pub position: Vec<f64>,
    pub momentum: Vec<f64>,
}

/// The profile and point-particle tables of `[initial]`, checked against the dimension and
/// the model (the files stay in [`crate::scene::Initial`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InitialSpec {
    pub momentum: Vec<MomentumSpec>,
    pub density: Vec<DensitySpec>,
    pub peakons: Vec<PointSpec>,
}

/// The shape keys of a profile (`center`/`width` or `lower`/`upper`), as `key` reports them.
fn check_shape(
    k: &str,
    profile: &str,
    center: &Option<Vec<f64>>,
    width: Option<f64>,
    bounds: (&Option<Vec<f64>>, &Option<Vec<f64>>),
    dim: usize,
) -> CliResult<Shape> {
    match profile {
        "sech2" | "gaussian" => {
            let c = center.as_ref().ok_or_else(|| {
                CliError::input(format!("{k}.center is missing: profile {profile:?} needs a center"))
            })?;
            check_len(&format!("{k}.center"), c, dim)?;
            let w = width.filter(|w| w.is_finite() && *w > 0.0).ok_or_else(|| {
                CliError::input(format!(
                    "{k}.width = {}: profile {profile:?} needs a positive width",
                    width.map_or("missing".into(), |w| w.to_string()),
                ))
            })?;
            Ok(if profile == "sech2" {
                Shape::Sech2 { center: c.clone(), width: w }
            } else {
                Shape::Gaussian { center: c.clone(), width: w }
            })
        }
        "tophat" => {
            let missing = |which: &str| {
                CliError::input(format!("{k}.{which} is missing: profile \"tophat\" needs lower and upper"))
            };
            let lo = bounds.0.as_ref().ok_or_else(|| missing("lower"))?;
            let hi = bounds.1.as_ref().ok_or_else(|| missing("upper"))?;
            check_len(&format!("{k}.lower"), lo, dim)?;
            check_len(&format!("{k}.upper"), hi, dim)?;
            if lo.iter().zip(hi).any(|(a, b)| a >= b) {
                return Err(CliError::input(format!(
                    "{k}: lower = {lo:?} must be below upper = {hi:?} on every axis"
                )));
            }
            Ok(Shape::TopHat { lower: lo.clone(), upper: hi.clone() })
        }
        _ => Ok(Shape::Constant),
    }
}

/// Make a relative path absolute against the scene file's folder `base`.
/// A folder whose name is not UTF-8 cannot stand in a TOML string: that is an input error
/// naming `key`, never a path with its bytes replaced (a file then not found).
pub fn absolute(base: &Path, key: &str, f: &mut String) -> CliResult<()> {
    let p = PathBuf::from(&*f);
    if p.is_relative() {
        let joined = base.join(p);
        let Some(text) = joined.to_str() else {
            return Err(CliError::input(format!(
                "{key} = {f:?}: relative to the scene file's folder {}, whose name is not UTF-8 text; give an absolute path or move the scene",
                base.display()
            )));
        };
        *f = text.to_string();
    }
    Ok(())
}

/// Momenta, masses and point particles: each profile and file key checked against the
/// dimension and the model (masses exactly when the model has an advected density), the
/// profiles and point particles returned typed; an initial condition must be given when
/// `needs_initial`.
pub(super) fn resolve_initial(
    sc: &mut Scene,
    base: &Path,
    dim: usize,
    name: &str,
    (kind, model): (&dyn Model, &dyn Configured),
    needs_initial: bool,
) -> CliResult<InitialSpec> {
    let ini = &mut sc.initial;
    match (&ini.q_file, &ini.p_file) {
        (Some(_), None) => {
            return Err(CliError::input("initial.q_file is given without initial.p_file: give both"))
        }
        (None, Some(_)) => {
            return Err(CliError::input("initial.p_file is given without initial.q_file: give both"))
        }
        _ => {}
    }
    for (key, f) in [
        ("initial.q_file", &mut ini.q_file),
        ("initial.p_file", &mut ini.p_file),
        ("initial.m_file", &mut ini.m_file),
    ] {
        if let Some(f) = f {
            absolute(base, key, f)?;
        }
    }
    let mut spec = InitialSpec::default();
    for (i, pr) in ini.momentum.iter().enumerate() {
        let k = format!("initial.momentum[{i}]");
        check_name(&format!("{k}.profile"), &pr.profile, &PROFILES)?;
        check_len(&format!("{k}.amplitude"), &pr.amplitude, dim)?;
        let shape = check_shape(&k, &pr.profile, &pr.center, pr.width, (&pr.lower, &pr.upper), dim)?;
        spec.momentum.push(MomentumSpec { amplitude: pr.amplitude.clone(), shape });
    }
    spec.density = check_density(ini, dim)?;
    check_masses(ini, name, model, needs_initial)?;
    for (i, pk) in ini.peakons.iter().enumerate() {
        spec.peakons.push(point(&format!("initial.peakons[{i}]"), pk, dim, (kind, model))?);
    }
    if needs_initial && !has_initial(ini) {
        return Err(CliError::input(
            "no initial condition: give initial.q_file and initial.p_file, [[initial.momentum]] profiles, [[initial.density]] profiles or [[initial.peakons]]",
        ));
    }
    Ok(spec)
}

/// A point particle `k`: its position, and its momentum given either as `momentum` or by the
/// model's own keys ([`Model::point_keys`]), which the model converts.
fn point(
    k: &str,
    pk: &Peakon,
    dim: usize,
    (kind, model): (&dyn Model, &dyn Configured),
) -> CliResult<PointSpec> {
    check_len(&format!("{k}.position"), &pk.position, dim)?;
    let own: Vec<&str> = kind.point_keys().iter().map(|d| d.key).collect();
    let mut allowed = vec!["position", "momentum"];
    allowed.extend(&own);
    for key in pk.model_keys.keys() {
        if !own.contains(&key.as_str()) {
            return Err(CliError::input(format!(
                "{k}.{key}: unknown key{}; a point particle{} takes: {}",
                suggestion(key, allowed.iter().copied()),
                if own.is_empty() { String::new() } else { format!(" in model {:?}", kind.name()) },
                allowed.join(", ")
            )));
        }
    }
    let momentum = match (&pk.momentum, pk.model_keys.is_empty()) {
        (Some(m), true) => {
            check_len(&format!("{k}.momentum"), m, dim)?;
            m.clone()
        }
        (None, false) => {
            let m = model.point_momentum(&pk.model_keys, dim, k)?;
            check_len(&format!("{k} (the model's momentum)"), &m, dim)?;
            m
        }
        (Some(_), false) => {
            return Err(CliError::input(format!(
                "{k}: give the momentum once: momentum or the model's keys ({}), not both",
                own.join(", ")
            )))
        }
        (None, true) => {
            return Err(CliError::input(format!(
                "{k}: no momentum: give momentum = [..]{}",
                if own.is_empty() { String::new() } else { format!(" or {}", own.join(" / ")) }
            )))
        }
    };
    Ok(PointSpec { position: pk.position.clone(), momentum })
}

/// Whether `[initial]` gives any initial condition (a plugin command's scene may need none,
/// [`crate::SceneRules`]).
pub fn has_initial(ini: &Initial) -> bool {
    ini.q_file.is_some() || !ini.momentum.is_empty() || !ini.peakons.is_empty() || !ini.density.is_empty()
}

fn check_density(ini: &Initial, dim: usize) -> CliResult<Vec<DensitySpec>> {
    let mut specs = Vec::with_capacity(ini.density.len());
    for (i, pr) in ini.density.iter().enumerate() {
        let k = format!("initial.density[{i}]");
        check_name(&format!("{k}.profile"), &pr.profile, &DENSITY_PROFILES)?;
        if !pr.amplitude.is_finite() {
            return Err(CliError::input(format!("{k}.amplitude = {}: must be finite", pr.amplitude)));
        }
        let shape = check_shape(&k, &pr.profile, &pr.center, pr.width, (&pr.lower, &pr.upper), dim)?;
        let step = check_step(&k, pr, dim)?;
        let wave = check_wave(&k, pr, dim)?;
        let amplitude = pr.amplitude;
        specs.push(match (step, wave) {
            (Some((position, axis)), _) => DensitySpec::Step { amplitude, position, axis },
            (_, Some((mode, phase))) => DensitySpec::Wave { amplitude, mode, phase },
            _ => DensitySpec::Shape { amplitude, shape },
        });
    }
    Ok(specs)
}

/// A `step` profile's position and axis (`None` for another profile, which must not give them).
fn check_step(k: &str, pr: &DensityProfile, dim: usize) -> CliResult<Option<(f64, usize)>> {
    if pr.profile != "step" {
        if pr.position.is_some() || pr.axis.is_some() {
            return Err(CliError::input(format!(
                "{k}: position and axis are keys of profile \"step\", not {:?}",
                pr.profile
            )));
        }
        return Ok(None);
    }
    let x = pr.position.ok_or_else(|| {
        CliError::input(format!("{k}.position is missing: profile \"step\" needs the step's position"))
    })?;
    if !x.is_finite() {
        return Err(CliError::input(format!("{k}.position = {x}: must be finite")));
    }
    let axis = pr.axis.unwrap_or(0);
    if axis < 0 || axis as usize >= dim {
        return Err(CliError::input(format!(
            "{k}.axis = {axis}: must be an axis of the {dim}D domain (0{})",
            if dim == 2 { " or 1" } else { "" }
        )));
    }
    Ok(Some((x, axis as usize)))
}

/// A `wave` profile's mode and phase (`None` for another profile, which must not give them).
fn check_wave(k: &str, pr: &DensityProfile, dim: usize) -> CliResult<Option<(Vec<i64>, f64)>> {
    if pr.profile != "wave" {
        if pr.mode.is_some() || pr.phase.is_some() {
            return Err(CliError::input(format!(
                "{k}: mode and phase are keys of profile \"wave\", not {:?}",
                pr.profile
            )));
        }
        return Ok(None);
    }
    let n = pr.mode.as_ref().ok_or_else(|| {
        CliError::input(format!("{k}.mode is missing: profile \"wave\" needs the mode, one integer per axis"))
    })?;
    if n.len() != dim {
        return Err(CliError::input(format!(
            "{k}.mode has {} entries but the domain is {dim}-dimensional; give {dim}",
            n.len()
        )));
    }
    if n.iter().any(|&x| x.unsigned_abs() > 1 << 20) {
        return Err(CliError::input(format!("{k}.mode = {n:?}: entries at most 2^20 in size")));
    }
    let phase = pr.phase.unwrap_or(0.0);
    if !phase.is_finite() {
        return Err(CliError::input(format!("{k}.phase = {phase}: must be finite")));
    }
    Ok(Some((n.clone(), phase)))
}

/// Masses are given exactly when the model needs them, in one way (a command that needs no
/// initial condition, given none, brings its own particles and masses: `vpm match`).
fn check_masses(ini: &Initial, name: &str, model: &dyn Configured, needs_initial: bool) -> CliResult<()> {
    let given = ini.m_file.is_some() || !ini.density.is_empty();
    if !model.needs_mass() {
        if given {
            return Err(CliError::input(format!(
                "initial.{}: model {name:?} has no advected density, so particles carry no mass; \
                 masses are for models such as shallow-water and epdiff-h1-potential",
                if ini.m_file.is_some() { "m_file" } else { "density" }
            )));
        }
        return Ok(());
    }
    if !given && ini.q_file.is_some() {
        return Err(CliError::input(format!(
            "initial.q_file is given without initial.m_file: model {name:?} needs particle masses; with particle files, give them as initial.m_file"
        )));
    }
    if !given && !needs_initial && !has_initial(ini) {
        return Ok(());
    }
    if !given {
        return Err(CliError::input(format!(
            "model {name:?} needs particle masses: give [[initial.density]] profiles (with the particles lattice) or initial.m_file (with initial.q_file)"
        )));
    }
    match (&ini.q_file, &ini.m_file) {
        (Some(_), None) => Err(CliError::input(
            "initial.q_file is given without initial.m_file: with particle files, give the masses as initial.m_file ([[initial.density]] needs the particles lattice)",
        )),
        (None, Some(_)) => Err(CliError::input(
            "initial.m_file is given without initial.q_file: give the positions and momenta as files too, or use [[initial.density]] on the lattice",
        )),
        (Some(_), Some(_)) if !ini.density.is_empty() => Err(CliError::input(
            "initial.m_file and [[initial.density]] are both given: give one of them",
        )),
        _ if !ini.peakons.is_empty() => Err(CliError::input(
            "[[initial.peakons]]: point particles carry no mass; with an advected density give momenta as [[initial.momentum]] profiles",
        )),
        _ => Ok(()),
    }
}
