//! Results are bitwise the same at 1 and 2 threads, and do not depend on which outputs were
//! asked for (tracers, loops, J for P·J and circulation, extra fields), for every scheme.

mod cli_support;
use cli_support::*;

/// 2D, 64² particles on a 32² grid (enough particles for the parallel passes to split),
/// momentum on a top hat: only some particles carry momentum.
const SCENE: &str = r#"
[model]
name = "epdiff-h1"
alpha = 0.2

[domain]
length = [2.0, 2.0]
cells = [32, 32]

[particles]
per_axis = [64, 64]

[[initial.momentum]]
profile = "tophat"
lower = [0.5, 0.6]
upper = [1.1, 1.4]
amplitude = [0.6, 0.2]

[time]
dt = 0.01
steps = 12

[solver]
tol = 1e-12

[output]
every = 6
fields = ["q"]
diagnostics = ["energy"]
"#;

/// The final (q, p) of each originally indexed particle that carries momentum.
fn finals(dir: &std::path::Path) -> Vec<(i64, Vec<u64>)> {
    let q = npy_f64(&dir.join("final/q.npy"));
    let p = npy_f64(&dir.join("final/p.npy"));
    let idx: Vec<i64> = match std::fs::read(dir.join("final/index.npy")) {
        Ok(b) => {
            let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
            b[10 + hl..].chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
        }
        Err(_) => (0..(q.len() / 2) as i64).collect(),
    };
    idx.iter()
        .enumerate()
        .filter(|&(k, _)| p[2 * k] != 0.0 || p[2 * k + 1] != 0.0)
        .map(|(k, &i)| {
            (i, [q[2 * k], q[2 * k + 1], p[2 * k], p[2 * k + 1]].iter().map(|x| x.to_bits()).collect())
        })
        .collect()
}

fn run(t: &Tmp, scene: &std::path::Path, out: &str, threads: &str, sets: &[&str]) -> std::path::PathBuf {
    let dir = t.path(out);
    let mut args = vec!["run", scene.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = std::process::Command::new(BIN).args(&args).env("RAYON_NUM_THREADS", threads).output().unwrap();
    ok(&o);
    dir
}

#[test]
fn bitwise_across_thread_counts_and_requested_outputs_for_every_scheme() {
    let t = Tmp::new("determinism");
    let scene = t.write("scene.toml", SCENE);
    let extra = [
        "output.tracers=true",
        "output.fields=[\"q\", \"p\", \"u\", \"j\"]",
        "output.diagnostics=[\"energy\", \"momentum\", \"pj\", \"circulation\"]",
        "output.loops=[{center = [0.8, 1.0], radius = 0.3, points = 24}]",
    ];
    for scheme in
        ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"]
    {
        for kind in ["fixed-point", "newton"] {
            let s = format!("time.scheme=\"{scheme}\"");
            let k = format!("solver.kind=\"{kind}\"");
            let base = finals(&run(&t, &scene, &format!("{scheme}-{kind}-1"), "1", &[&s, &k]));
            assert!(base.len() > 50, "{scheme}: {} momentum-carrying particles", base.len());
            let two = finals(&run(&t, &scene, &format!("{scheme}-{kind}-2"), "2", &[&s, &k]));
            assert!(base == two, "{scheme} {kind}: 1 and 2 threads differ");
            let mut sets = vec![s.as_str(), k.as_str()];
            sets.extend(extra);
            let all = finals(&run(&t, &scene, &format!("{scheme}-{kind}-all"), "2", &sets));
            assert!(base == all, "{scheme} {kind}: tracers, loops, J and fields change the trajectory");
        }
    }
}
