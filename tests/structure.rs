//! Structure tests of every scheme × solver: P·J conservation, symplecticity,
//! reversibility, bounded energy, solver agreement and typed failures.
mod common;

use common::*;
use vpm::prelude::*;

fn pj_conserved<const D: usize, K: Basis1d>(cells: [usize; D], n: usize, steps: usize, dt: f64) {
    let grid = Grid::new(cells, [1.0; D]).unwrap();
    for scheme in SCHEMES {
        for kind in [SolverKind::FixedPoint, SolverKind::Newton] {
            let mut integ = integrator::<D, K>(
                &grid,
                0.1,
                scheme,
                SolverParams { kind, tol: 1e-10, ..Default::default() },
            );
            let mut state = random_state(&grid, n, 1.0 / n as f64, 7).with_deformation();
            let pj0 = state.p_dot_j().unwrap();
            let scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for _ in 0..steps {
                integ.step(&mut state, dt).unwrap_or_else(|e| panic!("{scheme} {kind:?}: {e}"));
            }
            let drift = max_abs_diff(&state.p_dot_j().unwrap(), &pj0) / scale;
            assert!(drift <= 1e-13, "{scheme} {kind:?} D={D}: P·J drift {drift:e}");
        }
    }
}

#[test]
fn p_dot_j_is_conserved_per_particle_1d() {
    pj_conserved::<1, BSpline3>([32], 64, 1000, 2e-3);
}

#[test]
fn p_dot_j_is_conserved_per_particle_2d() {
    pj_conserved::<2, BSpline3>([12, 12], 100, 1000, 1e-3);
}
