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
