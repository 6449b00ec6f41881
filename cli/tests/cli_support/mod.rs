//! Helpers for the tests that run the real `vpm` binary.
#![allow(dead_code)]

#[path = "../fuzz_gen/mod.rs"]
mod fuzz_gen;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

pub const BIN: &str = env!("CARGO_BIN_EXE_vpm");

/// A fresh temporary folder, removed on drop.
pub struct Tmp(pub PathBuf);
impl Tmp {
    pub fn new(tag: &str) -> Self {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("vpm-cli-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
    pub fn path(&self, rel: &str) -> PathBuf {
        self.0.join(rel)
    }
    pub fn write(&self, rel: &str, text: &str) -> PathBuf {
        let p = self.path(rel);
        std::fs::write(&p, text).unwrap();
        p
    }
}
impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Run `vpm` with `args` in `cwd`.
pub fn vpm_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(cwd).output().expect("run vpm")
}

pub fn vpm(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run vpm")
}

/// A JSON file (a run folder's `run.json`).
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `vpm match SCENE --out OUT --quiet` with `--set` overrides.
pub fn vpm_match(scene: &Path, out: &Path, sets: &[&str]) -> Output {
    let mut args = vec!["match", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.extend(["--set", s]);
    }
    vpm(&args)
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `vpm match` (and `check`) of `sp` with `sets` exits 2 naming `needle`.
pub fn refused(t: &Tmp, sp: &Path, sets: &[&str], needle: &str) {
    let o = vpm_match(sp, &t.path("bad"), sets);
    assert_eq!(o.status.code(), Some(2), "{sets:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(needle), "{sets:?}: expected {needle:?} in {}", stderr(&o));
    let mut args = vec!["check", sp.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = vpm(&args);
    assert_eq!(o.status.code(), Some(2), "check {sets:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(needle), "check {sets:?}: expected {needle:?} in {}", stderr(&o));
}

/// Assert success and return stdout.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "vpm failed ({:?}):\nstdout: {}\nstderr: {}",
        o.status.code(),
        stdout(o),
        stderr(o)
    );
    stdout(o)
}

/// A small 1D scene: a sech² profile on 32 cells, 64 particles.
pub const SCENE_1D: &str = r#"
[model]
name = "epdiff-h1"
alpha = 1.0

[domain]
length = [10.0]
cells = [32]

[discretization]
basis = "bspline3"

[particles]
per_axis = [64]

[[initial.momentum]]
profile = "sech2"
center = [3.0]
width = 1.0
amplitude = [1.0]

[time]
scheme = "stormer-verlet"
dt = 0.05
steps = 20

[solver]
kind = "fixed-point"
tol = 1e-12
max_iter = 100

[output]
every = 5
fields = ["q", "p", "u", "j"]
diagnostics = ["energy", "momentum", "pj", "peakons"]
"#;

/// A small 2D scene: a top hat on a 16² grid, 32² particles (most with zero momentum).
pub const SCENE_2D: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.2

[domain]
length = [2.0, 2.0]
cells = [16, 16]

[discretization]
basis = "bspline3"

[particles]
per_axis = [32, 32]

[[initial.momentum]]
profile = "tophat"
lower = [0.5, 0.6]
upper = [1.0, 1.4]
amplitude = [0.5, 0.0]

[time]
scheme = "symplectic-euler-a"
dt = 0.01
steps = 20

[output]
every = 5
fields = ["u"]
diagnostics = ["energy", "momentum", "pj", "circulation"]
plots = ["speed", "pj", "circulation", "loop", "line-elements", "energy"]
plot_times = [0.0, 0.1, 0.2]

[[output.loops]]
center = [0.8, 1.2]
radius = 0.3
points = 24
"#;

/// NPY header of a file: (descr, shape).
pub fn npy_header(path: &Path) -> (String, Vec<usize>) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..6], b"\x93NUMPY", "{}", path.display());
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    let h = std::str::from_utf8(&b[10..10 + hl]).unwrap();
    let descr = h.split("'descr': '").nth(1).unwrap().split('\'').next().unwrap().to_string();
    let shape_txt = h.split("'shape': (").nth(1).unwrap().split(')').next().unwrap();
    let shape =
        shape_txt.split(',').filter(|s| !s.trim().is_empty()).map(|s| s.trim().parse().unwrap()).collect();
    assert_eq!((10 + hl) % 64, 0, "header alignment");
    (descr, shape)
}

/// f64 payload of an NPY file.
pub fn npy_f64(path: &Path) -> Vec<f64> {
    let b = std::fs::read(path).unwrap();
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    b[10 + hl..].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

/// Write an NPY file with an arbitrary descr and shape (for bad-input tests).
pub fn write_npy(path: &Path, descr: &str, shape: &[usize], payload: &[u8]) {
    let shape_txt = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    };
    std::fs::write(path, fuzz_gen::npy_bytes(descr, false, &shape_txt, payload)).unwrap();
}

pub fn write_npy_f64(path: &Path, shape: &[usize], data: &[f64]) {
    let payload: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
    write_npy(path, "<f8", shape, &payload);
}

/// Every regular file under `dir`, relative paths, sorted.
pub fn files_under(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Run `scene` uninterrupted into `tmp/a`, and into `tmp/b` killed with SIGKILL `kills`
/// times at fractions of the full run time (resumed in between), then resumed to the end;
/// assert that every output file but the checkpoints and run.json is byte-identical, and
/// that only whole NPY files are ever left. Returns the two folders.
pub fn kill_resume_and_compare(tmp: &Tmp, scene: &Path, kills: usize) -> (PathBuf, PathBuf) {
    let a = tmp.path("a");
    let b = tmp.path("b");
    let start = std::time::Instant::now();
    ok(&vpm(&["run", scene.to_str().unwrap(), "--out", a.to_str().unwrap(), "--quiet"]));
    let full = start.elapsed();
    let fractions = [0.25, 0.3, 0.2, 0.3, 0.25];
    let mut killed = 0;
    for (i, f) in fractions.iter().take(kills).enumerate() {
        let mut cmd = Command::new(BIN);
        if i == 0 {
            cmd.args(["run", scene.to_str().unwrap(), "--out", b.to_str().unwrap(), "--quiet"]);
        } else {
            cmd.args(["resume", b.to_str().unwrap(), "--quiet"]);
        }
        let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(full.mul_f64(*f).max(Duration::from_millis(30)));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            killed += 1;
        }
        child.wait().unwrap();
        // Whatever moment it died at, only whole files are left.
        for f in files_under(&b) {
            if f.ends_with(".npy") && !f.contains(".tmp") {
                npy_header(&b.join(&f));
            }
        }
    }
    assert!(killed >= 1, "the run finished before it could be killed");
    ok(&vpm(&["resume", b.to_str().unwrap(), "--quiet"]));
    let keep = |f: &String| !f.starts_with("checkpoints") && f != "run.json";
    let fa: Vec<String> = files_under(&a).into_iter().filter(keep).collect();
    let fb: Vec<String> = files_under(&b).into_iter().filter(keep).collect();
    assert_eq!(fa, fb, "same files");
    for f in &fa {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs after kill/resume"
        );
    }
    (a, b)
}
