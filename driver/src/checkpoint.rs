//! Checkpoints: the full integrated state in a little-endian binary form that round-trips
//! every f64 bit, plus the byte lengths of the CSV logs, with a checksum.
//!
//! Layout: `b"VPMCKPT3"`, then u64 words: scene hash, dimension, step, t (f64 bits),
//! particle count n, has-J flag; then n particle indices, n·d positions, n·d momenta,
//! [n·d² deformation gradients]; log count and lengths; wall seconds so far; the
//! predictor's history (step, t, stage count, per stage τ, count, length and the `count`
//! corrections); has-images flag and [n·d periodic image counts (i64 bits)]; checksum
//! (FNV-1a of everything before). `VPMCKPT2` files (no image counts) and `VPMCKPT1` files
//! (no predictor history either) are still read.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use vpm::predictor::{GuessHistory, StageHistory};

use super::error::{CliError, CliResult};
use super::index::InputIndex;
use super::output::{atomic_write_stream, step_tag, write_err};

const MAGIC: &[u8; 8] = b"VPMCKPT3";
const MAGIC_V2: &[u8; 8] = b"VPMCKPT2";
const MAGIC_V1: &[u8; 8] = b"VPMCKPT1";

/// What a checkpoint holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub scene_hash: u64,
    pub dim: usize,
    pub step: u64,
    pub t: f64,
    pub idx: InputIndex,
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    pub j: Option<Vec<f64>>,
    pub logs: Vec<u64>,
    pub wall_s: f64,
    /// The integrator's predictor history (for a bit-identical resume).
    pub guess: GuessHistory,
    /// Periodic image counts of the positions (n·d), when they are kept in the box.
    pub images: Option<Vec<i64>>,
}

/// FNV-1a 64-bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// A checkpoint's contents borrowed from the running state: what [`save`] streams to disk
/// (no copy of the particle arrays).
#[derive(Clone, Copy, Debug)]
pub struct CheckpointRef<'a> {
    pub scene_hash: u64,
    pub dim: usize,
    pub step: u64,
    pub t: f64,
    pub idx: &'a InputIndex,
    pub q: &'a [f64],
    pub p: &'a [f64],
    pub j: Option<&'a [f64]>,
    pub logs: &'a [u64],
    pub wall_s: f64,
    pub guess: &'a GuessHistory,
    pub images: Option<&'a [i64]>,
}

#[cfg(test)]
impl Checkpoint {
    /// Borrowed view, for [`encode`].
    pub fn view(&self) -> CheckpointRef<'_> {
        CheckpointRef {
            scene_hash: self.scene_hash,
            dim: self.dim,
            step: self.step,
            t: self.t,
            idx: &self.idx,
            q: &self.q,
            p: &self.p,
            j: self.j.as_deref(),
            logs: &self.logs,
            wall_s: self.wall_s,
            guess: &self.guess,
            images: self.images.as_deref(),
        }
    }
}

/// A writer that hashes (FNV-1a) what passes through it.
struct Hashing<W> {
    inner: W,
    hash: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(bytes)?;
        for &b in &bytes[..n] {
            self.hash ^= b as u64;
            self.hash = self.hash.wrapping_mul(0x100000001b3);
        }
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Encode into `buf` (cleared).
#[cfg(test)]
pub fn encode(c: &Checkpoint, buf: &mut Vec<u8>) {
    buf.clear();
    encode_to(&c.view(), buf).expect("writing to memory");
}

/// Stream the encoding of `c` into `out`, checksum last.
pub fn encode_to(c: &CheckpointRef<'_>, out: impl Write) -> io::Result<()> {
    let mut h = Hashing { inner: out, hash: 0xcbf29ce484222325 };
    h.write_all(MAGIC)?;
    let mut w = |x: u64| h.write_all(&x.to_le_bytes());
    w(c.scene_hash)?;
    w(c.dim as u64)?;
    w(c.step)?;
    w(c.t.to_bits())?;
    w(c.idx.len() as u64)?;
    w(u64::from(c.j.is_some()))?;
    for i in c.idx.iter() {
        w(i as u64)?;
    }
    for x in c.q.iter().chain(c.p).chain(c.j.into_iter().flatten()) {
        w(x.to_bits())?;
    }
    w(c.logs.len() as u64)?;
    for &l in c.logs {
        w(l)?;
    }
    w(c.wall_s.to_bits())?;
    let g = c.guess;
    w(g.step)?;
    w(g.t.to_bits())?;
    w(g.stages.len() as u64)?;
    for st in &g.stages {
        w(st.tau.to_bits())?;
        w(st.count as u64)?;
        w(st.newest.len() as u64)?;
        for x in [&st.newest, &st.older].into_iter().take(st.count).flatten() {
            w(x.to_bits())?;
        }
    }
    w(u64::from(c.images.is_some()))?;
    for &i in c.images.into_iter().flatten() {
        w(i as u64)?;
    }
    let sum = h.hash;
    h.inner.write_all(&sum.to_le_bytes())?;
    h.inner.flush()
}

/// Decode, checking the magic, sizes and checksum.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, String> {
    let magic = bytes.get(..8).unwrap_or_default();
    if bytes.len() < 8 + 8 * 8 || (magic != MAGIC && magic != MAGIC_V2 && magic != MAGIC_V1) {
        return Err("not a vpm checkpoint".into());
    }
    let v1 = magic == MAGIC_V1;
    let v3 = magic == MAGIC;
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return Err("checksum mismatch".into());
    }
    let words: Vec<u64> =
        body[8..].chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect();
    if (body.len() - 8) % 8 != 0 {
        return Err("truncated".into());
    }
    let total_words = words.len();
    let mut it = words.into_iter();
    let mut next = || it.next().ok_or_else(|| "truncated".to_string());
    let scene_hash = next()?;
    let dim = next()? as usize;
    let step = next()?;
    let t = f64::from_bits(next()?);
    let n = next()? as usize;
    let has_j = next()? != 0;
    if !(1..=3).contains(&dim) || n > 1 << 40 {
        return Err("corrupt header".into());
    }
    // The particle arrays must fit in the file before anything is allocated for them.
    let per_particle = 1 + 2 * dim + if has_j { dim * dim } else { 0 };
    if n.checked_mul(per_particle).map_or(true, |w| w > total_words.saturating_sub(6)) {
        return Err(format!("corrupt header: {n} particles do not fit in a file of {} bytes", bytes.len()));
    }
    let mut idx = Vec::with_capacity(n);
    for _ in 0..n {
        idx.push(next()? as usize);
    }
    let mut read = |len: usize| -> Result<Vec<f64>, String> {
        let mut v = Vec::with_capacity(len);
        for _ in 0..len {
            v.push(f64::from_bits(next()?));
        }
        Ok(v)
    };
    let q = read(n * dim)?;
    let p = read(n * dim)?;
    let j = if has_j { Some(read(n * dim * dim)?) } else { None };
    let nlogs = next()? as usize;
    if nlogs > 64 {
        return Err("corrupt log table".into());
    }
    let mut logs = Vec::with_capacity(nlogs);
    for _ in 0..nlogs {
        logs.push(next()?);
    }
    let wall_s = f64::from_bits(next()?);
    let mut guess = GuessHistory::default();
    if !v1 {
        guess.step = next()?;
        guess.t = f64::from_bits(next()?);
        let stages = next()? as usize;
        if stages > 64 {
            return Err("corrupt predictor history".into());
        }
        for _ in 0..stages {
            let tau = f64::from_bits(next()?);
            let count = next()? as usize;
            let len = next()? as usize;
            if count > 2 || len > n * dim * 2 {
                return Err("corrupt predictor history".into());
            }
            let mut corrections = [Vec::new(), Vec::new()];
            for c in corrections.iter_mut().take(count) {
                c.reserve(len);
                for _ in 0..len {
                    c.push(f64::from_bits(next()?));
                }
            }
            let [newest, older] = corrections;
            guess.stages.push(StageHistory { tau, count, newest, older });
        }
    }
    let images = if v3 && next()? != 0 {
        let mut v = Vec::with_capacity(n * dim);
        for _ in 0..n * dim {
            v.push(next()? as i64);
        }
        Some(v)
    } else {
        None
    };
    let idx = InputIndex::from_vec(idx);
    Ok(Checkpoint { scene_hash, dim, step, t, idx, q, p, j, logs, wall_s, guess, images })
}

/// Path of the checkpoint at `step`.
pub fn path_of(dir: &Path, step: u64) -> PathBuf {
    dir.join("checkpoints").join(format!("ckpt_{}.bin", step_tag(step)))
}

/// Write atomically and durably (the file's data and the folder entry are synced to disk
/// before an older checkpoint is removed, so a power loss leaves a readable one), and keep
/// only the two newest checkpoints.
pub fn save(dir: &Path, c: &CheckpointRef<'_>) -> CliResult<()> {
    let path = path_of(dir, c.step);
    atomic_write_stream(&path, true, |f| encode_to(c, io::BufWriter::new(f)))
        .map_err(|e| write_err(&path, e))?;
    let folder = dir.join("checkpoints");
    if let Ok(f) = std::fs::File::open(&folder) {
        f.sync_all().map_err(|e| write_err(&folder, e))?;
    }
    let mut all = list(dir);
    all.sort_unstable();
    if all.len() > 2 {
        for (s, p) in &all[..all.len() - 2] {
            // Only checkpoints this run folder's manifest lists (vpm's), never a user's
            // file that happens to be named like one.
            if *s != c.step && crate::manifest::is_listed(p) {
                let _ = std::fs::remove_file(p);
            }
        }
    }
    Ok(())
}

/// Checkpoints in `dir`, as (step, path).
pub fn list(dir: &Path) -> Vec<(u64, PathBuf)> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir.join("checkpoints")) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(s) = name.strip_prefix("ckpt_").and_then(|r| r.strip_suffix(".bin")) {
                if let Ok(step) = s.parse::<u64>() {
                    out.push((step, e.path()));
                }
            }
        }
    }
    out
}

/// The largest checkpoint of `n` particles in `D = dim` dimensions under a scheme of
/// `stages` stages: the header, the particle arrays (index, Q, P, J, images), the logs' lengths
/// and each stage's two guesses of at most 2 n D values, with 1 MiB to spare.
pub fn max_bytes(n: usize, dim: usize, stages: usize) -> u64 {
    let (n, d, s) = (n as u64, dim as u64, stages as u64);
    8 * (256 + n * (1 + 3 * d + d * d) + s * (3 + 4 * n * d)) + (1 << 20)
}

/// The newest readable checkpoint, each at most `max` bytes ([`max_bytes`]; a larger file,
/// a FIFO or a device is unreadable, never read); when a newer one is unreadable (damaged),
/// the fallback to an older one is reported on stderr.
pub fn load_newest(dir: &Path, max: u64) -> CliResult<Checkpoint> {
    let mut all = list(dir);
    all.sort_unstable();
    let mut why = Vec::new();
    for (step, p) in all.iter().rev() {
        let read = crate::input::read_bounded(p, "checkpoint", max).map_err(|e| e.msg);
        let named = |c: Checkpoint| {
            if c.step == *step {
                Ok(c)
            } else {
                Err(format!("its header says step {} but its name step {step}", c.step))
            }
        };
        match read.and_then(|b| decode(&b)).and_then(named) {
            Ok(c) => {
                if !why.is_empty() {
                    eprintln!(
                        "warning: {}; resuming from the older checkpoint {} (step {})",
                        why.join("; "),
                        p.display(),
                        c.step
                    );
                }
                return Ok(c);
            }
            Err(e) => why.push(format!("{}: unreadable ({e})", p.display())),
        }
    }
    if why.is_empty() {
        Err(CliError::input(format!(
            "{}: no checkpoint to resume from (checkpoints/ is empty)",
            dir.display()
        )))
    } else {
        Err(CliError::input(format!("{}: no readable checkpoint ({})", dir.display(), why.join("; "))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint whose particle count claims more than the file holds (with a valid
    /// checksum) is refused before anything is allocated (it used to abort the process).
    #[test]
    fn particle_count_is_checked_against_the_file_length() {
        let c = Checkpoint {
            scene_hash: 1,
            dim: 2,
            step: 1,
            t: 0.1,
            idx: InputIndex::from_vec(vec![0, 1]),
            q: vec![0.0; 4],
            p: vec![0.0; 4],
            j: None,
            logs: vec![0],
            wall_s: 0.0,
            guess: GuessHistory::default(),
            images: None,
        };
        let mut buf = Vec::new();
        encode(&c, &mut buf);
        assert!(decode(&buf).is_ok());
        // Word 5 after the magic is the particle count: claim 2^36 and re-sign the body.
        let at = 8 + 4 * 8;
        buf[at..at + 8].copy_from_slice(&(1u64 << 36).to_le_bytes());
        let body = buf.len() - 8;
        let sum = fnv1a(&buf[..body]);
        buf[body..].copy_from_slice(&sum.to_le_bytes());
        let err = decode(&buf).unwrap_err();
        assert!(err.contains("do not fit"), "{err}");
    }

    #[test]
    fn roundtrip_bits() {
        let c = Checkpoint {
            scene_hash: 42,
            dim: 2,
            step: 7,
            t: 0.1 + 0.2,
            idx: InputIndex::from_vec(vec![0, 5]),
            q: vec![0.1, f64::MIN_POSITIVE, -0.0, 1e-310],
            p: vec![1.0 / 3.0, 2.0, 3.0, 4.0],
            j: Some(vec![1.0; 8]),
            logs: vec![10, 20],
            wall_s: 1.5,
            guess: GuessHistory {
                step: 7,
                t: 0.1 + 0.2,
                stages: vec![
                    StageHistory {
                        tau: 0.05,
                        count: 2,
                        newest: vec![1e-3, -2e-3],
                        older: vec![5e-300, 0.25],
                    },
                    StageHistory { tau: 0.025, count: 1, newest: vec![7.0; 4], older: Vec::new() },
                ],
            },
            images: Some(vec![0, -3, i64::MAX, 12]),
        };
        let mut buf = Vec::new();
        encode(&c, &mut buf);
        let d = decode(&buf).unwrap();
        assert_eq!(
            d.q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            c.q.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(d, c);
        buf[20] ^= 1;
        assert!(decode(&buf).is_err());
    }

    #[test]
    fn version_1_files_resume_with_a_fresh_predictor() {
        let c = Checkpoint {
            scene_hash: 1,
            dim: 1,
            step: 3,
            t: 0.3,
            idx: InputIndex::from_vec(vec![0]),
            q: vec![0.5],
            p: vec![1.0],
            j: None,
            logs: vec![4],
            wall_s: 0.5,
            guess: GuessHistory::default(),
            images: None,
        };
        let mut buf = Vec::new();
        encode(&c, &mut buf);
        // A version-1 file: no predictor words (step, t, stage count) and the old magic.
        let mut v1 = buf[..buf.len() - 8 - 3 * 8].to_vec();
        v1[..8].copy_from_slice(MAGIC_V1);
        let sum = fnv1a(&v1);
        v1.extend_from_slice(&sum.to_le_bytes());
        assert_eq!(decode(&v1).unwrap(), c);
    }
}
