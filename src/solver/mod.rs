//! Nonlinear solvers for the implicit stages: fixed point (with optional Anderson
//! acceleration), Newton–Krylov, and `auto` (fixed point, switching to Newton when it stalls
//! or diverges).
//!
//! Every implicit stage of every scheme is written as a fixed-point problem $x = G(x)$ (see
//! [`FixedPointProblem`]); the *locally preconditioned* Newton residual is $F(x) = x - G(x)$,
//! whose Jacobian $I - G'(x)$ is applied matrix-free. Convergence is measured on the weighted
//! fixed-point residual $r(x) = \max_i w_i\,|G(x)_i - x_i|$, the same number for every solver,
//! so their tolerances mean the same thing; plain fixed point may also stop earlier on its
//! contraction bound $\theta/(1-\theta)\,r \le \mathrm{tol}/10$ on the error of the
//! returned $G(x)$ (see `fixed_point`). The starting guess comes from the stage, moved by the
//! [`Predictor`].
//!
//! A tolerance below what the arithmetic can resolve is raised to the round-off floor:
//! $8\varepsilon \max_i w_i |x_i|$ always ([`effective_tol`]), and, when Newton's line search
//! finds no descent, the floor *measured* as the change of $G$ under a relative perturbation
//! of $x$ by $4\varepsilon$ (cancellation in the grid momentum, e.g. a peakon–antipeakon pair
//! with $|P| \sim 10^{12}$, puts it far above $\varepsilon$); plain fixed point measures the same
//! floor when it stalls or runs out of iterations. A solve stopped there succeeds
//! with its true residual in [`SolveInfo::residual`]; anything above it is an error.

mod fixed_point;
mod newton;

use std::fmt;

use crate::lagrangian::LagrangianError;
use crate::predictor::Predictor;
pub use fixed_point::AndersonWorkspace;
pub use newton::NewtonWorkspace;

/// Which nonlinear solver runs the implicit stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// Picard iteration $x \leftarrow G(x)$ (the paper's method), optionally Anderson-mixed.
    #[default]
    FixedPoint,
    /// Matrix-free Newton–Krylov (GMRES) with backtracking line search.
    Newton,
    /// Fixed point first; Newton from the initial guess when fixed point stalls or diverges.
    Auto,
}

impl SolverKind {
    /// Every kind.
    pub const ALL: [SolverKind; 3] = [SolverKind::FixedPoint, SolverKind::Newton, SolverKind::Auto];
    /// Name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::FixedPoint => "fixed-point",
            SolverKind::Newton => "newton",
            SolverKind::Auto => "auto",
        }
    }
    /// Parse a scene-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
    /// One-line description.
    pub fn describe(self) -> &'static str {
        match self {
            SolverKind::FixedPoint => "Picard iteration x <- G(x) (the paper's); Δt limited by contraction",
            SolverKind::Newton => "matrix-free Newton-GMRES on x - G(x), backtracking line search",
            SolverKind::Auto => "fixed point, switching to Newton when it stalls or diverges",
        }
    }
}

/// Parameters shared by the solvers.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverParams {
    /// Which solver.
    pub kind: SolverKind,
    /// Stop when the weighted fixed-point residual is at most `tol`.
    pub tol: f64,
    /// Most nonlinear iterations (fixed-point sweeps or Newton steps).
    pub max_iter: usize,
    /// Anderson depth for fixed point (0 = plain Picard).
    pub anderson_depth: usize,
    /// GMRES restart length.
    pub krylov_dim: usize,
    /// Most GMRES operator applications per Newton step.
    pub max_krylov: usize,
    /// `auto` switches to Newton when the fixed-point residual drops by less than this
    /// factor per iteration...
    pub stall_factor: f64,
    /// ...for this many consecutive iterations. Plain fixed point gives up after this many
    /// iterations without any decrease.
    pub stall_window: usize,
    /// Starting guess of each stage: its own, or extrapolated from the last steps (see
    /// [`crate::predictor`]); it changes the iteration count, not the tolerance met.
    pub predictor: Predictor,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            kind: SolverKind::FixedPoint,
            tol: 1e-12,
            max_iter: 100,
            anderson_depth: 0,
            krylov_dim: 40,
            max_krylov: 200,
            stall_factor: 0.9,
            stall_window: 4,
            predictor: Predictor::default(),
        }
    }
}

impl SolverParams {
    /// Defaults with the given kind.
    pub fn with_kind(kind: SolverKind) -> Self {
        Self { kind, ..Self::default() }
    }
    /// Check the parameters ([`SolverParamError`] names the field and what is allowed).
    pub fn validate(&self) -> Result<(), SolverParamError> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(SolverParamError::Tol(self.tol));
        }
        if self.max_iter == 0 {
            return Err(SolverParamError::MaxIter);
        }
        if self.krylov_dim == 0 || self.max_krylov == 0 {
            return Err(SolverParamError::Krylov {
                krylov_dim: self.krylov_dim,
                max_krylov: self.max_krylov,
            });
        }
        if !(self.stall_factor > 0.0 && self.stall_factor < 1.0) {
            return Err(SolverParamError::StallFactor(self.stall_factor));
        }
        Ok(())
    }
}

/// A [`SolverParams`] field out of range. [`field`](Self::field) names it, so that a
/// program can name its own key (`solver.tol` in a scene, `tol=` in Python).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SolverParamError {
    /// `tol` is not a positive finite number.
    Tol(f64),
    /// `max_iter` is 0.
    MaxIter,
    /// `krylov_dim` or `max_krylov` is 0.
    Krylov { krylov_dim: usize, max_krylov: usize },
    /// `stall_factor` is not in (0, 1).
    StallFactor(f64),
}

impl SolverParamError {
    /// The field of [`SolverParams`] at fault.
    pub fn field(&self) -> &'static str {
        match self {
            SolverParamError::Tol(_) => "tol",
            SolverParamError::MaxIter => "max_iter",
            SolverParamError::Krylov { krylov_dim: 0, .. } => "krylov_dim",
            SolverParamError::Krylov { .. } => "max_krylov",
            SolverParamError::StallFactor(_) => "stall_factor",
        }
    }
    /// What is wrong, after the field name (`"= 0: must be at least 1"`).
    pub fn reason(&self) -> String {
        match self {
            SolverParamError::Tol(v) => format!("= {v}: must be a positive number"),
            SolverParamError::MaxIter => "= 0: must be at least 1".into(),
            SolverParamError::Krylov { .. } => "= 0: must be at least 1".into(),
            SolverParamError::StallFactor(v) => format!("= {v}: must be in (0, 1)"),
        }
    }
}

impl fmt::Display for SolverParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.field(), self.reason())
    }
}

impl std::error::Error for SolverParamError {}

/// What one nonlinear solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveInfo {
    /// Nonlinear iterations (fixed-point sweeps plus Newton steps).
    pub iterations: usize,
    /// Final weighted fixed-point residual.
    pub residual: f64,
    /// Weighted residual at the starting guess (the first evaluation of $G$): how good the
    /// guess was (see [`Predictor`]).
    pub initial_residual: f64,
    /// Evaluations of $G$.
    pub map_evals: usize,
    /// Applications of $G'$ (Jacobian-vector products).
    pub jacobian_evals: usize,
    /// Whether `auto` switched to Newton.
    pub switched_to_newton: bool,
}

impl SolveInfo {
    /// Accumulate another solve's counts (residuals: the larger).
    pub fn absorb(&mut self, other: &SolveInfo) {
        self.iterations += other.iterations;
        self.residual = self.residual.max(other.residual);
        self.initial_residual = self.initial_residual.max(other.initial_residual);
        self.map_evals += other.map_evals;
        self.jacobian_evals += other.jacobian_evals;
        self.switched_to_newton |= other.switched_to_newton;
    }
}

/// Why a fixed-point map could not be evaluated.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MapError {
    /// The local matrix $(I \pm \tau A_\beta)$ of particle `particle` is singular.
    SingularLocal { particle: usize },
    /// The inverse Legendre map failed.
    Lagrangian(LagrangianError),
    /// The map produced NaN or infinity.
    NonFinite,
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::SingularLocal { particle } => {
                write!(f, "local matrix I ± τA of particle {particle} is singular")
            }
            MapError::Lagrangian(e) => write!(f, "{e}"),
            MapError::NonFinite => write!(f, "stage map produced NaN or Inf"),
        }
    }
}

impl From<LagrangianError> for MapError {
    fn from(e: LagrangianError) -> Self {
        MapError::Lagrangian(e)
    }
}

/// Why a nonlinear solve failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SolveError {
    /// `max_iter` iterations without reaching `tol`.
    NotConverged { solver: SolverKind, iterations: usize, residual: f64 },
    /// The residual grew without bound, or Newton's line search found no descent.
    Diverged { solver: SolverKind, iterations: usize, residual: f64 },
    /// The map failed at an iterate.
    Map { solver: SolverKind, iterations: usize, error: MapError },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::NotConverged { solver, iterations, residual } => write!(
                f,
                "{} did not converge in {iterations} iterations (residual {})",
                solver.name(),
                Sig4(*residual)
            ),
            SolveError::Diverged { solver, iterations, residual } => write!(
                f,
                "{} diverged after {iterations} iterations (residual {})",
                solver.name(),
                Sig4(*residual)
            ),
            SolveError::Map { solver, iterations, error } => {
                write!(f, "{} failed at iteration {iterations}: {error}", solver.name())
            }
        }
    }
}

impl std::error::Error for SolveError {}

/// A residual to 4 significant digits in exponent form without padding zeros: `6e-1`,
/// `1.234e-9`, `0e0` (where `{:.3e}` writes `6.000e-1` and `0.000e0`).
struct Sig4(f64);

impl fmt::Display for Sig4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Rounding through the text keeps the shortest digits of the rounded value.
        let rounded: f64 = format!("{:.3e}", self.0).parse().unwrap_or(self.0);
        write!(f, "{rounded:e}")
    }
}

impl SolveError {
    /// Iterations spent before the failure.
    pub fn iterations(&self) -> usize {
        match self {
            SolveError::NotConverged { iterations, .. }
            | SolveError::Diverged { iterations, .. }
            | SolveError::Map { iterations, .. } => *iterations,
        }
    }
}

/// An implicit stage as a fixed-point problem $x = G(x)$ on a flat vector.
///
/// Contract: after a call of [`map`](Self::map), the problem caches what it needs to apply
/// $G'$ at that `x` ([`map_derivative`](Self::map_derivative)) and to finish the stage. The
/// solvers always end on a `map` call whose output is the accepted result.
pub trait FixedPointProblem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Residual weights $w_i$ (one over the unknown's natural scale).
    fn weights(&self) -> &[f64];
    /// `gx = G(x)`. `chained` is true when `x` is exactly the previous call's output, which
    /// lets a problem reuse work fused into that call.
    fn map(&mut self, x: &[f64], gx: &mut [f64], chained: bool) -> Result<(), MapError>;
    /// `out = G'(x) dx` at the `x` of the last `map` call.
    fn map_derivative(&mut self, dx: &[f64], out: &mut [f64]) -> Result<(), MapError>;
}

/// Unknowns per parallel task of the norms below (shorter vectors run in one). A maximum
/// is exact in any order, so the norms do not depend on the thread count.
const NORM_TASK: usize = 1 << 14;

/// Weighted max-norm of `gx - x` (NaN if any difference is).
pub fn residual(weights: &[f64], x: &[f64], gx: &[f64]) -> f64 {
    let part = |(x, (gx, w)): (&[f64], (&[f64], &[f64]))| {
        let mut r: f64 = 0.0;
        for ((a, b), w) in x.iter().zip(gx).zip(w) {
            let d = (b - a).abs() * w;
            if d.is_nan() {
                return f64::NAN;
            }
            r = r.max(d);
        }
        r
    };
    if x.len() <= NORM_TASK {
        return part((x, (gx, weights)));
    }
    use rayon::prelude::*;
    let chunks = x.par_chunks(NORM_TASK).zip(gx.par_chunks(NORM_TASK).zip(weights.par_chunks(NORM_TASK)));
    chunks.map(part).reduce(|| 0.0, |a, b| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) })
}

/// The tolerance actually used at iterate `x`: `tol`, raised to the round-off floor
/// $8\varepsilon \max_i w_i |x_i|$ below which the residual cannot be resolved.
pub fn effective_tol(tol: f64, weights: &[f64], x: &[f64]) -> f64 {
    let part = |(x, w): (&[f64], &[f64])| x.iter().zip(w).fold(0.0f64, |m, (xi, w)| m.max((xi * w).abs()));
    let m = if x.len() <= NORM_TASK {
        part((x, weights))
    } else {
        use rayon::prelude::*;
        x.par_chunks(NORM_TASK).zip(weights.par_chunks(NORM_TASK)).map(part).reduce(|| 0.0, f64::max)
    };
    tol.max(8.0 * f64::EPSILON * m)
}

/// Whether the residual `r` of the iterate `x` (with `gx = G(x)`) is at the round-off floor
/// of the map. The floor is measured as the second difference
/// $G(x(1+\delta)) - 2G(x) + G(x(1-\delta))$, $\delta = 4\varepsilon$: the perturbations
/// only change the rounding of the evaluation, and the derivative term $\pm\delta G'x$ cancels
/// (a first difference would count it as noise, and a stiff map with a large $G'$ would then
/// accept an unconverged iterate). `r` within 16 times that noise cannot be reduced by any
/// solver. A floor above [`FLOOR_CAP`] times the tolerance is never accepted: the map is
/// then too ill-conditioned (or its iterate too far out, e.g. positions at 1e100 in a
/// diverging step) for its rounding to be the limit, and the solve fails instead of
/// accepting an unconverged step. Costs three maps; the problem's cache is left at `x`
/// (its output `gx` recomputed bit for bit).
#[allow(clippy::too_many_arguments)]
pub(crate) fn at_round_off_floor<P: FixedPointProblem>(
    problem: &mut P,
    x: &[f64],
    gx: &mut [f64],
    weights: &[f64],
    r: f64,
    tol: f64,
    trial: &mut Vec<f64>,
    gtrial: &mut Vec<f64>,
) -> Result<bool, MapError> {
    if r.is_nan() || r > FLOOR_CAP * tol {
        return Ok(false);
    }
    let delta = 4.0 * f64::EPSILON;
    trial.clear();
    trial.extend(x.iter().map(|v| v * (1.0 + delta)));
    gtrial.resize(x.len(), 0.0);
    problem.map(trial, gtrial, false)?;
    // gtrial ← G(x(1+δ)) − G(x); then G(x(1−δ)) goes through gx into trial, and gx is
    // recomputed at x bit for bit (no buffer allocated inside the step).
    for (a, b) in gtrial.iter_mut().zip(gx.iter()) {
        *a -= b;
    }
    trial.clear();
    trial.extend(x.iter().map(|v| v * (1.0 - delta)));
    problem.map(trial, gx, false)?;
    trial.copy_from_slice(gx);
    problem.map(x, gx, false)?;
    let mut noise: f64 = 0.0;
    for k in 0..x.len() {
        let d = (gtrial[k] + (trial[k] - gx[k])).abs() * weights[k];
        noise = noise.max(if d.is_nan() { f64::INFINITY } else { d });
    }
    Ok(r <= 16.0 * noise.max(f64::EPSILON))
}

/// The largest residual, as a multiple of the tolerance, accepted as a round-off floor.
/// Well-conditioned stages stall within 20 times the default 1e-12; a shallow-water stage
/// whose node masses have thinned (u = `[P]^G/[m]^G` sensitive) stalls at 1.4e-8
/// (`plugins/swe/tests/structure.rs`); the diverging steps this cap exists for stall at
/// 1e28 and beyond.
pub const FLOOR_CAP: f64 = 1e6;

/// Buffers of every solver, reused across steps.
#[derive(Debug, Default)]
pub struct SolverWorkspace {
    /// Current iterate.
    pub x: Vec<f64>,
    /// Map output.
    pub gx: Vec<f64>,
    /// The initial guess (for `auto`, which restarts Newton from it).
    guess: Vec<f64>,
    /// Scratch of the round-off floor measurement.
    floor: (Vec<f64>, Vec<f64>, Vec<f64>),
    anderson: AndersonWorkspace,
    newton: NewtonWorkspace,
}

impl SolverWorkspace {
    fn resize(&mut self, n: usize) {
        self.x.resize(n, 0.0);
        self.gx.resize(n, 0.0);
    }
}

/// Solve `x = G(x)` from the guess in `ws.x`. On success `ws.gx` holds the accepted
/// $G(x)$ and the problem's cache is at the final `ws.x`.
pub fn solve<P: FixedPointProblem>(
    problem: &mut P,
    params: &SolverParams,
    ws: &mut SolverWorkspace,
) -> Result<SolveInfo, SolveError> {
    ws.resize(problem.dim());
    match params.kind {
        SolverKind::FixedPoint => fixed_point::fixed_point(problem, params, ws, false).map_err(|(e, _)| e),
        SolverKind::Newton => {
            let mut info = SolveInfo::default();
            newton::newton(problem, params, ws, &mut info)?;
            Ok(info)
        }
        SolverKind::Auto => {
            ws.guess.clear();
            ws.guess.extend_from_slice(&ws.x);
            match fixed_point::fixed_point(problem, params, ws, true) {
                Ok(info) => Ok(info),
                Err((SolveError::Map { error: MapError::Lagrangian(e), .. }, _)) => {
                    Err(SolveError::Map { solver: SolverKind::Auto, iterations: 0, error: e.into() })
                }
                Err((_, partial)) => {
                    // Restart Newton from the initial guess: the iterates of a diverging
                    // fixed point are no better a start, and may lead to another root.
                    let SolverWorkspace { x, guess, .. } = ws;
                    x.copy_from_slice(guess);
                    let mut info = partial;
                    info.switched_to_newton = true;
                    newton::newton(problem, params, ws, &mut info)?;
                    Ok(info)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residuals_print_four_digits_without_padding() {
        assert_eq!(Sig4(0.6).to_string(), "6e-1");
        assert_eq!(Sig4(1.23456e-9).to_string(), "1.235e-9");
        assert_eq!(Sig4(0.0).to_string(), "0e0");
        assert_eq!(Sig4(f64::NAN).to_string(), "NaN");
        let e = SolveError::NotConverged { solver: SolverKind::Newton, iterations: 3, residual: 0.25 };
        assert!(e.to_string().ends_with("(residual 2.5e-1)"), "{e}");
    }
}
