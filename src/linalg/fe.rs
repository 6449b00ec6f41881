//! Finite-element matrices of P1 (1D) and tensor-product Q1 (2D, 3D) elements on periodic
//! uniform grids, as separable circulant terms.
//!
//! 1D P1 mass $\int N_k N_l = h\,[4, 1]/6$ and stiffness $\int N_k' N_l' = [2, -1]/h$
//! (centre, neighbour). The Q1 mass is the tensor product $M_1 \otimes M_2$ and the Q1
//! stiffness $\int \nabla N_k \cdot \nabla N_l = \sum_a K_a \otimes \bigotimes_{b \ne a} M_b$.

use super::circulant::SeparableTerm;
use crate::grid::Grid;

/// 1D P1 mass stencil on spacing `h`.
pub fn p1_mass_1d(h: f64) -> Vec<f64> {
    vec![4.0 * h / 6.0, h / 6.0]
}

/// 1D P1 stiffness stencil on spacing `h`.
pub fn p1_stiffness_1d(h: f64) -> Vec<f64> {
    vec![2.0 / h, -1.0 / h]
}

/// The Q1 (P1 in 1D) mass matrix, `coef · M`.
pub fn mass<const D: usize>(grid: &Grid<D>, coef: f64) -> Vec<SeparableTerm<D>> {
    let h = grid.spacing();
    vec![SeparableTerm { coef, stencils: std::array::from_fn(|a| p1_mass_1d(h[a])) }]
}

/// The Q1 (P1 in 1D) stiffness matrix, `coef · K`.
pub fn stiffness<const D: usize>(grid: &Grid<D>, coef: f64) -> Vec<SeparableTerm<D>> {
    let h = grid.spacing();
    (0..D)
        .map(|a| SeparableTerm {
            coef,
            stencils: std::array::from_fn(|b| if a == b { p1_stiffness_1d(h[b]) } else { p1_mass_1d(h[b]) }),
        })
        .collect()
}
