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
    crate::manifest::record(path)?;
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

/// `atomic_write` with the program's error.
pub fn write_file(path: &Path, bytes: &[u8]) -> CliResult<()> {
    atomic_write(path, bytes).map_err(|e| write_err(path, e))
}

/// Write a float64 NPY file atomically, streamed (particle arrays of a million particles
/// are not copied into a byte buffer first).
pub fn write_npy(path: &Path, shape: &[usize], data: &[f64]) -> CliResult<()> {
    atomic_write_stream(path, false, |f| super::npy::write_f64(std::io::BufWriter::new(f), shape, data))
        .map_err(|e| write_err(path, e))
}

/// Write a float64 NPY file atomically, streamed from `data` (no copy in memory).
pub fn write_npy_stream(path: &Path, shape: &[usize], data: impl IntoIterator<Item = f64>) -> CliResult<()> {
    atomic_write_stream(path, false, |f| {
        super::npy::write_f64_stream(std::io::BufWriter::new(f), shape, data)
    })
    .map_err(|e| write_err(path, e))
}

/// Write an int64 NPY file atomically, streamed from `data`.
pub fn write_npy_i64(path: &Path, shape: &[usize], data: impl IntoIterator<Item = i64>) -> CliResult<()> {
    atomic_write_stream(path, false, |f| super::npy::write_i64(std::io::BufWriter::new(f), shape, data))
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

/// At most 60 characters of `text`, for a message.
fn clip(text: &str) -> String {
    match text.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// The first `len` bytes of a log: `header`, then whole rows (each ends in a newline) whose
/// first field, the step, increases and ends at or before `last`.
fn check_prefix(file: &File, len: u64, header: &str, last: u64) -> Result<(), String> {
    use std::io::{BufRead, Read};
    let lines = std::io::BufReader::new(file.take(len)).split(b'\n');
    let mut read = 0u64;
    let mut previous: Option<u64> = None;
    let mut first = true;
    for line in lines {
        let line = line.map_err(|e| format!("cannot read it: {e}"))?;
        let text = std::str::from_utf8(&line).map_err(|_| "it is not UTF-8 text".to_string())?;
        read += line.len() as u64 + 1;
        if read > len {
            return Err(format!("its first {len} bytes end inside a row"));
        }
        if std::mem::take(&mut first) {
            if text != header {
                return Err(format!("its header is {:?}, not {header:?}", clip(text)));
            }
            continue;
        }
        let step = text.split(',').next().and_then(|s| s.parse::<u64>().ok());
        match step {
            Some(s) if s <= last && previous.map_or(true, |p| s > p) => previous = Some(s),
            _ => return Err(format!("the row {:?} is not a row of this run", clip(text))),
        }
    }
    if first && len > 0 {
        return Err("it has no header".into());
    }
    Ok(())
}

impl CsvLog {
    /// Create with a header row.
    pub fn create(path: PathBuf, header: &str) -> CliResult<Self> {
        check_regular(&path).map_err(|e| CliError::input(format!("cannot write {}: {e}", path.display())))?;
        crate::manifest::record(&path).map_err(|e| write_err(&path, e))?;
        let mut file = File::create(&path).map_err(|e| write_err(&path, e))?;
        let h = format!("{header}\n");
        file.write_all(h.as_bytes()).map_err(|e| write_err(&path, e))?;
        file.flush().map_err(|e| write_err(&path, e))?;
        Ok(Self { path, file, line: String::with_capacity(256), len: h.len() as u64 })
    }
    /// Reopen for appending, cut to `len` bytes (what the checkpoint of step `step` saw),
    /// after checking that those bytes still read as this log: `header`, then whole rows whose
    /// steps increase and end at or before `step`.
    pub fn reopen(path: PathBuf, len: u64, header: &str, step: u64) -> CliResult<Self> {
        check_regular(&path)
            .map_err(|e| CliError::input(format!("cannot reopen {}: {e}", path.display())))?;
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
        if let Err(why) = check_prefix(&file, len, header, step) {
            return Err(CliError::input(format!(
                "{}: {why}; the run folder was modified since the checkpoint of step {step} (rerun the scene)",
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

/// The sub-folders every run writes into.
const SUBFOLDERS: [&str; 3] = ["snapshots", "final", "checkpoints"];
/// Every sub-folder vpm may write into (plots by `vpm plot`, vtk with `output.vtk`).
const ALL_SUBFOLDERS: [&str; 5] = ["snapshots", "final", "checkpoints", "plots", "vtk"];

/// What an entry of a run folder is, in words ("a FIFO", "a symbolic link", ...).
fn kind(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_symlink() {
        "symbolic link"
    } else if t.is_dir() {
        "folder"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_socket() {
        "socket"
    } else if t.is_block_device() || t.is_char_device() {
        "device"
    } else {
        "file"
    }
}

/// A file vpm opens in place (a CSV log, the manifest) is a regular file or absent: a FIFO
/// would block the open forever, a link would carry the writes out of the run folder, a
/// folder or device is not vpm's. (Files replaced whole are renamed into place, which
/// follows nothing.)
pub fn check_regular(path: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "it is a {}, not a file vpm wrote; vpm writes only regular files in its run folder (move it away or choose another folder)",
                kind(m.file_type())
            ),
        )),
        _ => Ok(()),
    }
}

/// The run sub-folders of `dir` that exist are folders, not links to one elsewhere (vpm
/// would write through them) nor files.
pub fn check_subfolders(dir: &Path) -> CliResult<()> {
    for sub in ALL_SUBFOLDERS {
        match std::fs::symlink_metadata(dir.join(sub)) {
            Ok(m) if !m.file_type().is_dir() => {
                return Err(CliError::input(format!(
                    "run folder {}: {sub} is a {}, not a folder; vpm writes only inside its run folder, so nothing was changed (move it away or choose another folder)",
                    dir.display(),
                    kind(m.file_type())
                )))
            }
            _ => {}
        }
    }
    Ok(())
}

/// Make sure `dir` can be used as a run folder and track its files
/// (`manifest.txt`, see the README's run-folder contract): create it, refuse a non-empty folder that is not a vpm run, and
/// mark it (an empty `manifest.txt`, then `run.json` with status `starting`) before anything
/// else is written, so that a run killed in its first milliseconds still leaves a folder vpm
/// recognises. A fresh run into an earlier run's folder first checks that it can write there
/// (so a refused run changes nothing), then removes exactly the files that run's
/// `manifest.txt` lists; anything else the folder holds is kept, in vpm's sub-folders too.
pub fn prepare_dir(dir: &Path) -> CliResult<crate::manifest::Tracked> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!("output folder {}: exists and is not a folder", dir.display())));
    }
    let nonempty = std::fs::read_dir(dir)
        .map(|r| r.flatten().any(|e| e.file_name() != crate::lock::LOCK_FILE))
        .unwrap_or(false);
    let earlier = if nonempty { Some(earlier_files(dir)?) } else { None };
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::input(format!("output folder {}: cannot create: {e}", dir.display())))?;
    check_writable(dir)?;
    let marker = "{\n  \"program\": \"vpm\",\n  \"status\": \"starting\"\n}\n";
    let not_writable =
        |e: std::io::Error| CliError::input(format!("output folder {}: not writable: {e}", dir.display()));
    atomic_write(&dir.join("run.json"), marker.as_bytes()).map_err(not_writable)?;
    if let Some(listed) = &earlier {
        crate::manifest::remove_listed(dir, listed)?;
    }
    atomic_write(&dir.join(crate::manifest::MANIFEST), b"").map_err(not_writable)?;
    let tracked = crate::manifest::Tracked::new(dir)?;
    ensure_subfolders(dir)?;
    Ok(tracked)
}

/// The files an earlier run in `dir` listed; an error when `dir` is not a vpm run folder or
/// has no manifest (a run of a vpm before the manifest: its files cannot be told from the
/// user's, so none is removed).
fn earlier_files(dir: &Path) -> CliResult<std::collections::BTreeSet<String>> {
    if !is_run_folder(dir) {
        return Err(CliError::input(format!(
            "output folder {}: not empty and not a vpm run folder (no run.json written by vpm); choose another --out",
            dir.display()
        )));
    }
    check_subfolders(dir)?;
    let listed = crate::manifest::read(dir)?;
    if listed.is_none() && run_status(dir).as_deref() == Some("starting") {
        // Killed between its marker and its (empty) manifest: it wrote nothing else.
        return Ok(Default::default());
    }
    listed.ok_or_else(|| {
        CliError::input(format!(
            "output folder {}: an earlier run without a {} (written by an older vpm): vpm cannot tell its files from yours there and removes none; move the folder away or choose another --out",
            dir.display(),
            crate::manifest::MANIFEST
        ))
    })
}

/// Create and remove a probe file in `dir` and in each of its existing run sub-folders, so
/// that a folder vpm cannot write is refused before anything in it changes.
fn check_writable(dir: &Path) -> CliResult<()> {
    let subs = SUBFOLDERS.iter().map(|s| dir.join(s)).filter(|p| p.is_dir());
    for p in std::iter::once(dir.to_path_buf()).chain(subs) {
        let probe = p.join(format!(".vpm-probe.tmp{}", std::process::id()));
        std::fs::OpenOptions::new().write(true).create_new(true).open(&probe).map_err(|e| {
            CliError::input(format!(
                "output folder {}: cannot write in {}: {e}; nothing was changed",
                dir.display(),
                p.display()
            ))
        })?;
        let _ = std::fs::remove_file(&probe);
    }
    Ok(())
}

/// The sub-folders a resumed run writes into, recreated if they were deleted.
pub fn ensure_subfolders(dir: &Path) -> CliResult<()> {
    check_subfolders(dir)?;
    for sub in SUBFOLDERS {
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
