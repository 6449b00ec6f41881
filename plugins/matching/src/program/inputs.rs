//! The files of a `[matching]` section read and checked against the domain: the template
//! and target points, the faces of surfaces (indices in range, no zero-area face, a
//! consistent orientation, the same orientation for a closed template and target), the
//! initial guess of $P_0$, the masses of a model with density.

use std::path::Path;

use vpm_driver::kit::{read_int, read_masses, read_particles};
use vpm_driver::{CliError, CliResult, Resolved};

use super::section::Matching;
use crate::{Optimizer, TriangleMesh};

/// The `[matching]` inputs read from their files and checked against the domain.
pub struct Spec {
    /// Template and target points (flat, `n d` and `m d`).
    pub template: Vec<f64>,
    pub target: Vec<f64>,
    /// Initial guess of P₀ (`n d`).
    pub p_init: Vec<f64>,
    pub sigma: f64,
    pub max_iter: u64,
    pub gtol: f64,
    pub curves: bool,
    pub closed: bool,
    /// Surfaces: the template and target meshes (their points are `template`, `target`).
    pub surfaces: Option<(TriangleMesh, TriangleMesh)>,
    /// The optimiser `matching.optimizer` resolves to for this problem.
    pub optimizer: Optimizer,
    /// `matching.mass_file`: the template particles' masses (`n`; empty without density).
    pub masses: Vec<f64>,
}

/// Points of `key = path`: shape (n, d), finite, inside the periodic box [0, L).
fn points(key: &str, path: &str, res: &Resolved) -> CliResult<Vec<f64>> {
    let d = res.dim;
    let v = read_particles(Path::new(path), key, d)?;
    if v.is_empty() {
        return Err(CliError::input(format!("{key} = {path}: holds no points")));
    }
    let l = &res.scene.domain.length;
    if let Some(i) = v.iter().enumerate().position(|(i, x)| !(*x >= 0.0 && *x < l[i % d])) {
        return Err(CliError::input(format!(
            "{key} = {path}: point {} has coordinate {} = {} outside the box [0, {}) of domain.length; the points must lie inside the domain",
            i / d,
            i % d,
            v[i],
            l[i % d]
        )));
    }
    Ok(v)
}

/// The smallest σ > 0 relative to the domain's longest side: below it, $Q(T) - Y$ is
/// resolved to fewer than four digits by double precision (round-off of positions ≈
/// 2e-16 L), the data term is round-off, and $1/σ^2$ drives the adjoint out of range.
pub const SIGMA_MIN_RELATIVE: f64 = 1e-12;

fn check_sigma(sigma: f64, res: &Resolved) -> CliResult<()> {
    let l = res.scene.domain.length.iter().fold(0.0f64, |m, &x| m.max(x));
    let least = SIGMA_MIN_RELATIVE * l;
    if sigma > 0.0 && sigma < least {
        return Err(CliError::input(format!(
            "matching.sigma = {sigma:e}: below {SIGMA_MIN_RELATIVE:e} × the domain's length ({least:e}), where Q(T) − Y is round-off and the data term's 1/sigma² overflows the adjoint; use sigma = 0 for exact shooting (landmarks), or a sigma of the data's accuracy"
        )));
    }
    Ok(())
}

/// The mesh of `points` and the faces of `key = path`: integer (f, 3), checked
/// ([`TriangleMesh::check_faces`]).
pub(crate) fn mesh(key: &str, path: &str, points: &[f64]) -> CliResult<TriangleMesh> {
    let a = read_int(Path::new(path), &format!("{key} ="))?;
    if a.shape.len() != 2 || a.shape[1] != 3 || a.shape[0] == 0 {
        return Err(CliError::input(format!(
            "{key} = {path}: shape {:?}; expected (f, 3) with f >= 1: one row of three vertex indices per triangle",
            a.shape
        )));
    }
    let faces: Vec<[i64; 3]> = a.data.chunks_exact(3).map(|f| [f[0], f[1], f[2]]).collect();
    let m = TriangleMesh::from_indices(points.to_vec(), &faces)
        .and_then(|m| m.check_faces().map(|()| m))
        .map_err(|e| CliError::input(format!("{key} = {path}: {e}")))?;
    Ok(m)
}

/// The template's and target's meshes, oriented alike when both are closed.
fn meshes(m: &Matching, template: &[f64], target: &[f64]) -> CliResult<(TriangleMesh, TriangleMesh)> {
    let path = |f: &Option<String>| f.clone().unwrap_or_default();
    let (tf, yf) = (path(&m.template_faces_file), path(&m.target_faces_file));
    let t = mesh("matching.template_faces_file", &tf, template)?;
    let y = mesh("matching.target_faces_file", &yf, target)?;
    if let (Some(vt), Some(vy)) = (t.signed_volume(), y.signed_volume()) {
        if vt * vy < 0.0 {
            return Err(CliError::input(format!(
                "matching.target_faces_file = {yf}: the target's faces turn the other way round its volume than the template's (signed volumes {vy:.3e} and {vt:.3e} of matching.template_faces_file = {tf}), so their currents have opposite signs; reverse the vertex order of every face of one of them"
            )));
        }
    }
    Ok((t, y))
}

/// Read and check the files of the scene's `[matching]` section.
pub fn load_spec(res: &Resolved) -> CliResult<Spec> {
    let m = Matching::of(res)?;
    let d = res.dim;
    check_sigma(m.sigma, res)?;
    let template = points("matching.template_file", &m.template_file, res)?;
    let target = points("matching.target_file", &m.target_file, res)?;
    let (n, nt) = (template.len() / d, target.len() / d);
    let (curves, surfaces) = (m.kind == "curves", m.kind == "surfaces");
    if !curves && !surfaces && n != nt {
        return Err(CliError::input(format!(
            "matching.target_file = {} has {nt} points but matching.template_file = {} has {n}: landmarks need one target point per template point (kind = \"curves\" matches curves of any sampling)",
            m.target_file, m.template_file
        )));
    }
    let least = if m.closed { 3 } else { 2 };
    if curves && (n < least || nt < least) {
        return Err(CliError::input(format!(
            "matching: template ({n} points) and target ({nt} points) need at least {least} points each as {} polylines",
            if m.closed { "closed" } else { "open" }
        )));
    }
    let p_init = match &m.initial_p_file {
        Some(f) => {
            let p = read_particles(Path::new(f), "matching.initial_p_file", d)?;
            if p.len() != template.len() {
                return Err(CliError::input(format!(
                    "matching.initial_p_file = {f} has {} momenta but matching.template_file has {n} points: give one per point",
                    p.len() / d
                )));
            }
            p
        }
        None => vec![0.0; template.len()],
    };
    let surfaces = if surfaces { Some(meshes(&m, &template, &target)?) } else { None };
    let masses = match &m.mass_file {
        Some(f) => {
            let masses = read_masses(Path::new(f), "matching.mass_file")?;
            if masses.len() != n {
                return Err(CliError::input(format!(
                    "matching.mass_file = {f} has {} masses but matching.template_file has {n} points: give one per point",
                    masses.len()
                )));
            }
            masses
        }
        None => Vec::new(),
    };
    Ok(Spec {
        masses,
        template,
        target,
        p_init,
        surfaces,
        sigma: m.sigma,
        max_iter: m.max_iter as u64,
        gtol: m.gtol,
        curves,
        closed: m.closed,
        optimizer: match m.optimizer.as_str() {
            "lbfgs" => Optimizer::Lbfgs,
            "gauss-newton" => Optimizer::GaussNewton,
            _ if m.kind != "landmarks" => Optimizer::Lbfgs,
            _ => Optimizer::GaussNewton,
        },
    })
}
