//! Running one child under limits and classifying what it did; checking an exit-0 run's
//! outputs.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Child processes run under this virtual-memory limit (KiB), so that an unbounded
/// allocation shows as a signal instead of swapping the machine.
pub const MEMORY_LIMIT_KIB: u64 = 4 * 1024 * 1024;

/// What one process did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0, 2 or 3, and (for runs) outputs that pass the checks.
    Fine(i32),
    Panic(String),
    Signal,
    Hang,
    OddExit(i32),
    /// An exit-0 run with non-finite or out-of-box outputs.
    BadOutput(String),
}

impl Outcome {
    pub fn is_finding(&self) -> bool {
        !matches!(self, Outcome::Fine(_))
    }
}

/// Run `bin args...` in `cwd` under the memory limit, killed after `limit`; stdout and
/// stderr go to files in `cwd` (a pipe could fill and stall the child). Returns the outcome,
/// stdout and stderr.
pub fn run_limited(bin: &Path, args: &[&str], cwd: &Path, limit: Duration) -> (Outcome, String, String) {
    let args: Vec<OsString> = args.iter().map(OsString::from).collect();
    match start(bin, &args, cwd, &[], "fuzz") {
        Ok(child) => child.finish(limit),
        Err(e) => (Outcome::OddExit(-1), String::new(), e),
    }
}

/// A child started by [`start`], its output files named by its tag.
pub struct Started {
    child: Child,
    out: PathBuf,
    err: PathBuf,
}

/// Start `bin args...` in `cwd` under the memory limit with `env` changes (a `None` value
/// removes the variable); output to `cwd/{tag}.stdout|stderr`. Several may run at once.
pub fn start(
    bin: &Path,
    args: &[OsString],
    cwd: &Path,
    env: &[(OsString, Option<OsString>)],
    tag: &str,
) -> Result<Started, String> {
    let (out, err) = (cwd.join(format!("{tag}.stdout")), cwd.join(format!("{tag}.stderr")));
    let (Ok(out_file), Ok(err_file)) = (std::fs::File::create(&out), std::fs::File::create(&err)) else {
        return Err("cannot create the output files".into());
    };
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB} && exec \"$0\" \"$@\""))
        .arg(bin)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(out_file)
        .stderr(err_file);
    // Two threads unless the case sets its own: the memory guard's address-space estimate
    // grows with the pool, and MEMORY_LIMIT_KIB is sized for two.
    cmd.env("RAYON_NUM_THREADS", "2");
    for (k, v) in env {
        match v {
            Some(v) => cmd.env(k, v),
            None => cmd.env_remove(k),
        };
    }
    let child = cmd.spawn().map_err(|e| format!("spawn: {e}"))?;
    Ok(Started { child, out, err })
}

impl Started {
    /// Wait at most `limit` (then kill it) and classify what it did.
    pub fn finish(mut self, limit: Duration) -> (Outcome, String, String) {
        let begin = Instant::now();
        let status = loop {
            match self.child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if begin.elapsed() > limit => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    break None;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(2)),
                Err(_) => break None,
            }
        };
        let out = std::fs::read_to_string(&self.out).unwrap_or_default();
        let err = std::fs::read_to_string(&self.err).unwrap_or_default();
        let outcome = match status {
            None => Outcome::Hang,
            Some(s) => match s.code() {
                _ if err.contains("panicked") => {
                    Outcome::Panic(err.lines().take(3).collect::<Vec<_>>().join(" | "))
                }
                Some(101) => Outcome::Panic(err.clone()),
                Some(c @ (0 | 2 | 3)) => Outcome::Fine(c),
                Some(c) => Outcome::OddExit(c),
                None => Outcome::Signal,
            },
        };
        (outcome, out, err)
    }
}

/// Read an f64 NPY file written by vpm (little-endian, C order).
pub fn read_f64(path: &Path) -> Option<Vec<f64>> {
    let b = std::fs::read(path).ok()?;
    let hl = u16::from_le_bytes([*b.get(8)?, *b.get(9)?]) as usize;
    let body = b.get(10 + hl..)?;
    Some(body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect())
}

/// The box lengths from `vpm check`'s echo of the resolved scene.
pub fn lengths(checked: &str) -> Option<Vec<f64>> {
    let line = checked.lines().find(|l| l.starts_with("length = ["))?;
    let inner = line.split('[').nth(1)?.split(']').next()?;
    inner.split(',').map(|s| s.trim().parse().ok()).collect()
}

/// An exit-0 run's outputs: final q inside [0, L) per axis, every final array and every
/// diagnostics value finite.
pub fn check_outputs(out: &Path, lengths: &[f64]) -> Result<(), String> {
    let fin = out.join("final");
    let q = read_f64(&fin.join("q.npy")).ok_or("final/q.npy missing or unreadable")?;
    let d = lengths.len();
    for (i, x) in q.iter().enumerate() {
        let l = lengths[i % d];
        if !(x.is_finite() && *x >= 0.0 && *x < l) {
            return Err(format!("final/q.npy[{i}] = {x} outside [0, {l})"));
        }
    }
    for e in std::fs::read_dir(&fin).map_err(|e| e.to_string())?.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "npy")
            && p.file_name().is_some_and(|n| n != "images.npy" && n != "index.npy")
        {
            let v = read_f64(&p).ok_or(format!("{} unreadable", p.display()))?;
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(format!("{}: non-finite {x}", p.display()));
            }
        }
    }
    let csv = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap_or_default();
    for (r, line) in csv.lines().enumerate().skip(1) {
        if line.split(',').any(|c| c.parse::<f64>().is_ok_and(|x| !x.is_finite())) {
            return Err(format!("diagnostics.csv row {r} holds a non-finite value: {line}"));
        }
    }
    Ok(())
}

/// Cost of a checked scene from `vpm check`'s estimate (particle-steps), if printed.
pub fn particle_steps(checked: &str) -> Option<f64> {
    checked.lines().find(|l| l.starts_with("# particle-steps"))?.split_whitespace().last()?.parse().ok()
}
