//! The implicit stages of the schemes, each written as a [`FixedPointProblem`]
//! (see [`crate::scheme`] for the equations), plus the exact $J$ updates.
//!
//! A stage runs in three parts: an initial guess, the nonlinear solve by any
//! [`crate::solver`], and `finish`, which forms $(Q', P', J')$ from the *last* map evaluation
//! so that $P' \cdot J' = P \cdot J$ holds to round-off whatever the solver tolerance.

mod left;
mod midpoint;
mod right;

pub(crate) use left::LeftStage;
pub(crate) use midpoint::MidpointStage;
pub(crate) use right::RightStage;

use crate::grid::GridField;
use crate::linalg::small::{inverse, mat, store_mat, Mat};
use crate::solver::MapError;

/// Grid and particle buffers shared by the stages, allocated once.
#[derive(Debug)]
pub(crate) struct StageBuffers<const D: usize> {
    pub b: GridField<D>,
    pub u: GridField<D>,
    pub b_next: GridField<D>,
    pub b_next_valid: bool,
    pub db: GridField<D>,
    pub db2: GridField<D>,
    pub du: GridField<D>,
    /// Particle velocities $[u]^P$.
    pub v: Vec<f64>,
    /// Per particle: $A$ then the local inverse, `2 D²` each.
    pub extra: Vec<f64>,
    pub dv: Vec<f64>,
    pub da: Vec<f64>,
    pub da2: Vec<f64>,
    /// $\bar P$ of the last midpoint map.
    pub pbar: Vec<f64>,
    pub weights: Vec<f64>,
}

impl<const D: usize> StageBuffers<D> {
    pub fn new(nodes: usize) -> Self {
        Self {
            b: GridField::zeros(nodes),
            u: GridField::zeros(nodes),
            b_next: GridField::zeros(nodes),
            b_next_valid: false,
            db: GridField::zeros(nodes),
            db2: GridField::zeros(nodes),
            du: GridField::zeros(nodes),
            v: Vec::new(),
            extra: Vec::new(),
            dv: Vec::new(),
            da: Vec::new(),
            da2: Vec::new(),
            pbar: Vec::new(),
            weights: Vec::new(),
        }
    }

    /// Size the particle buffers for `n` particles (no-op when already sized).
    pub fn resize(&mut self, n: usize) {
        self.v.resize(n * D, 0.0);
        self.extra.resize(n * 2 * D * D, 0.0);
        self.dv.resize(n * D, 0.0);
        self.da.resize(n * D * D, 0.0);
        self.da2.resize(n * D * D, 0.0);
        self.pbar.resize(n * D, 0.0);
        self.b_next_valid = false;
    }

    /// Velocity gradient of particle `beta` from the last map.
    pub fn a(&self, beta: usize) -> Mat<D> {
        mat::<D>(&self.extra[beta * 2 * D * D..])
    }

    /// Local inverse of particle `beta` from the last map.
    pub fn local_inverse(&self, beta: usize) -> Mat<D> {
        mat::<D>(&self.extra[beta * 2 * D * D + D * D..])
    }

    /// Store $A$ and its local inverse $(I + s A)^{-1}$ per particle from `a` (`n D²`).
    pub fn store_a_and_inverse(&mut self, a: &[f64], s: f64) -> Result<(), MapError> {
        let dd = D * D;
        for (beta, (ab, eb)) in a.chunks_exact(dd).zip(self.extra.chunks_exact_mut(2 * dd)).enumerate() {
            let am = mat::<D>(ab);
            let inv = inverse(&(Mat::<D>::identity() + am * s))
                .ok_or(MapError::SingularLocal { particle: beta })?;
            eb[..dd].copy_from_slice(ab);
            store_mat(&inv, &mut eb[dd..]);
        }
        Ok(())
    }
}

/// Check a vector for NaN or Inf.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), MapError> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(MapError::NonFinite)
    }
}

/// `J ← M J` per particle.
pub(crate) fn left_multiply_j<const D: usize>(j: &mut [f64], m: impl Fn(usize) -> Mat<D>) {
    for (beta, jb) in j.chunks_exact_mut(D * D).enumerate() {
        let jm = m(beta) * mat::<D>(jb);
        store_mat(&jm, jb);
    }
}
