//! An exclusive lock on a run folder for `run`, `resume` and `plot`: the file `.vpm.lock`
//! holding the holder's pid, created with `create_new` (atomic on POSIX file systems). A
//! second process gets exit status 2 naming the holder. The lock records the holder's pid
//! and program; a lock whose process is gone (no `/proc/<pid>`, or that pid now runs
//! another program) is stale and taken over, so a run killed with SIGKILL never blocks the
//! folder. The lock is released on drop.

use std::io::Write;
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

impl FolderLock {
    /// Take the lock of folder `dir` (which must exist) for `what` (`run`, `resume`, `plot`).
    pub fn acquire(dir: &Path, what: &str) -> CliResult<Self> {
        let path = dir.join(LOCK_FILE);
        for _ in 0..3 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = writeln!(f, "{} {}", std::process::id(), own_program());
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text =
                        crate::input::read_text_bounded(&path, "lock file", crate::input::MAX_INFO_BYTES)
                            .unwrap_or_default();
                    let (pid, program) = text.trim().split_once(' ').unwrap_or((text.trim(), ""));
                    match pid.parse::<u32>() {
                        Ok(pid) if pid == std::process::id() => {
                            return Err(CliError::input(format!(
                                "{}: this process already holds the folder's lock",
                                dir.display()
                            )))
                        }
                        Ok(pid) if holder_alive(pid, program) => {
                            return Err(CliError::input(format!(
                                "output folder {}: in use by vpm process {pid} (lock file {}); wait for it to finish, or choose another folder for this {what}",
                                dir.display(),
                                path.display()
                            )))
                        }
                        // Stale (its process is gone) or half-written by a process killed
                        // between creating and writing it: take it over.
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => {
                    return Err(CliError::input(format!(
                        "output folder {}: cannot create the lock file {}: {e}",
                        dir.display(),
                        path.display()
                    )))
                }
            }
        }
        Err(CliError::input(format!(
            "output folder {}: cannot take the lock {} (another process keeps recreating it)",
            dir.display(),
            path.display()
        )))
    }
}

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
        // A half-written lock (killed between create and write).
        std::fs::write(dir.join(LOCK_FILE), "").unwrap();
        drop(FolderLock::acquire(&dir, "run").unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
