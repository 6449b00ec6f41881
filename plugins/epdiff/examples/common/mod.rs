//! Shared by the `work_precision`, `throughput`, `stress` examples and `tests/stress.rs`:
//! integrator construction for the 1D/2D H¹ model, typed run outcomes, timing and
//! least-squares log-log fits. (Included with `#[path]`; not every user needs every item.)
#![allow(dead_code)]

use std::fmt;
use std::time::Instant;

use epdiff::h1_lagrangian;
use vpm::{
    BSpline3, BSplineDistribution, CirculantLagrangian, Grid, Integrator, ParticleState, Scheme, SolveError,
    SolverKind, SolverParams, StepError,
};

/// The five schemes of the benchmark.
pub const SCHEMES: [&str; 5] =
    ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"];
/// The three solvers.
pub const SOLVERS: [SolverKind; 3] = [SolverKind::FixedPoint, SolverKind::Newton, SolverKind::Auto];

pub type Integ<const D: usize> = Integrator<D, CirculantLagrangian<D>, BSplineDistribution<D, BSpline3>>;

/// A cubic-B-spline H¹ integrator on a periodic box.
pub fn integrator<const D: usize>(
    cells: [usize; D],
    length: [f64; D],
    alpha: f64,
    scheme: &str,
    solver: SolverParams,
) -> Integ<D> {
    let grid = Grid::new(cells, length).expect("grid");
    let lag = h1_lagrangian(&grid, alpha).expect("H1 model");
    let dist = BSplineDistribution::<D, BSpline3>::new(grid);
    Integrator::new(lag, dist, Scheme::by_name(scheme).expect("scheme"), solver).expect("valid integrator")
}

/// Solver parameters of a kind (defaults otherwise: tol 1e-12, 100 iterations).
pub fn solver(kind: SolverKind) -> SolverParams {
    SolverParams::with_kind(kind)
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// All steps taken; the measured invariants.
    Ok { steps: u64, energy_err: f64, pj_err: f64, iters_per_step: f64 },
    /// A step failed with the solver's typed error.
    Failed { step: u64, t: f64, residual: f64, reason: String },
    /// The state became non-finite after an accepted step (a bug: must never happen).
    NonFinite { step: u64 },
}

impl Outcome {
    pub fn is_ok(&self) -> bool {
        matches!(self, Outcome::Ok { .. })
    }
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::Ok { .. } => "ok",
            Outcome::Failed { .. } => "solver-failure",
            Outcome::NonFinite { .. } => "NON-FINITE",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Ok { steps, energy_err, pj_err, iters_per_step } => write!(
                f,
                "ok: {steps} steps, max|ΔH|/H {energy_err:.2e}, max|ΔPJ|/|P| {pj_err:.2e}, {iters_per_step:.2} it/step"
            ),
            Outcome::Failed { step, t, residual, reason } => {
                write!(f, "failed at step {step} (t = {t:.4}), residual {residual:.2e}: {reason}")
            }
            Outcome::NonFinite { step } => write!(f, "NON-FINITE state after step {step}"),
        }
    }
}

/// The residual a step error reports (NaN for map failures, which have none).
pub fn step_residual(e: &StepError) -> f64 {
    match &e.source {
        SolveError::NotConverged { residual, .. } | SolveError::Diverged { residual, .. } => *residual,
        _ => f64::NAN,
    }
}

pub fn failed(e: &StepError) -> Outcome {
    Outcome::Failed { step: e.step, t: e.t, residual: step_residual(e), reason: e.to_string() }
}

pub fn finite<const D: usize>(s: &ParticleState<D>) -> bool {
    let j_ok = match s.j() {
        Some(j) => j.iter().all(|x| x.is_finite()),
        None => true,
    };
    j_ok && s.q().iter().chain(s.p()).all(|x| x.is_finite())
}

/// $\max_\beta |P_\beta J_\beta - P^0_\beta| / \max_\beta |P^0_\beta|$.
pub fn pj_error<const D: usize>(s: &ParticleState<D>, p0: &[f64]) -> f64 {
    let scale = p0.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(f64::MIN_POSITIVE);
    let pj = s.p_dot_j().expect("J tracked");
    pj.iter().zip(p0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

/// Step `state` (which must track J, starting at the identity) `steps` times, measuring
/// energy and P·J every `every` steps. Ends with a typed [`Outcome`]; never panics on a
/// solver failure.
pub fn run<const D: usize>(
    integ: &mut Integ<D>,
    state: &mut ParticleState<D>,
    dt: f64,
    steps: u64,
    every: u64,
) -> Outcome {
    let p0 = state.p().to_vec();
    let e0 = match integ.energy(state) {
        Ok(e) => e,
        Err(e) => return Outcome::Failed { step: 0, t: 0.0, residual: f64::NAN, reason: e.to_string() },
    };
    let (mut emax, mut pjmax, mut iters) = (0.0f64, 0.0f64, 0usize);
    for s in 1..=steps {
        match integ.step(state, dt) {
            Ok(info) => iters += info.iterations,
            Err(e) => {
                if !finite(state) {
                    return Outcome::NonFinite { step: s };
                }
                return failed(&e);
            }
        }
        if s % every == 0 || s == steps {
            if !finite(state) {
                return Outcome::NonFinite { step: s };
            }
            let e = integ.energy(state).unwrap_or(f64::NAN);
            let rel = if e0 != 0.0 { ((e - e0) / e0).abs() } else { (e - e0).abs() };
            if !rel.is_finite() {
                return Outcome::NonFinite { step: s };
            }
            emax = emax.max(rel);
            pjmax = pjmax.max(pj_error(state, &p0));
        }
    }
    Outcome::Ok { steps, energy_err: emax, pj_err: pjmax, iters_per_step: iters as f64 / steps.max(1) as f64 }
}

/// Seconds of one call of `f`, and its result.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t0 = Instant::now();
    let r = f();
    (r, t0.elapsed().as_secs_f64())
}

pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Least-squares slope of log y against log x over the finite positive points.
pub fn loglog_slope(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0 && a.is_finite() && b.is_finite())
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        f64::NAN
    } else {
        sxy / sxx
    }
}

/// Machine description: nproc and the CPU model from /proc/cpuinfo.
pub fn machine() -> String {
    let nproc = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0);
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("nproc {nproc}, {model}, rayon threads {}", rayon::current_num_threads())
}

/// A small splitmix-style generator for reproducible stress inputs.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }
}

/// `n` particles uniformly at random in the box with momenta uniform in [-amp, amp]·volume.
pub fn random_state<const D: usize>(rng: &mut Rng, n: usize, length: [f64; D], amp: f64) -> ParticleState<D> {
    let vol = length.iter().product::<f64>() / n as f64;
    let mut q = Vec::with_capacity(n * D);
    let mut p = Vec::with_capacity(n * D);
    for _ in 0..n {
        for la in length {
            q.push(rng.next_f64() * la);
            p.push(amp * vol * rng.sym());
        }
    }
    ParticleState::new(q, p).with_deformation()
}

/// The `--out DIR` argument (default `benches/results`), created if missing.
pub fn out_dir(args: &[String]) -> std::path::PathBuf {
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from("benches/results"));
    std::fs::create_dir_all(&out).expect("create output folder");
    out
}
