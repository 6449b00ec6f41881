//! The driver's toolkit for a plugin command ([`crate::Command`]): a run folder opened and
//! locked by the rules `vpm run` follows, the writers and readers of its files, the progress
//! bar and the fields of `run.json`.

use std::path::Path;

use crate::error::{CliError, CliResult};

pub use crate::input::{read_bounded, read_text_bounded, MAX_CSV_BYTES, MAX_INFO_BYTES};
pub use crate::lock::FolderLock;
pub use crate::manifest::{Tracked, MANIFEST};
pub use crate::npy::{read_f64, read_int, read_masses, read_particles, Array, IntArray};
pub use crate::output::{git_hash, prepare_dir, rfc3339, write_file, write_npy};

/// The signal (SIGINT, SIGTERM) that asked the `vpm` binary to stop, if one did: a command
/// stops at its next step or iteration, records `"interrupted"` and exits with
/// `128 + signal` ([`interrupted_by`]).
pub fn signal_received() -> Option<i32> {
    crate::signals::received()
}

/// The error of a command stopped by signal `s`: exit status `128 + s`, `what` happened.
pub fn interrupted_by(s: i32, what: &str) -> CliError {
    CliError { code: 128 + s, msg: format!("interrupted by {}: {what}", crate::signals::name(s)) }
}

/// List `path` in its run folder's manifest before writing it by other means than this
/// kit's writers (which list their files themselves), e.g. a log a library writes.
pub fn record_file(path: &std::path::Path) -> CliResult<()> {
    crate::manifest::record(path).map_err(|e| crate::output::write_err(path, e))
}
pub use crate::outputs::short;
pub use crate::progress::Progress;
pub use crate::scene::{absolute, check_name, deserialize_at};

/// Write a VTK PolyData file (`.vtp`) of 3D `points` joined by triangles `polys` and
/// polylines `lines` (runs of consecutive points: (first, count)), with point vector fields
/// (name, 3 values a point), atomically.
pub fn write_vtp_cells(
    path: &Path,
    points: &[f64],
    polys: &[[usize; 3]],
    lines: &[(usize, usize)],
    vectors: &[(&str, &[f64])],
) -> CliResult<()> {
    crate::output::atomic_write_stream(path, false, |f| {
        crate::vtk::write_cells(f, points, polys, lines, vectors)
    })
    .map_err(|e| crate::output::write_err(path, e))
}

/// Create run folder `out` if needed (refusing a path that is not a folder) and lock it for
/// `what` (`"run"`, `"match"`, …) until the returned guard is dropped.
pub fn open_run_folder(out: &Path, what: &str) -> CliResult<FolderLock> {
    if out.exists() && !out.is_dir() {
        return Err(CliError::input(format!("output folder {}: exists and is not a folder", out.display())));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", out.display())))?;
    FolderLock::acquire(out, what)
}
