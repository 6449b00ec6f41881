//! `discretization.correction` (the exact near field, [`vpm::nearfield`]) and its radii.

use super::checks::check_name;
use super::Scene;
use crate::error::{CliError, CliResult};
use crate::model::Configured;

/// `discretization.correction`, `cutoff`, `switch_from` and `summation`: known names, radii with
/// 0 ≤ switch_from < cutoff below half the domain, and a model with an exact kernel in this
/// dimension.
pub(super) fn check_correction(sc: &Scene, model: &dyn Configured, dim: usize) -> CliResult<()> {
    let d = &sc.discretization;
    check_name("discretization.correction", &d.correction, &super::CORRECTIONS)?;
    check_name("discretization.summation", &d.summation, &super::SUMMATIONS)?;
    check_name("discretization.near_form", &d.near_form, &super::NEAR_FORMS)?;
    if d.correction == "none" {
        return Ok(());
    }
    if !(d.cutoff.is_finite() && d.cutoff > 0.0) {
        return Err(CliError::input(format!(
            "discretization.cutoff = {}: must be a number of cells > 0",
            d.cutoff
        )));
    }
    if !(d.switch_from.is_finite() && d.switch_from >= 0.0 && d.switch_from < d.cutoff) {
        return Err(CliError::input(format!(
            "discretization.switch_from = {}: must be a number of cells >= 0 and below discretization.cutoff = {}",
            d.switch_from, d.cutoff
        )));
    }
    let h = (0..dim).map(|a| sc.domain.length[a] / sc.domain.cells[a] as f64).fold(f64::INFINITY, f64::min);
    for a in 0..dim {
        if d.cutoff * h >= 0.5 * sc.domain.length[a] {
            return Err(CliError::input(format!(
                "discretization.cutoff = {} cells ({} in length) reaches half of domain.length[{a}] = {}",
                d.cutoff,
                crate::outputs::short(d.cutoff * h),
                crate::outputs::short(sc.domain.length[a])
            )));
        }
    }
    let dims = model.near_field_dims();
    if !dims.contains(&dim) {
        return Err(CliError::input(format!(
            "discretization.correction = {:?}: this model has no exact kernel in {dim}D{}",
            d.correction,
            if dims.is_empty() { String::new() } else { format!(" (it has one in {dims:?}D)") }
        )));
    }
    Ok(())
}
