//! The value checks every part of a scene uses, each with a message that names the key.

use crate::error::{suggestion, CliError, CliResult};

pub(super) fn check_names(key: &str, values: &[String], allowed: &[&str]) -> CliResult<()> {
    for v in values {
        check_name(key, v, allowed)?;
    }
    Ok(())
}

/// `key = v` must be one of `allowed` (the nearest name suggested).
pub fn check_name(key: &str, v: &str, allowed: &[&str]) -> CliResult<()> {
    if allowed.contains(&v) {
        return Ok(());
    }
    Err(CliError::input(format!(
        "{key} = {v:?}: unknown name{}; allowed: {}",
        suggestion(v, allowed.iter().copied()),
        allowed.join(", ")
    )))
}

pub(super) fn positive_int(key: &str, v: i64) -> CliResult<()> {
    if v > 0 {
        Ok(())
    } else {
        Err(CliError::input(format!("{key} = {v}: must be a positive integer")))
    }
}

pub(super) fn check_len(key: &str, v: &[f64], dim: usize) -> CliResult<()> {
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
