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
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp{}-{n}", std::process::id()));
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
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

pub fn write_err(path: &Path, e: std::io::Error) -> CliError {
    CliError::run(format!("cannot write {}: {e}", path.display()))
}

/// [`atomic_write`] with the program's error.
pub fn write_file(path: &Path, bytes: &[u8]) -> CliResult<()> {
    atomic_write(path, bytes).map_err(|e| write_err(path, e))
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

/// The git commit of the source tree the program was built from, if known.
pub fn git_hash() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    std::process::Command::new("git")
        .args(["-C", dir, "rev-parse", "HEAD"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Make sure `dir` can be used as a run folder: create it, refuse a non-empty folder that
/// is not a vpm run, check that it is writable. A fresh run into an earlier run's folder
/// removes that run's outputs: its sub-folders, the generic logs and the model logs `logs`.
pub fn prepare_dir(dir: &Path, fresh: bool, logs: &[&str]) -> CliResult<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!("output folder {}: exists and is not a folder", dir.display())));
    }
    if fresh && dir.is_dir() {
        let nonempty = std::fs::read_dir(dir).map(|mut r| r.next().is_some()).unwrap_or(false);
        if nonempty && !dir.join("scene.toml").exists() {
            return Err(CliError::input(format!(
                "output folder {}: not empty and not a vpm run folder (no scene.toml); choose another --out",
                dir.display()
            )));
        }
        if nonempty {
            for sub in ["snapshots", "final", "checkpoints", "vtk", "plots"] {
                let p = dir.join(sub);
                if p.is_dir() {
                    std::fs::remove_dir_all(&p).map_err(|e| {
                        CliError::input(format!("output folder {}: cannot clear {sub}/: {e}", dir.display()))
                    })?;
                }
            }
            let generic = ["diagnostics.csv", "pj.csv", "energy.csv", "run.json", "loops.json"];
            for f in generic.iter().chain(logs) {
                let _ = std::fs::remove_file(dir.join(f));
            }
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", dir.display())))?;
    let probe = dir.join(".vpm-write-test");
    std::fs::write(&probe, b"")
        .map_err(|e| CliError::input(format!("output folder {}: not writable: {e}", dir.display())))?;
    let _ = std::fs::remove_file(probe);
    for sub in ["snapshots", "final", "checkpoints"] {
        let p = dir.join(sub);
        std::fs::create_dir_all(&p)
            .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", p.display())))?;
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
