//! Files the user gives (scenes, NPY inputs) and the files of a run folder, checked before
//! they are read and read with a bound: a FIFO or a device (a link to `/dev/zero`) is refused
//! instead of blocking or filling memory, and a file larger than its kind can be (a sparse
//! 2 GB "scene") is refused from its size before a byte is read.

use std::io::Read;
use std::path::Path;

use crate::error::{CliError, CliResult};

/// The largest scene file (a scene is a few kilobytes of TOML).
pub const MAX_SCENE_BYTES: u64 = 16 << 20;
/// The largest `run.json` or lock file vpm reads.
pub const MAX_INFO_BYTES: u64 = 1 << 20;
/// The largest CSV log vpm reads back (a plot, a sweep result).
pub const MAX_CSV_BYTES: u64 = 1 << 30;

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

/// The bytes of regular file `path`, at most `max` of them (more is an error naming the
/// file and the bound, raised from the file's size before anything is read).
pub fn read_bounded(path: &Path, what: &str, max: u64) -> CliResult<Vec<u8>> {
    regular_file(path, what)?;
    let err = |e: std::io::Error| CliError::input(format!("{what} {}: cannot read: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(err)?;
    let len = file.metadata().map_err(err)?.len();
    let too_big = |n: u64| {
        CliError::input(format!("{what} {}: {n} bytes; a {what} holds at most {max} bytes", path.display()))
    };
    if len > max {
        return Err(too_big(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // A file that grows while it is read stops at the bound too.
    file.take(max + 1).read_to_end(&mut bytes).map_err(err)?;
    if bytes.len() as u64 > max {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_text_bounded(path: &Path, what: &str, max: u64) -> CliResult<String> {
    let bytes = read_bounded(path, what, max)?;
    String::from_utf8(bytes)
        .map_err(|_| CliError::input(format!("{what} {}: not UTF-8 text", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_oversized_files_are_refused_without_reading() {
        let dir = std::env::temp_dir().join(format!("vpm-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_bounded(Path::new("/dev/zero"), "run.json", 1 << 20).unwrap_err();
        assert!(e.msg.contains("not a regular file"), "{}", e.msg);
        let fifo = dir.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
        if made {
            let e = read_bounded(&fifo, "run.json", 1 << 20).unwrap_err();
            assert!(e.msg.contains("not a regular file"), "{}", e.msg);
        }
        let sparse = dir.join("sparse.toml");
        let f = std::fs::File::create(&sparse).unwrap();
        f.set_len(2 << 30).unwrap(); // 2 GiB of holes: nothing is written or read
        let e = read_bounded(&sparse, "scene file", MAX_SCENE_BYTES).unwrap_err();
        assert!(e.msg.contains("2147483648 bytes") && e.msg.contains("at most 16777216"), "{}", e.msg);
        std::fs::write(dir.join("ok.txt"), "abc").unwrap();
        assert_eq!(read_text_bounded(&dir.join("ok.txt"), "file", 3).unwrap(), "abc");
        assert!(read_text_bounded(&dir.join("ok.txt"), "file", 2).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
