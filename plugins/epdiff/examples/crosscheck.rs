//! Cross-check of the Rust symplectic Euler A trajectory against the plain NumPy VPM peer
//! (`benches/peers/numpy_vpm.py`) on a small 1D and a small 2D case: same initial (Q, P)
//! written as NPY (npyz), 100 steps of Δt = 1e-3 with fixed point at tol 1e-12 on both
//! sides, and the maximum differences of the final Q and P reported.
//!
//! `cargo run --release -p epdiff --example crosscheck` (needs python3 with numpy)

#[path = "common/mod.rs"]
mod common;

use std::path::Path;
use std::process::Command;

use common::{integrator, solver};
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use npyz::WriterBuilder;
use vpm::{Grid, ParticleState, SolverKind};

fn write_npy(path: &Path, data: &[f64], d: usize) {
    let mut buf = Vec::new();
    {
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .shape(&[(data.len() / d) as u64, d as u64])
            .writer(&mut buf)
            .begin_nd()
            .expect("npy header");
        for &x in data {
            w.push(&x).expect("npy data");
        }
        w.finish().expect("npy finish");
    }
    std::fs::write(path, buf).expect("write npy");
}

fn read_npy(path: &Path) -> Vec<f64> {
    let bytes = std::fs::read(path).expect("read npy");
    npyz::NpyFile::new(&bytes[..]).expect("npy").into_vec::<f64>().expect("npy f64")
}

fn case<const D: usize>(
    cells: usize,
    alpha: f64,
    prof: MomentumProfile<D>,
    dir: &Path,
) -> Option<(f64, f64, f64)> {
    let grid = Grid::new([cells; D], [1.0; D]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    let (dt, steps) = (1e-3, 100);
    write_npy(&dir.join("q.npy"), &q, D);
    write_npy(&dir.join("p.npy"), &p, D);
    let mut s = ParticleState::<D>::new(q, p);
    let mut integ =
        integrator([cells; D], [1.0; D], alpha, "symplectic-euler-a", solver(SolverKind::FixedPoint));
    for _ in 0..steps {
        integ.step(&mut s, dt).expect("rust step");
    }
    let cells_arg: Vec<String> = (0..D).map(|_| cells.to_string()).collect();
    let len_arg: Vec<String> = (0..D).map(|_| "1.0".to_string()).collect();
    let out = Command::new("python3")
        .arg("benches/peers/numpy_vpm.py")
        .args(["--q", dir.join("q.npy").to_str()?, "--p", dir.join("p.npy").to_str()?])
        .arg("--cells")
        .args(&cells_arg)
        .arg("--length")
        .args(&len_arg)
        .args(["--alpha", &alpha.to_string(), "--dt", &dt.to_string(), "--steps", &steps.to_string()])
        .args(["--out-q", dir.join("qf.npy").to_str()?, "--out-p", dir.join("pf.npy").to_str()?])
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!("numpy_vpm.py failed: {}", String::from_utf8_lossy(&out.stderr));
        return None;
    }
    let (qf, pf) = (read_npy(&dir.join("qf.npy")), read_npy(&dir.join("pf.npy")));
    let dq = s.q().iter().zip(&qf).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let dp = s.p().iter().zip(&pf).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let pmax = s.p().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Some((dq, dp, pmax))
}

fn main() {
    let dir = std::env::temp_dir().join(format!("vpm_crosscheck_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let r1 =
        case::<1>(64, 0.1, MomentumProfile::Gaussian { center: [0.4], width: 0.1, amplitude: [1.0] }, &dir);
    let r2 = case::<2>(
        32,
        0.2,
        MomentumProfile::Gaussian { center: [0.5, 0.5], width: 0.12, amplitude: [1.0, 0.5] },
        &dir,
    );
    let mut ok = true;
    for (name, r) in [("1D: 64 cells, 128 particles, α = 0.1", r1), ("2D: 32², 4096 particles, α = 0.2", r2)]
    {
        match r {
            Some((dq, dp, pmax)) => {
                println!(
                    "{name}, 100 steps of Δt = 1e-3, Euler A + fixed point: max|ΔQ| = {dq:.3e}, max|ΔP| = {dp:.3e} (max|P| = {pmax:.3e})"
                );
                ok &= dq <= 1e-9 && dp <= 1e-9;
            }
            None => {
                println!("{name}: python peer not available");
                ok = false;
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{}", if ok { "crosscheck: PASS (≤ 1e-9)" } else { "crosscheck: FAIL or skipped" });
}
