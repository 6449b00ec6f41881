//! The run folder's contract: vpm removes only files it wrote itself.
//!
//! Every file a run writes into its folder is listed in the folder's `manifest.txt`, one path
//! relative to the folder per line, *before* the file is written. That covers the outputs,
//! the logs, the plots (`vpm plot` too) and the checkpoints, so the list is complete even for
//! a run killed mid-write. A fresh run into an earlier run's folder removes exactly the files
//! listed there. It removes only regular files, never through a symbolic link, and never
//! `run.json`, `manifest.txt` or the lock, which it rewrites. A file of the user's with a name
//! vpm does not write is therefore never touched, inside vpm's sub-folders too.
//!
//! Writers record their path with [`record`]. It finds the run folder from the folders
//! [`Tracked`] has registered in this process. A path under no tracked folder is written
//! without a record: a figure saved elsewhere, a test's scratch file.

use std::collections::BTreeSet;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

use crate::error::{CliError, CliResult};

/// The manifest's file name in a run folder.
pub const MANIFEST: &str = "manifest.txt";

/// The most bytes of a manifest read (about a million file names).
pub const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// Folders tracked in this process: (folder, names already listed, how many guards hold it).
static TRACKED: Mutex<Vec<(PathBuf, BTreeSet<String>, usize)>> = Mutex::new(Vec::new());

/// While alive, the files written under `dir` are listed in its manifest.
#[derive(Debug)]
#[must_use = "files are recorded only while the guard lives"]
pub struct Tracked {
    dir: PathBuf,
}

impl Tracked {
    /// Track `dir` (which exists), continuing its manifest if it has one.
    pub fn new(dir: &Path) -> CliResult<Self> {
        crate::output::check_regular(&dir.join(MANIFEST))
            .map_err(|e| CliError::input(format!("run folder {}: {MANIFEST}: {e}", dir.display())))?;
        let listed = read(dir)?.unwrap_or_default();
        let mut t = TRACKED.lock().unwrap_or_else(|e| e.into_inner());
        match t.iter_mut().find(|(d, _, _)| d == dir) {
            Some(entry) => entry.2 += 1,
            None => t.push((dir.to_path_buf(), listed, 1)),
        }
        Ok(Self { dir: dir.to_path_buf() })
    }
}

impl Drop for Tracked {
    fn drop(&mut self) {
        let mut t = TRACKED.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = t.iter().position(|(d, _, _)| *d == self.dir) {
            t[k].2 -= 1;
            if t[k].2 == 0 {
                t.swap_remove(k);
            }
        }
    }
}

/// The innermost tracked folder holding `path` (a sweep's runs lie inside its folder), with
/// its listed names, and `path` relative to it.
fn owner<'a>(
    t: &'a mut [(PathBuf, BTreeSet<String>, usize)],
    path: &Path,
) -> Option<(&'a Path, &'a mut BTreeSet<String>, String)> {
    let (dir, listed, _) = t
        .iter_mut()
        .filter(|(d, _, _)| path.starts_with(d))
        .max_by_key(|(d, _, _)| d.components().count())?;
    let rel = path.strip_prefix(&*dir).ok()?.to_str()?.to_string();
    Some((dir.as_path(), listed, rel))
}

/// Whether `path` is listed in the manifest of the tracked run folder it lies in: a file
/// vpm wrote, which it may remove (an older checkpoint).
pub fn is_listed(path: &Path) -> bool {
    let mut t = TRACKED.lock().unwrap_or_else(|e| e.into_inner());
    owner(&mut t, path).is_some_and(|(_, listed, rel)| listed.contains(&rel))
}

/// List `path` in the manifest of the tracked run folder it lies in (if any), before it is
/// written. An error means the file must not be written: it could not be listed.
pub fn record(path: &Path) -> std::io::Result<()> {
    let mut t = TRACKED.lock().unwrap_or_else(|e| e.into_inner());
    let Some((dir, listed, rel)) = owner(&mut t, path) else {
        return Ok(());
    };
    let is_manifest = path.file_name().is_some_and(|n| n == MANIFEST);
    if rel.is_empty() || is_manifest || listed.contains(&rel) {
        return Ok(());
    }
    let manifest = dir.join(MANIFEST);
    crate::output::check_regular(&manifest)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", manifest.display())))?;
    let mut f = OpenOptions::new().create(true).append(true).open(&manifest)?;
    f.write_all(format!("{rel}\n").as_bytes())?;
    listed.insert(rel);
    Ok(())
}

/// The files listed in `dir`'s manifest (`None` when it has none). Lines that are not plain
/// relative paths inside the folder (absolute, with `..`) are dropped: a forged manifest
/// names nothing outside the folder.
pub fn read(dir: &Path) -> CliResult<Option<BTreeSet<String>>> {
    let path = dir.join(MANIFEST);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(None);
    }
    let text = crate::input::read_text_bounded(&path, MANIFEST, MAX_MANIFEST_BYTES)?;
    Ok(Some(text.lines().filter(|l| inside(l)).map(str::to_string).collect()))
}

/// Whether `rel` is a plain relative path (only normal components).
fn inside(rel: &str) -> bool {
    !rel.is_empty() && Path::new(rel).components().all(|c| matches!(c, Component::Normal(_)))
}

/// Whether `rel` under `dir` is a regular file reached through no symbolic link.
fn plain_file(dir: &Path, rel: &str) -> bool {
    let mut p = dir.to_path_buf();
    let parts: Vec<_> = Path::new(rel).components().collect();
    for (k, c) in parts.iter().enumerate() {
        p.push(c);
        let Ok(m) = std::fs::symlink_metadata(&p) else { return false };
        let last = k + 1 == parts.len();
        if m.file_type().is_symlink() || (last && !m.is_file()) || (!last && !m.is_dir()) {
            return false;
        }
    }
    true
}

/// Remove the files of the earlier run that `listed` names (see the module doc); the
/// sub-folders they leave empty go too. Files vpm rewrites itself (`run.json`, the manifest,
/// the lock) are kept.
pub fn remove_listed(dir: &Path, listed: &BTreeSet<String>) -> CliResult<()> {
    let keep = ["run.json", MANIFEST, crate::lock::LOCK_FILE];
    let mut parents = BTreeSet::new();
    for rel in listed.iter().filter(|r| !keep.contains(&r.as_str())) {
        if !plain_file(dir, rel) {
            continue;
        }
        std::fs::remove_file(dir.join(rel)).map_err(|e| {
            CliError::input(format!(
                "output folder {}: cannot remove the earlier run's {rel}: {e}",
                dir.display()
            ))
        })?;
        if let Some(parent) = Path::new(rel).parent().filter(|p| !p.as_os_str().is_empty()) {
            parents.insert(parent.to_path_buf());
        }
    }
    for p in parents.iter().rev() {
        let full = dir.join(p);
        if std::fs::symlink_metadata(&full).is_ok_and(|m| m.is_dir()) {
            let _ = std::fs::remove_dir(full); // only if empty
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vpm-manifest-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("final")).unwrap();
        d
    }

    #[test]
    fn only_listed_plain_files_are_removed() {
        let d = tmp("remove");
        let outside = tmp("outside");
        std::fs::write(outside.join("precious.npy"), b"x").unwrap();
        std::fs::write(d.join("final/q.npy"), b"x").unwrap();
        std::fs::write(d.join("final/mine.npy"), b"x").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(&outside, d.join("snapshots")).unwrap();
        let listed: BTreeSet<String> =
            ["final/q.npy", "snapshots/precious.npy", "../outside/precious.npy", "/etc/passwd", "run.json"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        std::fs::write(d.join(MANIFEST), listed.iter().cloned().collect::<Vec<_>>().join("\n")).unwrap();
        let read_back = read(&d).unwrap().unwrap();
        assert!(!read_back.contains("../outside/precious.npy") && !read_back.contains("/etc/passwd"));
        remove_listed(&d, &read_back).unwrap();
        assert!(!d.join("final/q.npy").exists());
        assert!(d.join("final/mine.npy").exists(), "a file vpm did not list is kept");
        assert!(outside.join("precious.npy").exists(), "nothing is removed through a symbolic link");
        let _ = std::fs::remove_dir_all(&d);
        let _ = std::fs::remove_dir_all(&outside);
    }

    #[test]
    fn writes_under_a_tracked_folder_are_listed_once() {
        let d = tmp("record");
        {
            let _t = Tracked::new(&d).unwrap();
            record(&d.join("final/q.npy")).unwrap();
            record(&d.join("final/q.npy")).unwrap();
            record(&d.join("diagnostics.csv")).unwrap();
        }
        record(&d.join("final/p.npy")).unwrap(); // no longer tracked
        let text = std::fs::read_to_string(d.join(MANIFEST)).unwrap();
        assert_eq!(text, "final/q.npy\ndiagnostics.csv\n");
        let _ = std::fs::remove_dir_all(&d);
    }
}
