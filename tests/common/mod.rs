//! Reference problems shared by the framework tests: the H¹ Lagrangian built from the
//! framework's P1/Q1 stencils, random particles, and helpers.
#![allow(dead_code, clippy::needless_range_loop)]

use vpm::prelude::*;

/// $H = M + α² K$ (P1/Q1) on a periodic grid.
pub fn h1<const D: usize>(grid: &Grid<D>, alpha: f64) -> CirculantLagrangian<D> {
    let mut terms = vpm::linalg::fe::mass(grid, 1.0);
    terms.extend(vpm::linalg::fe::stiffness(grid, alpha * alpha));
    CirculantLagrangian::new(grid.clone(), terms).unwrap()
}

/// Deterministic pseudo-random numbers in [0, 1) (SplitMix64).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` random particles in the box with momenta in [-amp, amp].
pub fn random_state<const D: usize>(grid: &Grid<D>, n: usize, amp: f64, seed: u64) -> ParticleState<D> {
    let mut rng = Rng(seed);
    let len = grid.length();
    let mut q = Vec::with_capacity(n * D);
    let mut p = Vec::with_capacity(n * D);
    for _ in 0..n {
        for a in 0..D {
            q.push(rng.next() * len[a]);
        }
        for _ in 0..D {
            p.push(amp * (2.0 * rng.next() - 1.0));
        }
    }
    ParticleState::new(q, p)
}

/// A smooth state: particles on a lattice, momenta a smooth function of position.
pub fn smooth_state<const D: usize>(grid: &Grid<D>, per_axis: usize, amp: f64) -> ParticleState<D> {
    let len = grid.length();
    let total = per_axis.pow(D as u32);
    let mut q = Vec::with_capacity(total * D);
    let mut p = Vec::with_capacity(total * D);
    for idx in 0..total {
        let mut rest = idx;
        let mut x = [0.0; D];
        for a in 0..D {
            x[a] = ((rest % per_axis) as f64 + 0.37) / per_axis as f64 * len[a];
            rest /= per_axis;
        }
        for a in 0..D {
            q.push(x[a]);
        }
        for c in 0..D {
            let mut s = 1.0;
            for a in 0..D {
                let th = 2.0 * std::f64::consts::PI * x[a] / len[a];
                s *= if a == c { th.sin() } else { th.cos() + 0.5 };
            }
            p.push(amp * s / total as f64);
        }
    }
    ParticleState::new(q, p)
}

pub type Integ<const D: usize, K> = Integrator<D, CirculantLagrangian<D>, BSplineDistribution<D, K>>;

pub fn integrator<const D: usize, K: Basis1d>(
    grid: &Grid<D>,
    alpha: f64,
    scheme: &str,
    solver: SolverParams,
) -> Integ<D, K> {
    Integrator::new(
        h1(grid, alpha),
        BSplineDistribution::<D, K>::new(grid.clone()),
        Scheme::by_name(scheme).unwrap(),
        solver,
    )
    .expect("valid integrator")
}

/// Tight solver parameters for structure tests.
pub fn tight(kind: SolverKind) -> SolverParams {
    SolverParams { kind, tol: 1e-15, max_iter: 400, ..SolverParams::default() }
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

pub const SCHEMES: [&str; 5] =
    ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"];

/// Least-squares slope of log(err) against log(dt): a measured order.
pub fn slope(dts: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = dts.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    sxy / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>()
}
