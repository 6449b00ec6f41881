//! Files the user gives (scenes, NPY inputs), checked before they are read.

use std::path::Path;

use crate::error::{CliError, CliResult};

/// Refuse anything but a regular file (a FIFO or device would block or never end).
pub fn regular_file(path: &Path, what: &str) -> CliResult<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(CliError::input(format!(
            "{what} {}: not a regular file (a folder, FIFO or device); expected a file",
            path.display()
        ))),
        // Missing files are reported by the read that follows, with its own message.
        _ => Ok(()),
    }
}
