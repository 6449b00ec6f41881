//! Slabs, their refusals, and the halo exchanges around the B-spline spread and
//! interpolation, against the serial vpm distribution.

use vpm::basis::{BSpline2, BSpline3, Basis1d};
use vpm::distribution::{BSplineDistribution, VpmDistribution};
use vpm::grid::{Grid, GridField};
use vpm_distributed::{spread, Halo, Slab, SlabError, ThreadComm};

use crate::common::{assemble, positions, rel_diff, slab, Rng};

#[test]
fn halo_of_the_cubic_is_one_below_two_above() {
    assert_eq!(Halo::for_basis::<BSpline3>(0), Halo { lo: 1, hi: 2 });
    assert_eq!(Halo::for_basis::<BSpline3>(1), Halo { lo: 2, hi: 3 });
    let q = Halo::for_basis::<BSpline2>(0);
    assert_eq!(q.lo + q.hi + 1, BSpline2::WIDTH + 1, "quadratic {q:?}");
}

#[test]
fn thin_slabs_and_too_many_ranks_are_refused_with_the_largest_rank_count() {
    let grid = Grid::new([16, 10], [1.0, 1.0]).unwrap();
    let halo = Halo::for_basis::<BSpline3>(0);
    for ranks in 1..=5 {
        assert!(Slab::new(grid.clone(), ranks, 0, halo).is_ok(), "{ranks} ranks");
    }
    let e = Slab::new(grid.clone(), 6, 0, halo).unwrap_err();
    assert_eq!(e, SlabError::TooThin { ranks: 6, planes: 10, thinnest: 1, halo: 2, max_ranks: 5 });
    assert!(e.to_string().contains("at most 5 ranks"), "{e}");
    let e = Slab::new(grid, 11, 0, halo).unwrap_err();
    assert!(matches!(e, SlabError::TooManyRanks { ranks: 11, planes: 10, max_ranks: 5 }), "{e:?}");
    assert!(e.to_string().contains("at most 5 ranks"), "{e}");
}

#[test]
fn blocks_tile_the_planes_and_owners_agree() {
    let grid = Grid::new([3, 11], [1.0, 1.0]).unwrap();
    for ranks in 1..=5 {
        let slabs: Vec<Slab<2>> = (0..ranks).map(|r| slab(&grid, ranks, r, Halo { lo: 2, hi: 2 })).collect();
        let mut next = 0;
        for s in &slabs {
            assert_eq!(s.start(), next);
            assert!(s.len() == 11 / ranks || s.len() == 11 / ranks + 1);
            for p in s.start()..s.start() + s.len() {
                assert_eq!(slabs[0].owner_of_plane(p), s.rank(), "{ranks} ranks, plane {p}");
            }
            next += s.len();
        }
        assert_eq!(next, 11);
    }
}

/// Spread on every rank into its local field, sum the halos, and compare the owned nodes
/// with the serial spread; then fill the halos of a field and interpolate. With
/// `margin > 0`, each rank holds the particles of its block shifted down by `margin - 0.4`
/// planes, so some lie up to that far above its block (as in an implicit stage's
/// iterations, before migration), and the halos are `margin` planes wider.
fn spread_and_interpolate_match_serial<const D: usize>(grid: Grid<D>, n: usize, margin: usize) {
    let mut rng = Rng::new(7 + D as u64);
    let q = positions(&mut rng, &grid, n);
    let c = rng.vec(n * D, -1.0, 1.0);
    let u_all = rng.vec(D * grid.nodes(), -1.0, 1.0);
    let mut serial = BSplineDistribution::<D, BSpline3>::new(grid.clone());
    serial.locate(&q);
    let mut b = GridField::<D>::zeros(grid.nodes());
    serial.spread(&c, &mut b);
    let mut v_serial = vec![0.0; n * D];
    serial.gather(&GridField::<D>::from_vec(grid.nodes(), u_all.clone()), Some(&mut v_serial), None);
    let halo = Halo::for_basis::<BSpline3>(margin);
    let shift = if margin > 0 { (margin as f64 - 0.4) * grid.spacing()[D - 1] } else { 0.0 };
    let max_ranks = if margin > 0 { 3 } else { 4 };
    for ranks in 1..=max_ranks {
        let out = ThreadComm::run(ranks, |comm| {
            let s = Slab::for_comm(grid.clone(), comm, halo).unwrap();
            let holds =
                |b: usize| vpm_distributed::migrate::owner(&s, q[b * D + D - 1] - shift) == Some(s.rank());
            let mine: Vec<usize> = (0..n).filter(|&b| holds(b)).collect();
            let qm: Vec<f64> = mine.iter().flat_map(|&b| q[b * D..b * D + D].to_vec()).collect();
            let cm: Vec<f64> = mine.iter().flat_map(|&b| c[b * D..b * D + D].to_vec()).collect();
            let mut local = vec![0.0; D * s.local_nodes()];
            spread::spread::<D, BSpline3>(&s, &qm, &cm, D, &mut local).unwrap();
            s.sum_halos(comm, &mut local, D).unwrap();
            let owned = s.owned_from_local(&local, D).unwrap();
            // Interpolation: owned nodes of u, halos from the neighbours.
            let own: Vec<f64> = u_all.chunks_exact(grid.nodes()).flat_map(|uc| s.owned_of(uc)).collect();
            let mut lu = s.local_from_owned(&own, D).unwrap();
            s.fill_halos(comm, &mut lu, D).unwrap();
            let mut v = vec![0.0; qm.len()];
            spread::interpolate::<D, BSpline3>(&s, &lu, D, &qm, &mut v).unwrap();
            (owned, mine, v)
        })
        .unwrap();
        let parts: Vec<Vec<f64>> = out.iter().map(|o| o.0.clone()).collect();
        let diff = rel_diff(&assemble(&parts, D), b.as_slice());
        let cells = grid.cells();
        eprintln!("spread {D}D {cells:?} margin {margin}, {ranks} ranks: max rel diff vs serial {diff:.2e}");
        assert!(diff <= 1e-13, "{ranks} ranks: spread differs by {diff:e}");
        let mut v_dist = vec![f64::NAN; n * D];
        for (_, mine, v) in &out {
            for (i, &b) in mine.iter().enumerate() {
                v_dist[b * D..b * D + D].copy_from_slice(&v[i * D..i * D + D]);
            }
        }
        let diff = rel_diff(&v_dist, &v_serial);
        eprintln!(
            "interpolate {D}D {cells:?} margin {margin}, {ranks} ranks: max rel diff vs serial {diff:.2e}"
        );
        assert!(diff <= 1e-13, "{ranks} ranks: interpolation differs by {diff:e}");
    }
}

#[test]
fn spread_and_interpolation_2d_match_serial_on_1_to_4_ranks() {
    for margin in [0, 1] {
        spread_and_interpolate_match_serial(Grid::new([12, 11], [1.0, 0.9]).unwrap(), 600, margin);
    }
}

#[test]
fn spread_and_interpolation_3d_match_serial_on_1_to_4_ranks() {
    for margin in [0, 1] {
        spread_and_interpolate_match_serial(Grid::new([6, 7, 9], [1.0, 1.1, 0.8]).unwrap(), 500, margin);
    }
}

#[test]
fn a_particle_beyond_the_halo_is_an_error() {
    let grid = Grid::new([8, 12], [1.0, 1.0]).unwrap();
    let s = slab(&grid, 3, 0, Halo::for_basis::<BSpline3>(0));
    let mut local = vec![0.0; 2 * s.local_nodes()];
    // Rank 0 owns planes 0..4; a particle at plane 7 is far outside.
    let e = spread::spread::<2, BSpline3>(&s, &[0.5, 7.5 / 12.0], &[1.0, 1.0], 2, &mut local).unwrap_err();
    assert_eq!(e.particle, 0);
    assert!(e.to_string().contains("outside the rank's slab"), "{e}");
}
