//! A quadratic Lagrangian whose $H$ is a circulant operator (any sum of separable stencils),
//! with the FFT solve as its inverse Legendre map.

use crate::grid::{Grid, GridField};
use crate::lagrangian::QuadraticLagrangian;
use crate::linalg::circulant::{CirculantError, CirculantOperator, SeparableTerm};

/// $L(u) = \tfrac12 u \cdot H u$ with $H$ circulant (periodic uniform grid).
#[derive(Clone, Debug)]
pub struct CirculantLagrangian<const D: usize> {
    op: CirculantOperator<D>,
}

impl<const D: usize> CirculantLagrangian<D> {
    /// $H = \sum$ `terms`; fails unless $H$ is symmetric positive definite.
    pub fn new(grid: Grid<D>, terms: Vec<SeparableTerm<D>>) -> Result<Self, CirculantError> {
        Ok(Self { op: CirculantOperator::new(grid, terms)? })
    }
    /// The operator $H$.
    pub fn operator(&self) -> &CirculantOperator<D> {
        &self.op
    }
}

impl<const D: usize> QuadraticLagrangian<D> for CirculantLagrangian<D> {
    fn grid(&self) -> &Grid<D> {
        self.op.grid()
    }
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>) {
        self.op.apply(u, out);
    }
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        self.op.solve(b, u);
    }
}
