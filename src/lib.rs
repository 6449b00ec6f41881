//! # vpm — variational particle-mesh integrators
//!
//! The Variational Particle-Mesh method of Cotter & Holm: Lagrangian particles carry momenta
//! $P_\beta$, a fixed periodic grid carries the velocity $u$, partition-of-unity B-splines move
//! information between them, and a constrained discrete action gives symplectic time steps
//! whose momentum maps ($P \cdot J$ per particle, Kelvin circulation) are conserved to
//! round-off.
//!
//! The crate separates *what is solved* from *how it is discretized and solved*:
//!
//! - [`lagrangian`]: a [`GridLagrangian`] $L(u)$ (value, momentum, inverse Legendre map),
//!   with the quadratic case [`QuadraticLagrangian`] $\tfrac12 u\cdot Hu$ bringing its own
//!   solver (e.g. the FFT [`linalg::circulant::CirculantOperator`]);
//! - [`distribution`]: a [`VpmDistribution`] (grid → particle velocity, its adjoint, the
//!   velocity gradient and the derivatives Newton needs), implemented by
//!   [`BSplineDistribution`] over the [`basis`] B-splines of degree 1–4 in `D` dimensions;
//! - [`scheme`]: the discrete constraint sample (left, right, midpoint) per stage as a value,
//!   and compositions — symplectic Euler A/B, Störmer–Verlet, implicit midpoint, triple jump;
//! - [`solver`]: fixed point (Anderson), Newton–Krylov and `auto` for the implicit stages,
//!   started from guesses the [`predictor`] extrapolates from earlier steps;
//! - [`Integrator`]: the loop that steps a [`ParticleState`];
//! - [`adjoint`]: the tangent-linear and discrete adjoint models of every scheme (exact
//!   gradients of functions of the final state, checkpointed reverse sweeps);
//! - [`nearfield`]: the exact short-range kernel on top of the mesh (P3M-style), which keeps
//!   the momentum maps;
//! - [`density`]: a fluid Lagrangian from one density $\ell(u, \nabla u, \rho, \nabla\rho)$ generic
//!   over its scalar, with every derivative by forward-mode automatic differentiation;
//! - [`init`]: particle lattices and momenta from profiles, point particles;
//! - [`diagnostics`]: energy, momenta, $P\cdot J$, Kelvin circulation around material loops.
//!
//! ```
//! use vpm::prelude::*;
//!
//! // H¹ metric on a periodic 1D grid: H = M + α² K with P1 elements.
//! let grid = Grid::new([32], [1.0]).unwrap();
//! let mut terms = vpm::linalg::fe::mass(&grid, 1.0);
//! terms.extend(vpm::linalg::fe::stiffness(&grid, 0.1f64.powi(2)));
//! let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
//! let dist = BSplineDistribution::<1, BSpline3>::new(grid);
//! let mut integ = Integrator::new(lag, dist, Scheme::by_name("stormer-verlet").unwrap(),
//!                                 SolverParams::default()).unwrap();
//! let mut state = ParticleState::<1>::new(vec![0.3, 0.5], vec![0.2, 0.1]).with_deformation();
//! let pj0 = state.p_dot_j().unwrap();
//! for _ in 0..10 { integ.step(&mut state, 1e-2).unwrap(); }
//! let pj = state.p_dot_j().unwrap();
//! assert!((pj[0] - pj0[0]).abs() < 1e-14);
//! ```
#![forbid(unsafe_code)]
// Numeric kernels index several arrays with one loop variable; iterator chains there hide
// the math.
#![allow(clippy::needless_range_loop)]

pub mod action;
pub mod adjoint;
pub mod basis;
pub mod density;
pub mod diagnostics;
pub mod distribution;
pub mod grid;
pub mod init;
pub mod integrator;
pub mod lagrangian;
pub mod linalg;
pub mod nearfield;
pub mod phi;
pub mod predictor;
pub mod quadratic;
pub mod scheme;
pub mod solver;
mod stage;
pub mod state;
pub mod symplectic;

pub use action::{check_discrete_action, ActionCheck};
pub use basis::{BSpline, BSpline1, BSpline2, BSpline3, BSpline4, Basis1d, BasisKind};
pub use distribution::{BSplineDistribution, GridTooSmall, VpmDistribution};
pub use grid::{Grid, GridError, GridField};
pub use integrator::{Integrator, IntegratorError, StageRecord, StepError, StepInfo};
pub use lagrangian::{FluidLagrangian, GridLagrangian, LagrangianError, QuadraticLagrangian};
pub use phi::{DiscretePhi, ThetaPhi};
pub use predictor::{GuessHistory, Predictor};
pub use quadratic::CirculantLagrangian;
pub use scheme::{ConstraintSample, Scheme, SchemeError, Stage};
pub use solver::{SolveError, SolveInfo, SolverKind, SolverParamError, SolverParams};
pub use state::{ParticleState, StateError, StateParts};

/// Everything a typical user needs.
pub mod prelude {
    pub use crate::{
        BSpline, BSpline1, BSpline2, BSpline3, BSpline4, BSplineDistribution, Basis1d, CirculantLagrangian,
        ConstraintSample, DiscretePhi, Grid, GridField, GridLagrangian, Integrator, ParticleState, Predictor,
        QuadraticLagrangian, Scheme, SolverKind, SolverParams, ThetaPhi, VpmDistribution,
    };
}
