//! # vpm-matching — diffeomorphic matching by geodesic shooting
//!
//! EPDiff is the geodesic equation of diffeomorphic shape matching; the VPM discretisation
//! shoots a template $Q_0$ with initial momenta $P_0$ to $Q(T)$ (Cotter, *The variational
//! particle-mesh method for matching curves*, 2008). This crate matches landmarks:
//!
//! - inexact matching ([`match_landmarks`]): minimise
//!   $$J(P_0) = E(P_0) + \frac{1}{2\sigma^2}\,\lvert Q(T) - Y\rvert^2,\qquad E(P_0) = H(Q_0, P_0) = \tfrac12\, b\cdot u,$$
//!   with $\nabla_{P_0} E = \[u\]^P(Q_0)$ (Hamilton's equation; with a density model the
//!   particles carry masses, [`vpm::adjoint::Shooting::with_masses`], and $E$ is the
//!   Hamiltonian at the template's density) and the data term's gradient
//!   from the discrete adjoint ([`vpm::adjoint`]), by Levenberg–Marquardt on the
//!   Gauss–Newton model $H = K + A^\top A/\sigma^2$ with the exact Jacobian
//!   $A = \partial Q(T)/\partial P_0$ of the tangent-linear model
//!   ([`Landmarks::gauss_newton`], dense up to 256 unknowns, matrix-free CG above), or by
//!   argmin's L-BFGS with the More–Thuente line search, restarted from steepest descent when
//!   the line search fails ([`match_landmarks`]); one row per iteration is kept (and
//!   optionally written as CSV);
//! - exact matching, $\sigma = 0$ ([`Landmarks::shoot_exact`]): solve $Q(T; P_0) = Y$ by
//!   Gauss–Newton with the Jacobian $\partial Q(T)/\partial P_0$ from the tangent-linear
//!   model (one forward sweep with $nD$ directions, a dense LU solve).
//!
//! - curves ([`Curves`], 2D and 3D) and surfaces ([`Surfaces`], triangle meshes in 3D): a
//!   template matched to a target with any number of points through their currents on the
//!   grid ([`Currents`]: tangents of segments, area normals of faces, each at its centre),
//!   compared in the metric's dual norm (Cotter 2008; Vaillant & Glaunès 2005), by the same
//!   L-BFGS ([`minimize`]).
//!
//! - `vpm match` (cargo feature `program`): the command of the `vpm` program that runs a
//!   scene's `[matching]` section, writes its run folder and draws its figures.
//!
//! Why a crate of its own: argmin (and its math backend) stay out of the `vpm` framework
//! crate, which only gains the model-agnostic adjoint.
#![forbid(unsafe_code)]

mod curves;
mod exact;
mod gauss_newton;
mod history;
mod landmarks;
mod lbfgs;
/// `vpm match`, the command of the `vpm` program (cargo feature `program`).
#[cfg(feature = "program")]
pub mod program;
mod surfaces;

pub use curves::{CurrentShape, Currents, Curves, Polyline};
pub use exact::{ExactInfo, ExactParams};
pub use gauss_newton::GaussNewtonParams;
pub use history::{IterHook, IterRow, MatchResult, Optimizer};
pub use landmarks::{Evaluation, Landmarks, MatchError};
pub use lbfgs::{match_landmarks, minimize, minimize_observed, MatchParams, MatchingProblem};
pub use surfaces::{MeshError, Surfaces, TriangleMesh, DEGENERATE_RATIO, MAX_ICOSPHERE_LEVEL};
