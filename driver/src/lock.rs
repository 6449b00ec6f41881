//! An exclusive lock on a run folder for `run`, `resume` and `plot`: the file `.vpm.lock`
//! holding the holder's pid, complete when it appears (written aside, then hard-linked into
//! place, which fails atomically when the lock exists). A second process gets exit status 2
//! naming the holder. The lock records the holder's pid
//! and program; a lock whose process is gone (no `/proc/<pid>`, or that pid now runs
//! another program) is stale and taken over, so a run killed with SIGKILL never blocks the
//! folder. The lock is released on drop.

use std::path::{Path, PathBuf};

use crate::error::{CliError, CliResult};

/// Name of the lock file inside a run folder.
pub const LOCK_FILE: &str = ".vpm.lock";

/// A held lock; removes its file when dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

/// The first argument of process `pid`'s command line (`None`: no such process).
fn argv0_of(pid: u32) -> Option<String> {
    let cmd = std::fs::read(Path::new("/proc").join(pid.to_string()).join("cmdline")).ok()?;
    let argv0 = cmd.split(|&b| b == 0).next().unwrap_or(&[]);
    Some(String::from_utf8_lossy(argv0).into_owned())
}

/// This process's program, as written into the lock.
fn own_program() -> String {
    argv0_of(std::process::id()).unwrap_or_default()
}

/// Whether the holder `pid` running `program` is alive (Linux `/proc`; elsewhere a lock is
/// held while its file exists). A pid reused by another program is not the holder.
fn holder_alive(pid: u32, program: &str) -> bool {
    if !Path::new("/proc").is_dir() {
        return true;
    }
    argv0_of(pid).is_some_and(|p| program.is_empty() || p == program)
}

/// A lock file whose content cannot be read as `pid program` is taken for abandoned only
/// once it is this old: a vpm before the atomic lock could leave one, for an instant, while
/// it wrote it.
const UNREADABLE_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// What the lock file at `path` says about its holder.
enum Holder {
    /// This process.
    Me,
    /// A live process (pid).
    Alive(u32),
    /// Gone, or an unreadable lock older than [`UNREADABLE_GRACE`]: take it over.
    Stale(String),
    /// Unreadable and young: look again shortly.
    Unsure,
    /// The file vanished between the attempts: try again.
    Vanished,
}

fn holder(path: &Path) -> Holder {
    let Ok(meta) = std::fs::symlink_metadata(path) else { return Holder::Vanished };
    let text =
        crate::input::read_text_bounded(path, "lock file", crate::input::MAX_INFO_BYTES).unwrap_or_default();
    let (pid, program) = text.trim().split_once(' ').unwrap_or((text.trim(), ""));
    match pid.parse::<u32>() {
        Ok(pid) if pid == std::process::id() => Holder::Me,
        Ok(pid) if holder_alive(pid, program) => Holder::Alive(pid),
        Ok(_) => Holder::Stale(text),
        Err(_) => {
            let age = meta.modified().ok().and_then(|m| m.elapsed().ok()).unwrap_or_default();
            if age >= UNREADABLE_GRACE {
                Holder::Stale(text)
            } else {
                Holder::Unsure
            }
        }
    }
}

impl FolderLock {
    /// Take the lock of folder `dir` (which must exist) for `what` (`run`, `resume`, `plot`).
    ///
    /// The lock file appears with its content at once: it is written under a name of this
    /// process's own and hard-linked to `.vpm.lock`, which fails when that exists. So two
    /// processes starting together never both hold it, and none sees an empty lock. A stale
    /// lock is moved aside under a unique name and, if what was moved is still the stale
    /// lock, removed before the next attempt.
    pub fn acquire(dir: &Path, what: &str) -> CliResult<Self> {
        let path = dir.join(LOCK_FILE);
        let n = TAKEN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mine = dir.join(format!("{LOCK_FILE}.new.{}.{n}", std::process::id()));
        let cannot = |e: std::io::Error| {
            CliError::input(format!(
                "output folder {}: cannot create the lock file {}: {e}",
                dir.display(),
                path.display()
            ))
        };
        let _ = std::fs::remove_file(&mine);
        std::fs::write(&mine, format!("{} {}\n", std::process::id(), own_program())).map_err(cannot)?;
        let result = Self::link(dir, &path, &mine, what);
        let _ = std::fs::remove_file(&mine);
        result
    }

    fn link(dir: &Path, path: &Path, mine: &Path, what: &str) -> CliResult<Self> {
        let deadline = std::time::Instant::now() + 2 * UNREADABLE_GRACE;
        while std::time::Instant::now() < deadline {
            match std::fs::hard_link(mine, path) {
                Ok(()) => return Ok(Self { path: path.to_path_buf() }),
                Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => {
                    return Err(CliError::input(format!(
                        "output folder {}: cannot create the lock file {}: {e}",
                        dir.display(),
                        path.display()
                    )))
                }
                Err(_) => {}
            }
            match holder(path) {
                Holder::Me => {
                    return Err(CliError::input(format!(
                        "{}: this process already holds the folder's lock",
                        dir.display()
                    )))
                }
                Holder::Alive(pid) => {
                    return Err(CliError::input(format!(
                        "output folder {}: in use by vpm process {pid} (lock file {}); wait for it to finish, or choose another folder for this {what}",
                        dir.display(),
                        path.display()
                    )))
                }
                Holder::Stale(text) => take_aside(path, &text),
                Holder::Unsure => std::thread::sleep(std::time::Duration::from_millis(20)),
                Holder::Vanished => {}
            }
        }
        Err(CliError::input(format!(
            "output folder {}: cannot take the lock {} (another process keeps recreating it)",
            dir.display(),
            path.display()
        )))
    }
}

/// Move the stale lock at `path` (which read as `text`) aside; remove it if what was moved
/// is that lock, or put it back if another process had replaced it meanwhile.
fn take_aside(path: &Path, text: &str) {
    let n = TAKEN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let aside = path.with_file_name(format!("{LOCK_FILE}.stale.{}.{n}", std::process::id()));
    if std::fs::rename(path, &aside).is_err() {
        return;
    }
    // Bounded: a FIFO or a device in the lock's place is not read (it would block forever).
    let moved = crate::input::read_text_bounded(&aside, "lock file", crate::input::MAX_INFO_BYTES)
        .unwrap_or_default();
    if moved != text {
        // A live lock taken meanwhile: restore it unless yet another appeared.
        let _ = std::fs::hard_link(&aside, path);
    }
    let _ = std::fs::remove_file(&aside);
}

static TAKEN: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_holder_is_refused_and_stale_locks_are_taken_over() {
        let dir = std::env::temp_dir().join(format!("vpm-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = FolderLock::acquire(&dir, "run").unwrap();
        let e = FolderLock::acquire(&dir, "run").unwrap_err();
        assert!(e.msg.contains("already holds"), "{}", e.msg);
        drop(a);
        assert!(!dir.join(LOCK_FILE).exists());
        // A lock left by a process that is gone (pid beyond the kernel's pid range), and one
        // whose pid now runs another program (pid 1 is init, not this test).
        std::fs::write(dir.join(LOCK_FILE), "4294967295 /usr/bin/vpm\n").unwrap();
        drop(FolderLock::acquire(&dir, "run").unwrap());
        std::fs::write(dir.join(LOCK_FILE), "1 /usr/bin/vpm\n").unwrap();
        drop(FolderLock::acquire(&dir, "run").unwrap());
        // A live holder: this process under its own program name, seen from the lock file.
        std::fs::write(dir.join(LOCK_FILE), format!("{} {}\n", std::process::id(), own_program())).unwrap();
        assert!(FolderLock::acquire(&dir, "run").unwrap_err().msg.contains("already holds"));
        std::fs::remove_file(dir.join(LOCK_FILE)).unwrap();
        // An empty lock (an older vpm killed between creating and writing it) is taken over
        // only once it is old: a young one may be a live holder still writing it.
        std::fs::write(dir.join(LOCK_FILE), "").unwrap();
        let t0 = std::time::Instant::now();
        drop(FolderLock::acquire(&dir, "run").unwrap());
        assert!(t0.elapsed() >= UNREADABLE_GRACE / 2, "a young empty lock was taken at once");
        // Two holders at the same instant: exactly one gets the lock (threads of one
        // process stand in for processes here; the link is what decides).
        let dirs = dir.clone();
        let got: Vec<bool> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..8)
                .map(|_| s.spawn(|| FolderLock::acquire(&dirs, "run").map(std::mem::forget).is_ok()))
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(got.iter().filter(|&&g| g).count(), 1, "{got:?}");
        std::fs::remove_file(dir.join(LOCK_FILE)).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
