//! The `[matching]` section of a scene (`vpm match`): its keys typed and checked with
//! messages that name the key, its file paths made absolute against the scene file's
//! folder. The files themselves are read (and checked against the domain) by
//! [`super::inputs::load_spec`].

use serde::{Deserialize, Serialize};
use vpm_driver::kit::{absolute, check_name, deserialize_at};
use vpm_driver::model::{non_negative, positive, KeyDoc};
use vpm_driver::{CliError, CliResult, Resolved, SectionContext};

/// The section's name in a scene.
pub const SECTION: &str = "matching";

/// Matching kinds (`matching.kind`).
pub const KINDS: [&str; 3] = ["landmarks", "curves", "surfaces"];

/// Optimisers (`matching.optimizer`).
pub const OPTIMIZERS: [&str; 3] = ["auto", "lbfgs", "gauss-newton"];

/// The keys of `[matching]`, for `vpm list`.
pub const KEYS: [KeyDoc; 12] = [
    KeyDoc { key: "template_file", kind: "path", default: "required", doc: "template points, NPY float64 (n, d): the shot particles (surfaces: the mesh's vertices)" },
    KeyDoc { key: "target_file", kind: "path", default: "required", doc: "target points, NPY float64 (m, d) (surfaces: the mesh's vertices)" },
    KeyDoc { key: "template_faces_file", kind: "path", default: "surfaces: required", doc: "surfaces: the template's triangles, NPY integer (f, 3) of vertex indices, consistently oriented" },
    KeyDoc { key: "target_faces_file", kind: "path", default: "surfaces: required", doc: "surfaces: the target's triangles, NPY integer (g, 3) of vertex indices, oriented as the template" },
    KeyDoc {
        key: "kind",
        kind: "landmarks | curves | surfaces",
        default: "landmarks",
        doc: "landmarks: m = n, J = E(P0) + |Q(T) - Y|^2 / (2 sigma^2), sigma = 0 exact shooting; curves: polylines (2D, 3D) of any sampling compared as currents on the grid (sigma > 0); surfaces: 3D triangle meshes of any resolution compared as currents (area normals at face centres; sigma > 0)",
    },
    KeyDoc { key: "sigma", kind: "float >= 0", default: "required", doc: "data-term width; 0: exact shooting (landmarks)" },
    KeyDoc {
        key: "optimizer",
        kind: "auto | lbfgs | gauss-newton",
        default: "auto",
        doc: "auto: gauss-newton (Levenberg-Marquardt with the exact shooting Jacobian) for landmarks with sigma > 0, lbfgs (restarted from steepest descent when its line search fails) for curves and surfaces; sigma = 0 is exact shooting",
    },
    KeyDoc { key: "max_iter", kind: "integer >= 0", default: "200", doc: "most optimiser (Gauss-Newton) iterations; 0 evaluates J only" },
    KeyDoc { key: "gtol", kind: "float > 0", default: "1e-6", doc: "stop when |grad J| <= gtol (exact shooting: max |Q(T) - Y|)" },
    KeyDoc { key: "initial_p_file", kind: "path", default: "zero", doc: "initial guess of P0, NPY float64 (n, d)" },
    KeyDoc { key: "closed", kind: "bool", default: "true", doc: "curves: template and target are closed polylines" },
    KeyDoc { key: "mass_file", kind: "path", default: "models with density: required", doc: "models with an advected density (shallow-water, epdiff-h1-potential; landmarks only): the template particles' masses, NPY float64 (n,), each >= 0; the particles with mass must cover every grid node" },
];

/// A `[matching]` section: find the initial momenta $P_0$ on the template points whose
/// geodesic carries them to the target at $T$ = `time.t_end`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Matching {
    /// Template points, NPY float64 (n, d): the shot particles.
    pub template_file: String,
    /// Target points, NPY float64 (m, d).
    pub target_file: String,
    /// Surfaces: the template's triangles, NPY integer (f, 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub template_faces_file: Option<String>,
    /// Surfaces: the target's triangles, NPY integer (g, 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_faces_file: Option<String>,
    /// `landmarks` (m = n, point to point), `curves` (polylines through currents) or
    /// `surfaces` (3D triangle meshes through currents).
    #[serde(default = "default_kind")]
    pub kind: String,
    /// Data-term width σ ≥ 0; 0: exact shooting (landmarks only).
    pub sigma: f64,
    /// `auto` (Gauss–Newton for landmarks with σ > 0, L-BFGS for curves), `lbfgs` or
    /// `gauss-newton`.
    #[serde(default = "default_optimizer")]
    pub optimizer: String,
    /// Most optimiser (or Gauss–Newton) iterations; 0 evaluates J and its gradient only.
    #[serde(default = "default_max_iter")]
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
    /// Models with an advected density: the template particles' masses, NPY float64 (n,).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_file: Option<String>,
}

fn default_kind() -> String {
    "landmarks".into()
}
fn default_optimizer() -> String {
    "auto".into()
}
fn default_max_iter() -> i64 {
    200
}
fn default_gtol() -> f64 {
    1e-6
}
fn yes() -> bool {
    true
}

impl Matching {
    /// The resolved section of a resolved scene.
    pub fn of(res: &Resolved) -> CliResult<Self> {
        let table = res.scene.sections.get(SECTION).ok_or_else(|| {
            CliError::input(
                "no [matching] section: vpm match needs matching.template_file, matching.target_file and matching.sigma",
            )
        })?;
        deserialize_at(toml::Value::Table(table.clone()), SECTION)
    }
}

/// Check the section against the scene and resolve its defaults and paths.
pub fn resolve(table: &toml::Table, ctx: &SectionContext) -> CliResult<toml::Table> {
    let mut m: Matching = deserialize_at(toml::Value::Table(table.clone()), SECTION)?;
    check_mass(&m, ctx)?;
    check_name("matching.kind", &m.kind, &KINDS)?;
    check_name("matching.optimizer", &m.optimizer, &OPTIMIZERS)?;
    let currents = m.kind == "curves" || m.kind == "surfaces";
    if currents && m.optimizer == "gauss-newton" {
        return Err(CliError::input(format!(
            "matching.optimizer = \"gauss-newton\": the Gauss-Newton model is for landmarks (a residual per point); {} use optimizer = \"lbfgs\" (or \"auto\")",
            m.kind
        )));
    }
    if m.sigma == 0.0 && m.optimizer == "lbfgs" {
        return Err(CliError::input(
            "matching.optimizer = \"lbfgs\": sigma = 0 is exact shooting, solved by Newton's method on Q(T) = Y; use optimizer = \"auto\" or a sigma > 0",
        ));
    }
    non_negative("matching.sigma", m.sigma)?;
    positive("matching.gtol", m.gtol)?;
    if m.max_iter < 0 {
        return Err(CliError::input(format!(
            "matching.max_iter = {}: must be 0 (evaluate only) or more",
            m.max_iter
        )));
    }
    check_kind(&m, ctx.dim)?;
    absolute(ctx.base, "matching.template_file", &mut m.template_file)?;
    absolute(ctx.base, "matching.target_file", &mut m.target_file)?;
    for (key, f) in [
        ("matching.initial_p_file", m.initial_p_file.as_mut()),
        ("matching.template_faces_file", m.template_faces_file.as_mut()),
        ("matching.target_faces_file", m.target_faces_file.as_mut()),
        ("matching.mass_file", m.mass_file.as_mut()),
    ] {
        if let Some(f) = f {
            absolute(ctx.base, key, f)?;
        }
    }
    Ok(vpm_driver::model::to_table(&m))
}

/// Masses for a model with an advected density, and only for one: landmarks, whose
/// particles are the fluid's.
fn check_mass(m: &Matching, ctx: &SectionContext) -> CliResult<()> {
    let name = ctx.model_name;
    match (ctx.model.needs_mass(), &m.mass_file) {
        (true, None) => Err(CliError::input(format!(
            "matching.mass_file: required for model.name = {name:?}, which has an advected density: the template particles' masses, NPY float64 (n,), covering every grid node"
        ))),
        (true, Some(_)) if m.kind != "landmarks" => Err(CliError::input(format!(
            "matching.kind = {:?}: model.name = {name:?} has an advected density, matched as landmarks only (the currents' metric is a model without density); use kind = \"landmarks\" or model.name = \"epdiff-h1\"",
            m.kind
        ))),
        (false, Some(_)) => Err(CliError::input(format!(
            "matching.mass_file: model.name = {name:?} has no advected density, so its particles carry no masses; remove the key or use a model with density (shallow-water, epdiff-h1-potential)"
        ))),
        _ => Ok(()),
    }
}

/// What `matching.kind` asks of σ, the domain's dimension and the faces files.
fn check_kind(m: &Matching, dim: usize) -> CliResult<()> {
    if m.kind != "landmarks" && m.sigma == 0.0 {
        return Err(CliError::input(format!(
            "matching.sigma = 0: {} are compared as currents and need sigma > 0 (exact shooting, sigma = 0, is for landmarks)",
            m.kind
        )));
    }
    let faces =
        [("template_faces_file", &m.template_faces_file), ("target_faces_file", &m.target_faces_file)];
    if m.kind == "surfaces" {
        if dim != 3 {
            return Err(CliError::input(format!(
                "matching.kind = \"surfaces\": surfaces are 3D triangle meshes and need a 3D domain (domain.length has {dim} entries); in {dim}D use kind = \"curves\" or \"landmarks\""
            )));
        }
        if let Some((key, _)) = faces.iter().find(|f| f.1.is_none()) {
            return Err(CliError::input(format!(
                "matching.{key}: required for kind = \"surfaces\" (the triangles, NPY integer (f, 3) of vertex indices into the points of matching.{})",
                key.replace("_faces", "")
            )));
        }
        return Ok(());
    }
    if let Some((key, _)) = faces.iter().find(|f| f.1.is_some()) {
        return Err(CliError::input(format!(
            "matching.{key}: only for kind = \"surfaces\" (matching.kind = {:?} has no faces)",
            m.kind
        )));
    }
    if m.kind == "curves" && dim < 2 {
        return Err(CliError::input(
            "matching.kind = \"curves\": curves compared as currents need a 2D or 3D domain (domain.length has 1 entry); in 1D use kind = \"landmarks\"",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::tests::PROGRAM;
    use std::path::Path;
    use vpm_driver::scene::{apply_override, from_table};

    const SCENE: &str = "[model]\nalpha = 1.0\n[domain]\nlength = [1.0, 1.0]\ncells = [16, 16]\n\
        [time]\ndt = 0.1\n[matching]\ntemplate_file = \"t.npy\"\ntarget_file = \"/data/y.npy\"\nsigma = 0.1\n";

    fn resolve(sets: &[&str]) -> CliResult<Resolved> {
        let mut t: toml::Table = SCENE.parse().unwrap();
        for s in sets {
            apply_override(&mut t, s)?;
        }
        from_table(t, "test", PROGRAM)?.resolve(Path::new("/base"), PROGRAM)
    }

    #[test]
    fn defaults_paths_and_checks() {
        let r = resolve(&[]).unwrap();
        let m = Matching::of(&r).unwrap();
        assert_eq!((m.kind.as_str(), m.max_iter, m.gtol, m.closed), ("landmarks", 200, 1e-6, true));
        assert_eq!(m.template_file, "/base/t.npy");
        assert_eq!(m.target_file, "/data/y.npy");
        assert_eq!((r.steps, r.scene.time.t_end), (10, Some(1.0)), "T defaults to 1");
        assert_eq!(resolve(&["time.steps=4"]).unwrap().steps, 4);
        for (set, key) in [
            ("matching.sigma=-0.5", "matching.sigma"),
            ("matching.gtol=0", "matching.gtol"),
            ("matching.max_iter=-1", "matching.max_iter"),
            ("matching.kind=\"curve\"", "matching.kind"),
            (
                "matching.optimizer=\"bfgs\"",
                "matching.optimizer = \"bfgs\": unknown name; did you mean \"lbfgs\"",
            ),
            ("matching.optimizer=3", "matching.optimizer"),
            ("matching.tol=1", "did you mean \"matching.gtol\""),
        ] {
            let e = resolve(&[set]).unwrap_err();
            assert!(e.msg.contains(key), "{set}: {}", e.msg);
        }
        assert_eq!(m.optimizer, "auto");
        for sets in [
            &["matching.kind=\"curves\"", "matching.optimizer=\"gauss-newton\""][..],
            &["matching.sigma=0", "matching.optimizer=\"lbfgs\""],
        ] {
            let e = resolve(sets).unwrap_err();
            assert!(e.msg.contains("matching.optimizer"), "{sets:?}: {}", e.msg);
        }
        let e = resolve(&["matching.kind=\"curves\"", "matching.sigma=0"]).unwrap_err();
        assert!(e.msg.contains("matching.sigma = 0"), "{}", e.msg);
        // Surfaces: 3D only, with both faces files; faces files only for surfaces.
        let e = resolve(&["matching.kind=\"surfaces\""]).unwrap_err();
        assert!(e.msg.contains("need a 3D domain (domain.length has 2 entries)"), "{}", e.msg);
        let e = resolve(&["matching.template_faces_file=\"f.npy\""]).unwrap_err();
        assert!(e.msg.contains("matching.template_faces_file: only for kind = \"surfaces\""), "{}", e.msg);
        let e = resolve(&["matching=3"]).unwrap_err();
        assert!(e.msg.contains("must be a table"), "{}", e.msg);
    }

    #[test]
    fn the_resolved_section_is_written_back_into_the_scene() {
        let r = resolve(&[]).unwrap();
        let text = r.scene.to_toml();
        assert!(text.contains("[matching]") && text.contains("template_file = \"/base/t.npy\""), "{text}");
        let again: toml::Table = text.parse().unwrap();
        let back =
            from_table(again, "again", PROGRAM).unwrap().resolve(Path::new("/other"), PROGRAM).unwrap();
        assert_eq!(Matching::of(&back).unwrap().template_file, "/base/t.npy");
    }
}
