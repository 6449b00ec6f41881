//! The landmark matching problem: template, target, shooting map, objective and gradient.

use std::fmt;

use vpm::adjoint::{AdjointError, Shooting};
use vpm::{FluidLagrangian, LagrangianError, VpmDistribution};

/// Why matching failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MatchError {
    /// Bad arguments; the message names them.
    BadInput { reason: String },
    /// The shooting map or its derivative failed.
    Adjoint(AdjointError),
    /// The optimiser stopped with an error.
    Optimizer { reason: String },
    /// The Gauss–Newton system was singular.
    Singular { iteration: usize },
    /// Exact shooting did not reach its tolerance.
    NotConverged { iterations: usize, residual: f64 },
    /// The CSV log could not be written.
    Io { reason: String },
    /// The caller's iteration hook asked to stop after this iteration (the CSV holds its
    /// rows up to it).
    Interrupted { iteration: u64 },
}

impl fmt::Display for MatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MatchError::BadInput { reason } => write!(f, "{reason}"),
            MatchError::Adjoint(e) => write!(f, "{e}"),
            MatchError::Optimizer { reason } => write!(f, "optimiser failed: {reason}"),
            MatchError::Singular { iteration } => {
                write!(f, "Gauss-Newton iteration {iteration}: the shooting Jacobian is singular")
            }
            MatchError::NotConverged { iterations, residual } => {
                write!(f, "exact shooting stopped after {iterations} iterations at residual {residual:e}")
            }
            MatchError::Io { reason } => write!(f, "matching log: {reason}"),
            MatchError::Interrupted { iteration } => write!(f, "interrupted after iteration {iteration}"),
        }
    }
}

impl std::error::Error for MatchError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MatchError::Adjoint(e) => Some(e),
            _ => None,
        }
    }
}

impl From<AdjointError> for MatchError {
    fn from(e: AdjointError) -> Self {
        MatchError::Adjoint(e)
    }
}

impl From<LagrangianError> for MatchError {
    fn from(e: LagrangianError) -> Self {
        MatchError::Adjoint(AdjointError::Lagrangian(e))
    }
}

/// One evaluation of the objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// $J = E + D$.
    pub objective: f64,
    /// $E(P_0)$.
    pub energy: f64,
    /// $D = \lvert Q(T) - Y\rvert^2 / (2\sigma^2)$.
    pub data: f64,
    /// $\nabla_{P_0} J$.
    pub gradient: Vec<f64>,
    /// $Q(T)$.
    pub q_final: Vec<f64>,
}

/// Landmarks $Q_0$ matched to targets $Y$ (the same number of points) over $[0, T]$.
pub struct Landmarks<const D: usize, L, X> {
    pub(crate) shooting: Shooting<D, L, X>,
    pub(crate) template: Vec<f64>,
    pub(crate) target: Vec<f64>,
    pub(crate) sigma: f64,
    pub(crate) dt: f64,
    pub(crate) steps: usize,
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Landmarks<D, L, X> {
    /// Template and target (`n D` each, flat), data weight $\sigma \ge 0$ ($\sigma = 0$ only
    /// for [`Self::shoot_exact`]), end time $T$ in `steps` steps.
    pub fn new(
        shooting: Shooting<D, L, X>,
        template: Vec<f64>,
        target: Vec<f64>,
        sigma: f64,
        t_end: f64,
        steps: usize,
    ) -> Result<Self, MatchError> {
        let bad = |reason: String| Err(MatchError::BadInput { reason });
        if template.is_empty() || template.len() % D != 0 || template.len() != target.len() {
            return bad(format!(
                "template ({}) and target ({}) must hold the same non-zero number of {D}-D points",
                template.len(),
                target.len()
            ));
        }
        if template.iter().chain(&target).any(|v| !v.is_finite()) {
            return bad("template and target must be finite".into());
        }
        if !(sigma.is_finite() && sigma >= 0.0) {
            return bad(format!("sigma = {sigma}: must be finite and >= 0"));
        }
        if !(t_end.is_finite() && t_end > 0.0) || steps == 0 {
            return bad(format!("t_end = {t_end}, steps = {steps}: need t_end > 0 and steps >= 1"));
        }
        Ok(Self { shooting, template, target, sigma, dt: t_end / steps as f64, steps })
    }

    /// Number of unknowns ($n D$).
    pub fn dim(&self) -> usize {
        self.template.len()
    }

    /// The shooting map.
    pub fn shooting_mut(&mut self) -> &mut Shooting<D, L, X> {
        &mut self.shooting
    }

    /// $Q(T)$ for initial momenta `p0`.
    pub fn shoot(&mut self, p0: &[f64]) -> Result<Vec<f64>, MatchError> {
        self.check(p0)?;
        Ok(self.shooting.shoot(&self.template, p0, self.dt, self.steps)?.0)
    }

    /// $E(P_0) = H(Q_0, P_0)$ and its gradient $\[u\]^P(Q_0)$ (with density: at the
    /// template's density $\[m\]^G(Q_0)/V$, [`Shooting::energy`]).
    pub fn energy(&mut self, p0: &[f64]) -> Result<(f64, Vec<f64>), MatchError> {
        self.check(p0)?;
        Ok(self.shooting.energy(&self.template, p0)?)
    }

    /// $J(P_0)$, its parts and its gradient (one forward and one reverse sweep).
    pub fn evaluate(&mut self, p0: &[f64]) -> Result<Evaluation, MatchError> {
        if self.sigma == 0.0 {
            return Err(MatchError::BadInput {
                reason: "sigma = 0 has no objective: use shoot_exact".into(),
            });
        }
        let (energy, mut gradient) = self.energy(p0)?;
        let (target, w) = (&self.target, 1.0 / (self.sigma * self.sigma));
        let data_term = |q: &[f64], _: &[f64], dq: &mut [f64], _: &mut [f64]| {
            let mut s = 0.0;
            for ((d, a), y) in dq.iter_mut().zip(q).zip(target) {
                *d = w * (a - y);
                s += (a - y) * (a - y);
            }
            0.5 * w * s
        };
        let g = self.shooting.gradient(&self.template, p0, self.dt, self.steps, data_term)?;
        gradient.iter_mut().zip(&g.dp0).for_each(|(a, b)| *a += b);
        Ok(Evaluation { objective: energy + g.value, energy, data: g.value, gradient, q_final: g.q })
    }

    /// $J(P_0)$ alone (one forward sweep and one energy evaluation).
    pub fn objective(&mut self, p0: &[f64]) -> Result<f64, MatchError> {
        let (energy, _) = self.energy(p0)?;
        let q = self.shooting.shoot(&self.template, p0, self.dt, self.steps)?.0;
        let d2: f64 = q.iter().zip(&self.target).map(|(a, y)| (a - y) * (a - y)).sum();
        Ok(energy + 0.5 * d2 / (self.sigma * self.sigma))
    }

    pub(crate) fn check(&self, p0: &[f64]) -> Result<(), MatchError> {
        if p0.len() != self.template.len() || p0.iter().any(|v| !v.is_finite()) {
            return Err(MatchError::BadInput {
                reason: format!("p0 must hold {} finite entries (got {})", self.template.len(), p0.len()),
            });
        }
        Ok(())
    }
}
