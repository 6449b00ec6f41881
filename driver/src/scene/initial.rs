//! The initial-condition keys of a scene: momentum and density profiles, particle and mass
//! files, point particles — each checked against the dimension and the model (masses
//! exactly when the model has an advected density).

use std::path::{Path, PathBuf};

use super::checks::{check_len, check_name};
use super::{Initial, Scene, DENSITY_PROFILES, PROFILES};
use crate::error::{CliError, CliResult};
use crate::model::{positive, Configured};

/// The shape keys of a profile (`center`/`width` or `lower`/`upper`), as `key` reports them.
fn check_shape(
    k: &str,
    profile: &str,
    center: &Option<Vec<f64>>,
    width: Option<f64>,
    bounds: (&Option<Vec<f64>>, &Option<Vec<f64>>),
    dim: usize,
) -> CliResult<()> {
    match profile {
        "sech2" | "gaussian" => {
            let c = center.as_ref().ok_or_else(|| {
                CliError::input(format!("{k}.center is missing: profile {profile:?} needs a center"))
            })?;
            check_len(&format!("{k}.center"), c, dim)?;
            positive(&format!("{k}.width"), width.unwrap_or(f64::NAN)).map_err(|_| {
                CliError::input(format!(
                    "{k}.width = {}: profile {profile:?} needs a positive width",
                    width.map_or("missing".into(), |w| w.to_string()),
                ))
            })?;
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
        }
        _ => {}
    }
    Ok(())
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
/// dimension and the model (masses exactly when the model has an advected density); an
/// initial condition must be given when `needs_initial`.
pub(super) fn resolve_initial(
    sc: &mut Scene,
    base: &Path,
    dim: usize,
    name: &str,
    model: &dyn Configured,
    needs_initial: bool,
) -> CliResult<()> {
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
    for (i, pr) in ini.momentum.iter().enumerate() {
        let k = format!("initial.momentum[{i}]");
        check_name(&format!("{k}.profile"), &pr.profile, &PROFILES)?;
        check_len(&format!("{k}.amplitude"), &pr.amplitude, dim)?;
        check_shape(&k, &pr.profile, &pr.center, pr.width, (&pr.lower, &pr.upper), dim)?;
    }
    check_density(ini, dim)?;
    check_masses(ini, name, model)?;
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
                if model.height_momentum(h).is_none() {
                    return Err(CliError::input(format!(
                        "{k}.height: this model has no peakon height; give {k}.momentum = [..]"
                    )));
                }
            }
            _ => return Err(CliError::input(format!("{k}: give exactly one of momentum or height"))),
        }
    }
    if needs_initial && !has_initial(ini) {
        return Err(CliError::input(
            "no initial condition: give initial.q_file and initial.p_file, [[initial.momentum]] profiles, [[initial.density]] profiles or [[initial.peakons]]",
        ));
    }
    Ok(())
}

/// Whether `[initial]` gives any initial condition (a plugin command's scene may need none,
/// [`crate::SceneRules`]).
pub fn has_initial(ini: &Initial) -> bool {
    ini.q_file.is_some() || !ini.momentum.is_empty() || !ini.peakons.is_empty() || !ini.density.is_empty()
}

fn check_density(ini: &Initial, dim: usize) -> CliResult<()> {
    for (i, pr) in ini.density.iter().enumerate() {
        let k = format!("initial.density[{i}]");
        check_name(&format!("{k}.profile"), &pr.profile, &DENSITY_PROFILES)?;
        if !pr.amplitude.is_finite() {
            return Err(CliError::input(format!("{k}.amplitude = {}: must be finite", pr.amplitude)));
        }
        check_shape(&k, &pr.profile, &pr.center, pr.width, (&pr.lower, &pr.upper), dim)?;
        if pr.profile == "step" {
            let x = pr.position.ok_or_else(|| {
                CliError::input(format!(
                    "{k}.position is missing: profile \"step\" needs the step's position"
                ))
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
        } else if pr.position.is_some() || pr.axis.is_some() {
            return Err(CliError::input(format!(
                "{k}: position and axis are keys of profile \"step\", not {:?}",
                pr.profile
            )));
        }
        if pr.profile == "wave" {
            let n = pr.mode.as_ref().ok_or_else(|| {
                CliError::input(format!(
                    "{k}.mode is missing: profile \"wave\" needs the mode, one integer per axis"
                ))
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
            if let Some(ph) = pr.phase.filter(|p| !p.is_finite()) {
                return Err(CliError::input(format!("{k}.phase = {ph}: must be finite")));
            }
        } else if pr.mode.is_some() || pr.phase.is_some() {
            return Err(CliError::input(format!(
                "{k}: mode and phase are keys of profile \"wave\", not {:?}",
                pr.profile
            )));
        }
    }
    Ok(())
}

/// Masses are given exactly when the model needs them, in one way.
fn check_masses(ini: &Initial, name: &str, model: &dyn Configured) -> CliResult<()> {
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
