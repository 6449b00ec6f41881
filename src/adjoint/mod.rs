//! Tangent-linear and discrete adjoint models of the schemes: exact derivatives of the
//! discrete shooting map $z_0 = (Q_0, P_0) \mapsto z_N = (Q_N, P_N)$ for a Lagrangian $L(u)$
//! without density (EPDiff-H¹ and every other [`crate::GridLagrangian`]) and for a
//! [`crate::FluidLagrangian`] with density, whose particles carry constant masses $m$ (a
//! parameter of the map, given by [`Shooting::with_masses`]).
//!
//! Every scheme is a sequence of stages, and every stage an implicit map
//! $$F(x; z_{in}) = 0,\qquad z_{out} = H(x; z_{in})$$
//! (the equations per stage kind are in `stage.rs`; the particle–grid core they share, with
//! its transpose, in `core.rs`). Linearised at the stage's solution,
//! $$\delta z_{out} = H_z\delta z_{in} + H_x\delta x,\quad F_x\,\delta x = -F_z\,\delta z_{in},$$
//! and the adjoint of the stage is
//! $$F_x^\top\lambda = -H_x^\top \bar z_{out},\qquad \bar z_{in} = H_z^\top\bar z_{out} + F_z^\top\lambda.$$
//! Both linear systems are solved by GMRES on matrix-free products; the transposed products
//! are derived by hand from the distribution's position derivatives and the symmetric
//! inverse Legendre map, so the adjoint is the exact transpose of the tangent (to the GMRES
//! tolerance), at any problem size.
//!
//! A trajectory of $N$ steps is differentiated by a forward sweep ([`Shooting::tangent`]) or
//! a reverse sweep ([`Shooting::gradient`]). The reverse sweep stores the state every $k$
//! steps in the forward pass and, segment by segment from the end, recomputes the $k$ steps
//! of a segment stage by stage before sweeping back through them: memory
//! $\lceil N/k\rceil + k s$ states ($s$ stages per step), one extra forward pass of work.
//! [`Checkpointing`] picks $k$ ($k \approx \sqrt{N/s}$ by default, or the best $k$ under a
//! state budget).
//!
//! With density every stage is the generic discrete-action stage, linearised in `theta.rs`;
//! its core gains the density $\rho = \[m\]^G/V$ and the force
//! $F = m\nabla\[\partial_\rho L/V\]^P$ with their transposes (`mass.rs`), which need only the
//! Lagrangian's `velocity_derivative` and `density_derivative_derivative` (its Hessian
//! being symmetric).
//!
//! The forward map is the [`crate::Integrator`]'s own stages, run one stage at a time, so the
//! derivative is that of the map the integrator computes (up to its solver tolerance: solve
//! tightly, e.g. `tol = 1e-13` with Newton, when comparing with finite differences).

mod core;
mod mass;
mod stage;
mod theta;
mod trajectory;

use std::fmt;

pub use trajectory::{Gradient, Shooting, Tangent};

use crate::integrator::StepError;
use crate::lagrangian::LagrangianError;

/// How the reverse sweep stores the trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Checkpointing {
    /// Segments of $k = \lceil\sqrt{N/s}\rceil$ steps: $O(\sqrt{N s})$ stored states.
    #[default]
    Sqrt,
    /// At most this many stored states (checkpoints plus one segment's stage states); the
    /// sweep fails with [`AdjointError::BadInput`] when no segment length fits.
    Budget(usize),
    /// One checkpoint per step ($N + s$ states).
    All,
}

/// Parameters of the tangent and adjoint solves.
#[derive(Clone, Debug, PartialEq)]
pub struct AdjointParams {
    /// GMRES relative residual of each stage's linear solve.
    pub rtol: f64,
    /// GMRES restart length.
    pub krylov_dim: usize,
    /// Most GMRES products per stage solve.
    pub max_matvecs: usize,
    /// Trajectory storage of the reverse sweep.
    pub checkpointing: Checkpointing,
}

impl Default for AdjointParams {
    fn default() -> Self {
        Self { rtol: 1e-12, krylov_dim: 60, max_matvecs: 600, checkpointing: Checkpointing::Sqrt }
    }
}

impl AdjointParams {
    /// Check the parameters; the message names the field.
    pub fn validate(&self) -> Result<(), AdjointError> {
        let bad = |reason: String| Err(AdjointError::BadInput { reason });
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return bad(format!("rtol = {}: must be in (0, 1)", self.rtol));
        }
        if self.krylov_dim == 0 || self.max_matvecs == 0 {
            return bad("krylov_dim and max_matvecs must be at least 1".into());
        }
        if self.checkpointing == Checkpointing::Budget(0) {
            return bad("checkpointing budget must be at least 1 state".into());
        }
        Ok(())
    }
}

/// What a sweep did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AdjointInfo {
    /// Stages linearised.
    pub stages: usize,
    /// GMRES operator products, all stages together.
    pub matvecs: usize,
    /// Stages run forward (the first pass and the recomputation).
    pub forward_stages: usize,
    /// Most states $(Q, P)$ held at once by the sweep.
    pub peak_states: usize,
    /// Segment length $k$ of the reverse sweep (0 for a tangent sweep).
    pub segment: usize,
}

/// Why a tangent or adjoint sweep failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum AdjointError {
    /// The model or scheme is outside what the adjoint covers (custom φ maps, the near field).
    Unsupported { reason: String },
    /// Bad arguments (lengths, step size, parameters); the message names them.
    BadInput { reason: String },
    /// A forward step failed.
    Step(StepError),
    /// The inverse Legendre map failed.
    Lagrangian(LagrangianError),
    /// A stage's linear solve did not reach `rtol`.
    LinearSolve { step: usize, stage: usize, matvecs: usize, residual: f64 },
}

impl fmt::Display for AdjointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AdjointError::Unsupported { reason } => write!(f, "adjoint not available: {reason}"),
            AdjointError::BadInput { reason } => write!(f, "{reason}"),
            AdjointError::Step(e) => write!(f, "forward step failed: {e}"),
            AdjointError::Lagrangian(e) => write!(f, "{e}"),
            AdjointError::LinearSolve { step, stage, matvecs, residual } => write!(
                f,
                "step {step} stage {stage}: linearised stage solve reached relative residual \
                 {residual:e} after {matvecs} products"
            ),
        }
    }
}

impl std::error::Error for AdjointError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            AdjointError::Step(e) => Some(e),
            AdjointError::Lagrangian(e) => Some(e),
            _ => None,
        }
    }
}

impl From<LagrangianError> for AdjointError {
    fn from(e: LagrangianError) -> Self {
        AdjointError::Lagrangian(e)
    }
}

impl From<StepError> for AdjointError {
    fn from(e: StepError) -> Self {
        AdjointError::Step(e)
    }
}
