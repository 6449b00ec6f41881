//! The `[matching]` section of a scene (`vpm match`): its values checked with messages that
//! name the key, its file paths made absolute against the scene file's folder. The files
//! themselves are read (and checked against the domain) by [`crate::matching`].

use std::path::Path;

use super::resolve::check_name;
use super::{absolute, Scene, MATCH_KINDS};
use crate::error::{CliError, CliResult};
use crate::model::{non_negative, positive, Configured};

/// Check `sc.matching` (when present) and resolve its paths.
pub(super) fn resolve_matching(
    sc: &mut Scene,
    base: &Path,
    dim: usize,
    name: &str,
    model: &dyn Configured,
) -> CliResult<()> {
    let Some(m) = sc.matching.as_mut() else { return Ok(()) };
    if model.needs_mass() {
        return Err(CliError::input(format!(
            "model.name = {name:?}: [matching] needs a model without an advected density (the discrete adjoint does not cover particle masses); use model.name = \"epdiff-h1\""
        )));
    }
    check_name("matching.kind", &m.kind, &MATCH_KINDS)?;
    non_negative("matching.sigma", m.sigma)?;
    positive("matching.gtol", m.gtol)?;
    if m.max_iter < 0 {
        return Err(CliError::input(format!(
            "matching.max_iter = {}: must be 0 (evaluate only) or more",
            m.max_iter
        )));
    }
    if m.kind == "curves" {
        if m.sigma == 0.0 {
            return Err(CliError::input(
                "matching.sigma = 0: curves are compared as currents and need sigma > 0 (exact shooting, sigma = 0, is for landmarks)",
            ));
        }
        if dim != 2 {
            return Err(CliError::input(format!(
                "matching.kind = \"curves\": needs a 2D domain (domain.length has {dim} entries)"
            )));
        }
    }
    for f in [&mut m.template_file, &mut m.target_file].into_iter().chain(m.initial_p_file.as_mut()) {
        absolute(base, f);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::scene::{apply_override, from_table};
    use std::path::Path;

    const SCENE: &str = "[model]\nalpha = 1.0\n[domain]\nlength = [1.0, 1.0]\ncells = [16, 16]\n\
        [time]\ndt = 0.1\n[matching]\ntemplate_file = \"t.npy\"\ntarget_file = \"/data/y.npy\"\nsigma = 0.1\n";

    fn resolve(sets: &[&str]) -> crate::CliResult<crate::Resolved> {
        let mut t: toml::Table = SCENE.parse().unwrap();
        for s in sets {
            apply_override(&mut t, s)?;
        }
        from_table(t, "test")?.resolve(Path::new("/base"), crate::model::tests::MODELS)
    }

    #[test]
    fn defaults_paths_and_checks() {
        let r = resolve(&[]).unwrap();
        let m = r.scene.matching.as_ref().unwrap();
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
            ("matching.tol=1", "did you mean \"matching.gtol\""),
        ] {
            let e = resolve(&[set]).unwrap_err();
            assert!(e.msg.contains(key), "{set}: {}", e.msg);
        }
        let e = resolve(&["matching.kind=\"curves\"", "matching.sigma=0"]).unwrap_err();
        assert!(e.msg.contains("matching.sigma = 0"), "{}", e.msg);
    }
}
