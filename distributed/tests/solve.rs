//! The distributed circulant solve of H = M + α²K against the serial FFT solve.

use vpm::grid::Grid;
use vpm::linalg::circulant::CirculantOperator;
use vpm::linalg::fe;
use vpm_distributed::{Communicator, DistributedCirculant, Halo, SolveError, ThreadComm};

use crate::common::{rel_diff, slab, Rng};

/// Max relative difference of the distributed solve from the serial one, per rank count
/// `1..=max_ranks`, and whether each was bit for bit equal.
fn compare<const D: usize>(grid: Grid<D>, max_ranks: usize) -> Vec<(f64, bool)> {
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, 0.2f64.powi(2)));
    let n = grid.nodes();
    let b = Rng::new(11 + D as u64).vec(n, -1.0, 1.0);
    let mut op = CirculantOperator::new(grid.clone(), terms.clone()).unwrap();
    let mut u = vec![0.0; n];
    op.solve_scalar(&b, &mut u);
    (1..=max_ranks)
        .map(|ranks| {
            let parts = ThreadComm::run(ranks, |comm| {
                let s = slab(&grid, ranks, comm.rank(), Halo { lo: 0, hi: 0 });
                let bl = s.owned_of(&b);
                let mut ul = vec![0.0; bl.len()];
                let mut solver = DistributedCirculant::new(s, terms.clone()).unwrap();
                solver.solve_scalar(comm, &bl, &mut ul).unwrap();
                ul
            })
            .unwrap();
            let ud = parts.concat();
            let diff = rel_diff(&ud, &u);
            eprintln!(
                "solve {D}D {:?}, {ranks} ranks: max rel diff vs serial {diff:.2e}, bitwise {}",
                grid.cells(),
                ud == u
            );
            (diff, ud == u)
        })
        .collect()
}

#[test]
fn distributed_solve_2d_matches_serial_on_1_to_4_ranks() {
    // 11 and 13 planes: no rank count above 1 divides them; [3, 8]: fewer spectral lines
    // (m0 = 2) than ranks, so some ranks transform none.
    for cells in [[12, 11], [9, 13], [3, 8], [16, 16]] {
        let grid = Grid::new(cells, [1.0, 0.7]).unwrap();
        for (r, (diff, _)) in compare(grid, 4).into_iter().enumerate() {
            assert!(diff <= 1e-13, "{cells:?}, {} ranks: {diff:e}", r + 1);
        }
    }
}

#[test]
fn distributed_solve_3d_matches_serial_on_1_to_4_ranks() {
    for cells in [[6, 5, 7], [8, 6, 9], [4, 4, 4]] {
        let grid = Grid::new(cells, [1.0, 0.8, 1.3]).unwrap();
        for (r, (diff, _)) in compare(grid, 4).into_iter().enumerate() {
            assert!(diff <= 1e-13, "{cells:?}, {} ranks: {diff:e}", r + 1);
        }
    }
}

#[test]
fn distributed_solve_1d_matches_serial_on_1_to_4_ranks() {
    let grid = Grid::new([23], [1.0]).unwrap();
    for (r, (diff, bitwise)) in compare(grid, 4).into_iter().enumerate() {
        assert!(bitwise, "1D gathers and solves serially: {} ranks differ by {diff:e}", r + 1);
    }
}

#[test]
fn wrong_lengths_and_bad_operators_are_typed_errors() {
    let grid = Grid::new([8, 6], [1.0, 1.0]).unwrap();
    let s = slab(&grid, 1, 0, Halo { lo: 0, hi: 0 });
    let mut neg = fe::mass(&grid, 1.0);
    neg.extend(fe::stiffness(&grid, -5.0));
    assert!(matches!(DistributedCirculant::new(s.clone(), neg), Err(SolveError::Operator(_))));
    assert!(matches!(DistributedCirculant::new(s.clone(), Vec::new()), Err(SolveError::Operator(_))));
    let mut solver = DistributedCirculant::new(s, fe::mass(&grid, 1.0)).unwrap();
    let e = solver.solve_scalar(&vpm_distributed::SelfComm, &[0.0; 5], &mut [0.0; 48]).unwrap_err();
    assert_eq!(e, SolveError::BadLength { expected: 48, got: 5 });
}

/// All `D` components in one transpose each way equal the serial `solve` of the field.
fn components_match<const D: usize>(grid: Grid<D>) {
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, 0.05));
    let n = grid.nodes();
    let b = vpm::grid::GridField::<D>::from_vec(n, Rng::new(2).vec(D * n, -1.0, 1.0));
    let mut u = vpm::grid::GridField::<D>::zeros(n);
    CirculantOperator::new(grid.clone(), terms.clone()).unwrap().solve(&b, &mut u);
    for ranks in 1..=4 {
        let parts = ThreadComm::run(ranks, |comm| {
            let s = slab(&grid, ranks, comm.rank(), Halo { lo: 0, hi: 0 });
            let bl: Vec<f64> = (0..D).flat_map(|c| s.owned_of(b.component(c))).collect();
            let mut ul = vec![0.0; bl.len()];
            DistributedCirculant::new(s, terms.clone()).unwrap().solve(comm, &bl, &mut ul, D).unwrap();
            ul
        })
        .unwrap();
        let ud = crate::common::assemble(&parts, D);
        let diff = rel_diff(&ud, u.as_slice());
        eprintln!("solve {D} components {D}D {:?}, {ranks} ranks: max rel diff {diff:.2e}", grid.cells());
        assert!(diff <= 1e-13, "{ranks} ranks: {diff:e}");
    }
}

#[test]
fn all_components_in_one_transpose_match_serial() {
    components_match(Grid::new([7, 9], [1.0, 1.2]).unwrap());
    components_match(Grid::new([5, 6, 7], [1.0, 1.2, 0.9]).unwrap());
    components_match(Grid::new([13], [1.0]).unwrap());
}

/// The density models' smoothing S = (I − ℓ²Δ_h)⁻¹ through the distributed solve, from the
/// serial smoothing's own operator.
#[test]
fn density_smoothing_matches_serial_on_1_to_4_ranks() {
    let grid = Grid::new([10, 9, 7], [1.0, 0.9, 0.7]).unwrap();
    let mut smooth = vpm::linalg::smoothing::Smoothing::new(&grid, 0.15).unwrap();
    let terms = smooth.operator().expect("ℓ > 0 has an operator").terms().to_vec();
    let f = Rng::new(9).vec(grid.nodes(), 0.5, 1.5);
    let mut sf = vec![0.0; f.len()];
    smooth.apply(&f, &mut sf);
    for ranks in 1..=4 {
        let parts = ThreadComm::run(ranks, |comm| {
            let s = slab(&grid, ranks, comm.rank(), Halo { lo: 0, hi: 0 });
            let fl = s.owned_of(&f);
            let mut out = vec![0.0; fl.len()];
            DistributedCirculant::new(s, terms.clone()).unwrap().solve_scalar(comm, &fl, &mut out).unwrap();
            out
        })
        .unwrap();
        let diff = rel_diff(&parts.concat(), &sf);
        eprintln!("smoothing 3D {:?}, {ranks} ranks: max rel diff {diff:.2e}", grid.cells());
        assert!(diff <= 1e-13, "{ranks} ranks: {diff:e}");
    }
}
