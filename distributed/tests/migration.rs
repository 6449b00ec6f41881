//! Particle migration: steps with migration after every position update, gathered back in
//! input order, equal the serial arrays bit for bit; a particle that crosses more than one
//! slab is a typed error on every rank.

use vpm::basis::BSpline3;
use vpm::grid::Grid;
use vpm_distributed::migrate::{gather, migrate};
use vpm_distributed::{Communicator, Halo, MigrateError, Particles, Slab, ThreadComm};

use crate::common::{positions, Rng};

fn input<const D: usize>(grid: &Grid<D>, n: usize) -> Particles<D> {
    let mut rng = Rng::new(3 + D as u64);
    let q = positions(&mut rng, grid, n);
    let p = rng.vec(n * D, -1.0, 1.0);
    let j = (0..n * D * D).map(|i| if i % (D + 1) == 0 { 1.0 } else { 0.0 } + 0.01 * rng.uniform()).collect();
    let mass = Some(rng.vec(n, 0.5, 1.5));
    Particles { index: (0..n).collect(), q, p, j: Some(j), mass }
}

/// One made-up step of every particle, the same operations whatever rank holds it: a
/// swirling velocity moves Q (at most 0.06 per step), P and J change with the position.
fn step<const D: usize>(parts: &mut Particles<D>, t: f64) {
    let dt = 0.1;
    for b in 0..parts.len() {
        let q: Vec<f64> = parts.q[b * D..b * D + D].to_vec();
        for a in 0..D {
            let other = q[(a + 1) % D];
            parts.q[b * D + a] += dt * 0.6 * (std::f64::consts::TAU * other + t).sin();
            parts.p[b * D + a] *= 1.0 + dt * (q[a] * 3.0).cos();
        }
        if let Some(j) = &mut parts.j {
            for k in 0..D * D {
                j[b * D * D + k] += dt * 0.1 * q[k % D];
            }
        }
    }
}

fn round_trip<const D: usize>(grid: Grid<D>, n: usize, steps: u64) {
    let all = input(&grid, n);
    let mut serial = all.clone();
    for s in 0..steps {
        step(&mut serial, s as f64);
    }
    for ranks in 1..=4 {
        let out = ThreadComm::run(ranks, |comm| {
            let slab = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).unwrap();
            let mut mine = Particles::owned_of(&slab, &all).unwrap();
            let mut moved = 0;
            for s in 0..steps {
                step(&mut mine, s as f64);
                moved += migrate(comm, &slab, &mut mine, s + 1).unwrap();
                // Every particle now lies in this rank's block.
                for b in 0..mine.len() {
                    let owner = vpm_distributed::migrate::owner(&slab, mine.q[b * D + D - 1]);
                    assert_eq!(owner, Some(comm.rank()), "particle {} after step {s}", mine.index[b]);
                }
            }
            (gather(comm, &mine, n).unwrap(), moved)
        })
        .unwrap();
        let moved: usize = out.iter().map(|o| o.1).sum();
        eprintln!(
            "migration {D}D {:?}, {ranks} ranks: {moved} particle moves in {steps} steps",
            grid.cells()
        );
        if ranks > 1 {
            assert!(moved > n / 10, "{ranks} ranks: only {moved} moves, the test moves too little");
        }
        for (r, (got, _)) in out.iter().enumerate() {
            assert_eq!(got, &serial, "{ranks} ranks: rank {r}'s gathered particles differ from serial");
        }
    }
}

#[test]
fn migration_round_trip_2d_is_bitwise_serial_on_1_to_4_ranks() {
    round_trip(Grid::new([8, 10], [1.0, 1.0]).unwrap(), 400, 25);
}

#[test]
fn migration_round_trip_3d_is_bitwise_serial_on_1_to_4_ranks() {
    round_trip(Grid::new([4, 5, 9], [1.0, 1.0, 1.0]).unwrap(), 300, 25);
}

#[test]
fn migration_without_j_or_mass_round_trips() {
    let grid = Grid::new([10], [1.0]).unwrap();
    let mut all = input(&grid, 50);
    all.j = None;
    all.mass = None;
    let mut serial = all.clone();
    step(&mut serial, 0.0);
    let out = ThreadComm::run(3, |comm| {
        let slab = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).unwrap();
        let mut mine = Particles::owned_of(&slab, &all).unwrap();
        step(&mut mine, 0.0);
        migrate(comm, &slab, &mut mine, 1).unwrap();
        gather(comm, &mine, 50).unwrap()
    })
    .unwrap();
    assert!(out.iter().all(|g| g == &serial));
}

/// A particle that jumps half the box (two slabs of three planes) at step 3: every rank returns the
/// same error naming it and the step; a NaN position is named too.
#[test]
fn a_jump_across_two_slabs_is_the_same_typed_error_on_every_rank() {
    let grid = Grid::new([6, 12], [1.0, 1.0]).unwrap();
    let all = input(&grid, 120);
    for (bad, expect_nan) in [(17usize, false), (42, true)] {
        let out = ThreadComm::run(4, |comm| {
            let slab = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).unwrap();
            let mut mine = Particles::owned_of(&slab, &all).unwrap();
            for s in 1..=3u64 {
                if s == 3 {
                    if let Some(b) = mine.index.iter().position(|&i| i == bad) {
                        mine.q[2 * b + 1] = if expect_nan { f64::NAN } else { mine.q[2 * b + 1] + 0.5 };
                    }
                }
                migrate(comm, &slab, &mut mine, s)?;
            }
            Ok(())
        })
        .unwrap();
        for res in out {
            match res {
                Err(MigrateError::MovedTooFar { index, step: 3, from_rank, to_rank }) if !expect_nan => {
                    assert_eq!(index, bad);
                    assert_eq!((from_rank + 2) % 4, to_rank);
                }
                Err(MigrateError::NotFinite { index, step: 3 }) if expect_nan => assert_eq!(index, bad),
                other => panic!("particle {bad}: {other:?}"),
            }
        }
    }
}

#[test]
fn gather_refuses_a_missing_particle() {
    let grid = Grid::new([4, 8], [1.0, 1.0]).unwrap();
    let all = input(&grid, 10);
    let e = ThreadComm::run(2, |comm| {
        let slab = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).unwrap();
        let mine = Particles::owned_of(&slab, &all).unwrap();
        gather(comm, &mine, 11)
    })
    .unwrap();
    assert!(e.iter().all(|r| matches!(r, Err(MigrateError::BadIndex { index: 10, total: 11 }))), "{e:?}");
}
