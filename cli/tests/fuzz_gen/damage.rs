//! The damage of the hostile classes (`hostile.rs`): hostile paths, entries of a run folder
//! replaced by special files, forged checkpoint bytes.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::Path;

use super::Rng;

/// What the user's files hold (they must still hold it afterwards).
pub const USER_FILE: &[u8] = b"the user's own data\n";

/// A path variant for the `paths` class, relative to the case folder `c` (which it may
/// prepare: files, links, folders).
pub fn hostile_path(rng: &mut Rng, c: &Path, role: &str) -> OsString {
    let name = |s: &str| OsString::from(format!("{role}{s}"));
    match rng.below(11) {
        0 => name(" with spaces and ünïcode ✓"),
        1 => {
            let mut b = role.as_bytes().to_vec();
            b.extend_from_slice(b"-\xff\xfe-latin1-\xe9");
            OsString::from_vec(b)
        }
        2 => name(&"x".repeat(250 - role.len())),
        3 => name(&"y".repeat(300)),
        4 => OsString::from(format!("a/../b/../{role}")),
        5 => {
            let _ = std::fs::write(c.join(format!("{role}-file")), USER_FILE);
            OsString::from(format!("{role}-file/inside"))
        }
        6 => {
            let _ = std::fs::create_dir_all(c.join("real"));
            let _ = std::os::unix::fs::symlink("real", c.join(format!("{role}-link")));
            name("-link")
        }
        7 => {
            let _ = std::os::unix::fs::symlink("nowhere/at/all", c.join(format!("{role}-dangling")));
            name("-dangling")
        }
        8 => OsString::from(format!("{}/", "d/".repeat(40) + role)),
        9 => OsString::from("."),
        _ => OsString::from(format!("-{role}")),
    }
}

/// What replaces a file or folder of a run in the `special files` class.
pub fn damage(rng: &mut Rng, target: &Path, victim: &Path) -> String {
    let _ = std::fs::remove_dir_all(target);
    let _ = std::fs::remove_file(target);
    let link = |to: &Path| {
        let _ = std::os::unix::fs::symlink(to, target);
    };
    match rng.below(9) {
        0 => {
            let _ = std::process::Command::new("mkfifo").arg(target).status();
            "a FIFO".into()
        }
        1 => {
            link(Path::new("/dev/zero"));
            "a link to /dev/zero".into()
        }
        2 => {
            link(victim);
            "a link to a folder outside the run".into()
        }
        3 => {
            link(&victim.join("keep.txt"));
            "a link to a file outside the run".into()
        }
        4 => {
            link(Path::new("/nonexistent/vpm-fuzz"));
            "a dangling link".into()
        }
        5 => {
            let _ = std::fs::create_dir_all(target);
            "a folder".into()
        }
        6 => {
            let _ = std::fs::write(target, b"");
            "an empty file".into()
        }
        7 => {
            let bytes: Vec<u8> = (0..1 + rng.below(4096)).map(|_| rng.next() as u8).collect();
            let _ = std::fs::write(target, bytes);
            "random bytes".into()
        }
        _ => {
            let _ = std::fs::write(target, &USER_FILE[..7]);
            "a short text".into()
        }
    }
}

/// FNV-1a 64-bit, the checkpoint's checksum (driver/src/checkpoint.rs).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100000001b3))
}

/// A forgery of checkpoint bytes `b`.
pub fn forge(rng: &mut Rng, b: &mut Vec<u8>, other: &[u8]) -> String {
    let reseal = |b: &mut Vec<u8>| {
        if b.len() >= 16 {
            let n = b.len() - 8;
            let sum = fnv1a(&b[..n]);
            b[n..].copy_from_slice(&sum.to_le_bytes());
        }
    };
    let words = [
        u64::MAX,
        0,
        1,
        3,
        1 << 40,
        20,
        21,
        15,
        f64::NAN.to_bits(),
        f64::INFINITY.to_bits(),
        (-1.0f64).to_bits(),
    ];
    match rng.below(6) {
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            "bytes flipped".into()
        }
        1 => {
            // A header word (hash, dim, step, t, n, has-J) or a word further in, resealed.
            let span = if rng.chance(0.5) { 6 } else { (b.len() / 8).max(2) - 1 };
            let w = 1 + rng.below(span);
            let v = *rng.pick(&words);
            if 8 * w + 8 <= b.len().saturating_sub(8) {
                b[8 * w..8 * w + 8].copy_from_slice(&v.to_le_bytes());
            }
            reseal(b);
            format!("word {w} set to {v:#x}, checksum valid")
        }
        2 => {
            let keep = rng.below(b.len());
            b.truncate(keep);
            format!("cut to {keep} bytes")
        }
        3 => {
            let n = 1 + rng.below(64);
            let at = b.len().saturating_sub(8);
            let extra: Vec<u8> = (0..8 * n).map(|_| rng.next() as u8).collect();
            b.splice(at..at, extra);
            reseal(b);
            format!("{n} words inserted, checksum valid")
        }
        4 => {
            b.clear();
            b.extend_from_slice(other);
            "another scene's checkpoint".into()
        }
        _ => {
            b.clear();
            "emptied".into()
        }
    }
}
