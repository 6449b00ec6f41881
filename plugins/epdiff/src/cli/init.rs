//! Initial particles of a scene, in input order: NPY files, or a lattice with momenta from
//! momentum-density profiles, plus point peakons.

use std::path::Path;

use super::error::{CliError, CliResult};
use super::npy;
use super::scene::{Profile, Resolved};

/// All particles of a scene in input order, flat (`n_p * d`).
pub struct Particles {
    pub q: Vec<f64>,
    pub p: Vec<f64>,
}

impl Particles {
    pub fn len(&self, dim: usize) -> usize {
        self.q.len() / dim
    }
}

/// SplitMix64 in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Periodic minimum-image displacement `x - c` on a box of side `l`.
pub fn min_image(d: f64, l: f64) -> f64 {
    d - l * (d / l).round()
}

/// Momentum density of one profile at `x` (adds into `m`).
fn add_profile(pr: &Profile, x: &[f64], len: &[f64], m: &mut [f64]) {
    let dim = x.len();
    let s = match pr.profile.as_str() {
        "constant" => 1.0,
        "tophat" => {
            let (lo, hi) = (pr.lower.as_ref().unwrap(), pr.upper.as_ref().unwrap());
            let inside = (0..dim).all(|a| {
                let xa = x[a].rem_euclid(len[a]);
                (lo[a] < xa && xa < hi[a]) || (lo[a] < xa + len[a] && xa + len[a] < hi[a])
            });
            f64::from(u8::from(inside))
        }
        kind => {
            let c = pr.center.as_ref().unwrap();
            let w = pr.width.unwrap();
            let r2: f64 = (0..dim).map(|a| min_image(x[a] - c[a], len[a]).powi(2)).sum();
            if kind == "sech2" {
                let r = r2.sqrt() / w;
                if r > 350.0 {
                    0.0
                } else {
                    1.0 / r.cosh().powi(2)
                }
            } else {
                (-0.5 * r2 / (w * w)).exp()
            }
        }
    };
    if s != 0.0 {
        for (ma, amp) in m.iter_mut().zip(&pr.amplitude) {
            *ma += amp * s;
        }
    }
}

/// Build the particles of a resolved scene.
pub fn build(res: &Resolved) -> CliResult<Particles> {
    let sc = &res.scene;
    let dim = res.dim;
    let len = &sc.domain.length;
    let (mut q, mut p) = match (&sc.initial.q_file, &sc.initial.p_file) {
        (Some(qf), Some(pf)) => {
            if !sc.initial.momentum.is_empty() {
                return Err(CliError::input(
                    "initial.momentum profiles cannot be combined with initial.q_file/p_file: the files give the momenta",
                ));
            }
            let q = npy::read_particles(Path::new(qf), "initial.q_file", dim)?;
            let p = npy::read_particles(Path::new(pf), "initial.p_file", dim)?;
            if q.len() != p.len() {
                return Err(CliError::input(format!(
                    "initial.q_file = {qf} has {} particles but initial.p_file = {pf} has {}: they must match",
                    q.len() / dim,
                    p.len() / dim
                )));
            }
            (q, p)
        }
        _ if !sc.initial.momentum.is_empty() => lattice(res),
        _ => (Vec::new(), Vec::new()),
    };
    for pk in &sc.initial.peakons {
        q.extend_from_slice(&pk.position);
        match (&pk.momentum, pk.height) {
            (Some(m), _) => p.extend_from_slice(m),
            (None, Some(h)) => p.push(2.0 * sc.model.alpha * h),
            _ => unreachable!("validated"),
        }
    }
    if q.is_empty() {
        return Err(CliError::input("the initial condition has no particles"));
    }
    let _ = len;
    Ok(Particles { q, p })
}

fn lattice(res: &Resolved) -> (Vec<f64>, Vec<f64>) {
    let sc = &res.scene;
    let dim = res.dim;
    let len = &sc.domain.length;
    let per: Vec<usize> = match &sc.particles.per_axis {
        Some(v) => v.iter().map(|&n| n as usize).collect(),
        None => sc.domain.cells.iter().map(|&n| 2 * n as usize).collect(),
    };
    let total: usize = per.iter().product();
    let spacing: Vec<f64> = (0..dim).map(|a| len[a] / per[a] as f64).collect();
    let volume: f64 = spacing.iter().product();
    let jitter = if sc.particles.layout == "jittered" { sc.particles.jitter } else { 0.0 };
    let mut rng = Rng(sc.particles.seed);
    let mut q = Vec::with_capacity(total * dim);
    let mut p = Vec::with_capacity(total * dim);
    let mut x = vec![0.0; dim];
    let mut m = vec![0.0; dim];
    for k in 0..total {
        let mut rest = k;
        for a in 0..dim {
            let i = rest % per[a];
            rest /= per[a];
            let j = if jitter > 0.0 { jitter * (rng.next() - 0.5) } else { 0.0 };
            x[a] = (i as f64 + sc.particles.offset + j) * spacing[a];
        }
        m.iter_mut().for_each(|v| *v = 0.0);
        for pr in &sc.initial.momentum {
            add_profile(pr, &x, len, &mut m);
        }
        q.extend_from_slice(&x);
        p.extend(m.iter().map(|v| v * volume));
    }
    (q, p)
}
