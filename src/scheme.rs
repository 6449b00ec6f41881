//! Time discretizations as values: which discrete φ map each stage uses, and compositions
//! of stages.
//!
//! The discrete constrained action (paper §3.3), with an advected density $\rho = \[m\]^G/V$,
//! is
//! $$A_d = \Delta t \sum_n \Big\[ L\big(u^n, \rho(\bar Q^n)\big) + P^n \cdot \big(\phi(Q^n, Q^{n-1}) - [u^n\]^P(\bar Q^n)\big)\Big],
//! \qquad \phi(Q^n, Q^{n-1}) = \frac{Q^n - Q^{n-1}}{\Delta t}.$$
//! The point $\bar Q$ where the VPM constraint and the density are sampled picks the scheme
//! (general φ maps and their equations: [`crate::phi`]). With the force
//! $F_\beta = m_\beta\nabla\[\partial_\rho L/V\]^P(Q_\beta)$ (zero for $L(u)$) and
//! $u = u(\bar Q, \cdot)$ from the inverse Legendre map at $\rho(\bar Q)$:
//!
//! | [`ConstraintSample`] | $\bar Q$ | equations (step $\tau$) |
//! |---|---|---|
//! | `Left` (eqs 12–14) | $Q$ | $P' = (P + \tau F)(I + \tau A)^{-1}$ with $A, F$ at $(Q, u(Q, P'))$; $Q' = Q + \tau \[u\]^P(Q)$ |
//! | `Right` | $Q'$ | $Q' = Q + \tau \[u\]^P(Q')$, $u = u(Q', P)$; $P' = P + \tau\,(F - P A)(Q')$ |
//! | `Midpoint` | $\tfrac12(Q + Q')$ | $Q' = Q + \tau \[u\]^P(\bar Q)$, $P' = P + \tau (F - \Pi A)(\bar Q)$, $\Pi = P + \tfrac12\tau(F - \Pi A)$ |
//!
//! `Left` is symplectic Euler A (implicit in P), `Right` its adjoint symplectic Euler B
//! (implicit in Q), `Midpoint` the implicit midpoint rule; `Custom` is any other
//! [`DiscretePhi`]. Every scheme is a sequence of stages `(sample, fraction of Δt)`:
//! Störmer–Verlet is `Left(½)` then `Right(½)`, and any symmetric scheme composes into higher
//! order ([`Scheme::compose`]). Without density the built-in samples run hand-derived fast
//! stages; with density, and for custom maps, the generic stage derived from the action
//! (`src/stage/generic.rs`); the two agree to round-off (`tests/generic_stage.rs`).
//!
//! Each stage also updates the deformation gradient $J$ by the linearised flow map:
//! `Left` $J' = (I + \tau A) J$, `Right` $J' = (I - \tau A)^{-1} J$, `Midpoint`
//! $J' = (I - \tfrac12\tau A)^{-1}(I + \tfrac12\tau A) J$; without a force this keeps
//! $P \cdot J$ invariant to round-off.

use std::fmt;
use std::sync::Arc;

#[cfg(doc)]
use crate::phi::ThetaPhi;
use crate::phi::{self, DiscretePhi};

/// Where the VPM constraint of one stage is sampled: the stage's discrete φ map.
///
/// `Left`, `Right` and `Midpoint` are the [`ThetaPhi`] values θ = 0, 1, ½ (see
/// [`crate::phi`]), with hand-derived fast stages for Lagrangians without density; every
/// other φ, and every stage of a Lagrangian with density, runs the generic discrete-action
/// stage.
#[derive(Clone, Debug)]
pub enum ConstraintSample {
    /// At the start point: symplectic Euler A (implicit in P, explicit in Q).
    Left,
    /// At the end point: symplectic Euler B (implicit in Q, explicit in P).
    Right,
    /// At the midpoint: implicit midpoint (implicit in both).
    Midpoint,
    /// Any other discrete φ map.
    Custom(Arc<dyn DiscretePhi>),
}

impl ConstraintSample {
    /// The φ map of this sample.
    pub fn phi(&self) -> &dyn DiscretePhi {
        match self {
            ConstraintSample::Left => &phi::LEFT,
            ConstraintSample::Right => &phi::RIGHT,
            ConstraintSample::Midpoint => &phi::MIDPOINT,
            ConstraintSample::Custom(p) => p.as_ref(),
        }
    }
}

impl PartialEq for ConstraintSample {
    /// Built-in samples by kind; custom maps by identity (the same `Arc`).
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (ConstraintSample::Custom(a), ConstraintSample::Custom(b)) => Arc::ptr_eq(a, b),
            (a, b) => std::mem::discriminant(a) == std::mem::discriminant(b),
        }
    }
}

/// One stage: a constraint sample over `fraction · Δt`.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Which discrete constraint.
    pub sample: ConstraintSample,
    /// Fraction of the step (may be negative in compositions).
    pub fraction: f64,
}

/// A one-step method built from stages.
#[derive(Clone, Debug, PartialEq)]
pub struct Scheme {
    name: String,
    order: u32,
    symmetric: bool,
    stages: Vec<Stage>,
}

/// Why a scheme could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SchemeError {
    /// No scheme of that name.
    Unknown { name: String },
    /// Compositions need a symmetric base scheme.
    NotSymmetric { base: String },
    /// Composition coefficients must sum to one.
    BadCoefficients { sum: f64 },
}

impl fmt::Display for SchemeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SchemeError::Unknown { name } => {
                write!(f, "unknown scheme {name:?}; allowed: {}", Scheme::NAMES.join(", "))
            }
            SchemeError::NotSymmetric { base } => {
                write!(f, "cannot compose {base}: compositions need a symmetric base scheme")
            }
            SchemeError::BadCoefficients { sum } => {
                write!(f, "composition coefficients sum to {sum}, not 1")
            }
        }
    }
}

impl std::error::Error for SchemeError {}

impl Scheme {
    /// The names accepted by [`Scheme::by_name`].
    pub const NAMES: [&'static str; 6] = [
        "symplectic-euler-a",
        "symplectic-euler-b",
        "stormer-verlet",
        "implicit-midpoint",
        "composition-4",
        "suzuki-4",
    ];

    /// A scheme from explicit parts (for researchers adding their own).
    pub fn new(name: impl Into<String>, order: u32, symmetric: bool, stages: Vec<Stage>) -> Self {
        Self { name: name.into(), order, symmetric, stages }
    }

    /// The paper's scheme, eqs 12–14: one `Left` stage. Order 1.
    pub fn symplectic_euler_a() -> Self {
        Self::new(
            "symplectic-euler-a",
            1,
            false,
            vec![Stage { sample: ConstraintSample::Left, fraction: 1.0 }],
        )
    }

    /// The adjoint of Euler A: one `Right` stage. Order 1.
    pub fn symplectic_euler_b() -> Self {
        Self::new(
            "symplectic-euler-b",
            1,
            false,
            vec![Stage { sample: ConstraintSample::Right, fraction: 1.0 }],
        )
    }

    /// Generalized leapfrog: Euler A over Δt/2 then Euler B over Δt/2. Order 2, symmetric.
    pub fn stormer_verlet() -> Self {
        Self::new(
            "stormer-verlet",
            2,
            true,
            vec![
                Stage { sample: ConstraintSample::Left, fraction: 0.5 },
                Stage { sample: ConstraintSample::Right, fraction: 0.5 },
            ],
        )
    }

    /// Implicit midpoint rule. Order 2, symmetric.
    pub fn implicit_midpoint() -> Self {
        Self::new(
            "implicit-midpoint",
            2,
            true,
            vec![Stage { sample: ConstraintSample::Midpoint, fraction: 1.0 }],
        )
    }

    /// Composition $\Phi_{\gamma_s \Delta t} \circ \dots \circ \Phi_{\gamma_1 \Delta t}$ of a
    /// symmetric `base` with symmetric coefficients summing to one; raises the order by 2
    /// when the coefficients satisfy the order conditions (the caller states `order`).
    pub fn compose(
        name: impl Into<String>,
        base: &Scheme,
        gammas: &[f64],
        order: u32,
    ) -> Result<Self, SchemeError> {
        if !base.symmetric {
            return Err(SchemeError::NotSymmetric { base: base.name.clone() });
        }
        let sum: f64 = gammas.iter().sum();
        if (sum - 1.0).abs() > 1e-12 {
            return Err(SchemeError::BadCoefficients { sum });
        }
        let symmetric = gammas.iter().zip(gammas.iter().rev()).all(|(a, b)| (a - b).abs() < 1e-15);
        let stages = gammas
            .iter()
            .flat_map(|g| {
                base.stages.iter().map(move |s| Stage { sample: s.sample.clone(), fraction: s.fraction * g })
            })
            .collect();
        Ok(Self::new(name, order, symmetric, stages))
    }

    /// Triple jump of a symmetric scheme of order $p$: $\gamma_1 = 1/(2 - 2^{1/(p+1)})$,
    /// $\gamma_2 = 1 - 2\gamma_1$. Order $p + 2$.
    pub fn triple_jump(name: impl Into<String>, base: &Scheme) -> Result<Self, SchemeError> {
        let p = base.order as f64;
        let c = 2f64.powf(1.0 / (p + 1.0));
        let g1 = 1.0 / (2.0 - c);
        let g2 = -c / (2.0 - c);
        Self::compose(name, base, &[g1, g2, g1], base.order + 2)
    }

    /// Suzuki's five-stage fractal of a symmetric scheme of order $p$:
    /// $\gamma_{1,2,4,5} = 1/(4 - 4^{1/(p+1)})$, $\gamma_3 = 1 - 4\gamma_1$. Order $p + 2$, with
    /// a smaller error constant than the triple jump.
    pub fn suzuki(name: impl Into<String>, base: &Scheme) -> Result<Self, SchemeError> {
        let p = base.order as f64;
        let g = 1.0 / (4.0 - 4f64.powf(1.0 / (p + 1.0)));
        Self::compose(name, base, &[g, g, 1.0 - 4.0 * g, g, g], base.order + 2)
    }

    /// Triple jump of Störmer–Verlet ($\gamma_1 = 1/(2 - 2^{1/3})$, $\gamma_2 = -2^{1/3}/(2 - 2^{1/3})$). Order 4.
    pub fn composition_4() -> Self {
        Self::triple_jump("composition-4", &Self::stormer_verlet()).expect("Störmer–Verlet is symmetric")
    }

    /// Look a scheme up by its scene-file name.
    pub fn by_name(name: &str) -> Result<Self, SchemeError> {
        match name {
            "symplectic-euler-a" => Ok(Self::symplectic_euler_a()),
            "symplectic-euler-b" => Ok(Self::symplectic_euler_b()),
            "stormer-verlet" => Ok(Self::stormer_verlet()),
            "implicit-midpoint" => Ok(Self::implicit_midpoint()),
            "composition-4" => Ok(Self::composition_4()),
            "suzuki-4" => Self::suzuki("suzuki-4", &Self::stormer_verlet()),
            _ => Err(SchemeError::Unknown { name: name.to_string() }),
        }
    }

    /// Scheme name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Nominal order of accuracy.
    pub fn order(&self) -> u32 {
        self.order
    }
    /// Whether the scheme is symmetric (time-reversible).
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }
    /// The stages in order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }
    /// One-line description.
    pub fn describe(&self) -> String {
        let implicit = |s: &Stage| match s.sample {
            ConstraintSample::Left => "P",
            ConstraintSample::Right => "Q",
            ConstraintSample::Midpoint | ConstraintSample::Custom(_) => "Q,P",
        };
        let parts: Vec<String> = self
            .stages
            .iter()
            .map(|s| format!("{}({:.4}, implicit in {})", sample_name(&s.sample), s.fraction, implicit(s)))
            .collect();
        format!(
            "order {}, {}; stages: {}",
            self.order,
            if self.symmetric { "symmetric" } else { "not symmetric" },
            parts.join(" → ")
        )
    }
}

/// Name of a sample in descriptions.
fn sample_name(s: &ConstraintSample) -> String {
    match s {
        ConstraintSample::Left => "Left".into(),
        ConstraintSample::Right => "Right".into(),
        ConstraintSample::Midpoint => "Midpoint".into(),
        ConstraintSample::Custom(p) => p.name(),
    }
}
