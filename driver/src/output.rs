//! The output folder: atomic file writes, append-only CSV logs flushed per row, `run.json`.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::error::{CliError, CliResult};

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` atomically: a temporary file in the same folder, fsync, rename.
/// A killed run leaves either the old file or the new one, never a partial file.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic_write_with(path, bytes, false)
}

/// [`atomic_write`], with `durable` also syncing the data to disk before the rename (for
/// checkpoints: they survive a power loss too, not only a killed process).
pub fn atomic_write_with(path: &Path, bytes: &[u8], durable: bool) -> std::io::Result<()> {
    atomic_write_stream(path, durable, |f| f.write_all(bytes))
}

/// [`atomic_write_with`] of what `write` streams into the temporary file.
pub fn atomic_write_stream(
    path: &Path,
    durable: bool,
    write: impl FnOnce(&mut File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp{}-{n}", std::process::id()));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        write(&mut f)?;
        if durable {
            f.sync_data()?;
        }
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Run-time write error (exit status 3), naming the file.
pub fn write_err(path: &Path, e: std::io::Error) -> CliError {
    CliError::run(format!("cannot write {}: {e}", path.display()))
}

/// [`atomic_write`] with the program's error.
pub fn write_file(path: &Path, bytes: &[u8]) -> CliResult<()> {
    atomic_write(path, bytes).map_err(|e| write_err(path, e))
}

/// Write a float64 NPY file atomically, streamed (particle arrays of a million particles
/// are not copied into a byte buffer first).
pub fn write_npy(path: &Path, shape: &[usize], data: &[f64]) -> CliResult<()> {
    atomic_write_stream(path, false, |f| super::npy::write_f64(std::io::BufWriter::new(f), shape, data))
        .map_err(|e| write_err(path, e))
}

/// Remove stale temporary files (left by a killed run) from `dir`.
pub fn remove_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// An append-only CSV log: each row is one `write` followed by a flush, so a killed run
/// leaves whole rows (a torn last row is cut off at resume, by the byte length the
/// checkpoint recorded).
pub struct CsvLog {
    pub path: PathBuf,
    file: File,
    line: String,
    len: u64,
}

impl CsvLog {
    /// Create with a header row.
    pub fn create(path: PathBuf, header: &str) -> CliResult<Self> {
        let mut file = File::create(&path).map_err(|e| write_err(&path, e))?;
        let h = format!("{header}\n");
        file.write_all(h.as_bytes()).map_err(|e| write_err(&path, e))?;
        file.flush().map_err(|e| write_err(&path, e))?;
        Ok(Self { path, file, line: String::with_capacity(256), len: h.len() as u64 })
    }
    /// Reopen for appending, cut to `len` bytes (what the checkpoint saw).
    pub fn reopen(path: PathBuf, len: u64) -> CliResult<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| CliError::input(format!("cannot reopen {}: {e}", path.display())))?;
        let have = file.metadata().map(|m| m.len()).unwrap_or(0);
        if have < len {
            return Err(CliError::input(format!(
                "{} has {have} bytes but the checkpoint saw {len}: the run folder was modified",
                path.display()
            )));
        }
        file.set_len(len).map_err(|e| write_err(&path, e))?;
        let mut file = file;
        use std::io::Seek;
        file.seek(std::io::SeekFrom::End(0)).map_err(|e| write_err(&path, e))?;
        Ok(Self { path, file, line: String::with_capacity(256), len })
    }
    /// The row buffer to fill (cleared).
    pub fn row(&mut self) -> &mut String {
        self.line.clear();
        &mut self.line
    }
    /// Write the buffered row (a newline is added) and flush.
    pub fn commit(&mut self) -> CliResult<()> {
        self.line.push('\n');
        self.file.write_all(self.line.as_bytes()).map_err(|e| write_err(&self.path, e))?;
        self.file.flush().map_err(|e| write_err(&self.path, e))?;
        self.len += self.line.len() as u64;
        Ok(())
    }
    /// Bytes written so far.
    pub fn len(&self) -> u64 {
        self.len
    }
    /// Flush to disk.
    pub fn sync(&mut self) {
        let _ = self.file.sync_data();
    }
}

/// Seconds since the epoch as an RFC 3339 UTC timestamp.
pub fn rfc3339(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0);
    let days = secs.div_euclid(86400);
    let rem = secs.rem_euclid(86400);
    // Civil-from-days (H. Hinnant).
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z.rem_euclid(146097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, (rem % 3600) / 60, rem % 60)
}

/// The git commit of the source tree the program was built from ("unknown" when it was not
/// built from a git checkout), fixed at build time by `build.rs`.
pub fn git_hash() -> String {
    env!("VPM_GIT_HASH").to_string()
}

/// A run folder's `run.json`, parsed (`None` when it is missing, not a regular file, too
/// large or not JSON).
fn run_json(dir: &Path) -> Option<serde_json::Value> {
    let path = dir.join("run.json");
    let text = crate::input::read_text_bounded(&path, "run.json", crate::input::MAX_INFO_BYTES).ok()?;
    serde_json::from_str(&text).ok()
}

/// Whether `dir` holds a run written by vpm: its `run.json` carries `"program": "vpm"`
/// (or, for runs before that marker, vpm's own keys). A `scene.toml` alone does not make a
/// run folder.
pub fn is_run_folder(dir: &Path) -> bool {
    run_json(dir).is_some_and(|v| {
        v["program"] == "vpm"
            || (v["command_line"].is_array() && v["status"].is_string() && v["steps"].is_u64())
    })
}

/// The `status` of a run folder's `run.json` (`"finished"`, `"running"`, …), if it has one.
pub fn run_status(dir: &Path) -> Option<String> {
    run_json(dir)?["status"].as_str().map(str::to_string)
}

/// The files vpm writes in each sub-folder of a run (by name): only these are removed when
/// a fresh run reuses the folder.
fn written_by_vpm(sub: &str, name: &str) -> bool {
    let ext = |e: &str| name.ends_with(e);
    match sub {
        "snapshots" | "final" => ext(".npy"),
        "checkpoints" => name.starts_with("ckpt_") && ext(".bin"),
        "vtk" => ext(".vti") || ext(".vtp") || name == "run.pvd",
        "plots" => ext(".png") || ext(".svg"),
        _ => false,
    }
}

/// Remove vpm's files (and its temporaries) from sub-folder `sub` of `dir`; the folder goes
/// too when nothing else is left in it.
fn clear_sub(dir: &Path, sub: &str) -> CliResult<()> {
    let p = dir.join(sub);
    let Ok(rd) = std::fs::read_dir(&p) else { return Ok(()) };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let temp = name.starts_with('.') && name.contains(".tmp");
        if e.path().is_file() && (written_by_vpm(sub, &name) || temp) {
            std::fs::remove_file(e.path()).map_err(|err| {
                CliError::input(format!("output folder {}: cannot clear {sub}/{name}: {err}", dir.display()))
            })?;
        }
    }
    let _ = std::fs::remove_dir(&p); // only if empty
    Ok(())
}

/// Make sure `dir` can be used as a run folder: create it, refuse a non-empty folder that
/// is not a vpm run, check that it is writable, and mark it (`run.json` with status
/// `starting`) before anything else is written, so that a run killed in its first
/// milliseconds still leaves a folder vpm recognises. A fresh run into an earlier run's
/// folder removes only that run's outputs: vpm's files in its sub-folders, the generic
/// logs and the model logs `logs`; anything else the folder holds is kept.
pub fn prepare_dir(dir: &Path, fresh: bool, logs: &[&str]) -> CliResult<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!("output folder {}: exists and is not a folder", dir.display())));
    }
    if fresh && dir.is_dir() {
        let nonempty = std::fs::read_dir(dir)
            .map(|r| r.flatten().any(|e| e.file_name() != crate::lock::LOCK_FILE))
            .unwrap_or(false);
        if nonempty && !is_run_folder(dir) {
            return Err(CliError::input(format!(
                "output folder {}: not empty and not a vpm run folder (no run.json written by vpm); choose another --out",
                dir.display()
            )));
        }
        if nonempty {
            for sub in ["snapshots", "final", "checkpoints", "vtk", "plots"] {
                clear_sub(dir, sub)?;
            }
            let generic = ["diagnostics.csv", "pj.csv", "energy.csv", "loops.json", "scene.toml"];
            for f in generic.iter().chain(logs) {
                let _ = std::fs::remove_file(dir.join(f));
            }
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", dir.display())))?;
    let marker = "{\n  \"program\": \"vpm\",\n  \"status\": \"starting\"\n}\n";
    atomic_write(&dir.join("run.json"), marker.as_bytes())
        .map_err(|e| CliError::input(format!("output folder {}: not writable: {e}", dir.display())))?;
    for sub in ["snapshots", "final", "checkpoints"] {
        let p = dir.join(sub);
        std::fs::create_dir_all(&p)
            .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", p.display())))?;
    }
    Ok(())
}

/// The sub-folders a resumed run writes into, recreated if they were deleted.
pub fn ensure_subfolders(dir: &Path) -> CliResult<()> {
    for sub in ["snapshots", "final", "checkpoints"] {
        let p = dir.join(sub);
        std::fs::create_dir_all(&p).map_err(|e| {
            CliError::input(format!("run folder {}: cannot recreate {sub}/: {e}", dir.display()))
        })?;
    }
    Ok(())
}

/// Six-digit step tag for file names.
pub fn step_tag(step: u64) -> String {
    format!("{step:06}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamp() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(951_782_400 + 3661);
        assert_eq!(rfc3339(t), "2000-02-29T01:01:01Z");
    }
}
