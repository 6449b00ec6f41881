//! The distributed Euler-A step of EPDiff-H¹ against the serial `vpm::Integrator` running the
//! same scheme (symplectic Euler A, plain fixed point, the same tolerance and basis), on 1, 2
//! and 3 in-process ranks (3 giving uneven slabs): final Q, P, J gathered to input order,
//! P·J per particle, the energy, and the iteration counts.

use vpm::basis::{BSpline2, BSpline3, Basis1d};
use vpm::grid::Grid;
use vpm::linalg::fe;
use vpm::{
    BSplineDistribution, CirculantLagrangian, Integrator, ParticleState, Predictor, Scheme, SolverParams,
};
use vpm_distributed::migrate::gather;
use vpm_distributed::{EulerA, EulerAError, EulerAParams, MigrateError, Particles, ThreadComm};

use crate::common::{positions, rel_diff, Rng};

const ALPHA: f64 = 0.1;
const TOL: f64 = 1e-12;

/// `ppc` random particles per cell with a drift along the last axis and a swirl (momentum ×
/// volume), every `tracer_every`-th one with zero momentum (0: none); J = I.
fn initial<const D: usize>(grid: &Grid<D>, ppc: usize, tracer_every: usize) -> Particles<D> {
    let n = grid.nodes() * ppc;
    let mut rng = Rng::new(17 + D as u64);
    let q = positions(&mut rng, grid, n);
    let (len, vol) = (grid.length(), grid.cell_volume() / ppc as f64);
    let tau = std::f64::consts::TAU;
    let mut p = vec![0.0; n * D];
    for b in 0..n {
        if tracer_every > 0 && b % tracer_every == 3 {
            continue;
        }
        let x = &q[b * D..b * D + D];
        for a in 0..D {
            let other = x[(a + 1) % D] / len[(a + 1) % D];
            let drift = if a == D - 1 { 0.8 } else { 0.0 };
            p[b * D + a] = vol * (drift + 0.4 * (tau * other).sin() + 0.1 * rng.uniform());
        }
    }
    let j = (0..n * D * D).map(|i| if i % (D * D) % (D + 1) == 0 { 1.0 } else { 0.0 }).collect();
    Particles { index: (0..n).collect(), q, p, j: Some(j), mass: None }
}

/// The serial run: final particles, energies before and after, iterations per step.
fn serial<const D: usize, K: Basis1d>(grid: &Grid<D>, all: &Particles<D>, dt: f64, steps: usize) -> Run<D> {
    let mut terms = fe::mass(grid, 1.0);
    terms.extend(fe::stiffness(grid, ALPHA * ALPHA));
    let lag = CirculantLagrangian::new(grid.clone(), terms).unwrap();
    let dist = BSplineDistribution::<D, K>::new(grid.clone());
    let solver = SolverParams { tol: TOL, predictor: Predictor::None, ..SolverParams::default() };
    let mut integ = Integrator::new(lag, dist, Scheme::symplectic_euler_a(), solver).unwrap();
    let mut st = ParticleState::new(all.q.clone(), all.p.clone()).with_deformation();
    let e0 = integ.energy(&st).unwrap();
    let iterations = (0..steps).map(|_| integ.step(&mut st, dt).unwrap().iterations).collect();
    let e1 = integ.energy(&st).unwrap();
    let out = Particles {
        index: all.index.clone(),
        q: st.q().to_vec(),
        p: st.p().to_vec(),
        j: st.j().map(<[f64]>::to_vec),
        mass: None,
    };
    Run { parts: out, energy: (e0, e1), iterations, moves: 0 }
}

/// One rank's (or the serial) outcome.
struct Run<const D: usize> {
    parts: Particles<D>,
    energy: (f64, f64),
    iterations: Vec<usize>,
    moves: usize,
}

fn distributed<const D: usize, K: Basis1d>(
    grid: &Grid<D>,
    all: &Particles<D>,
    dt: f64,
    steps: usize,
    ranks: usize,
) -> Vec<Run<D>> {
    let params = EulerAParams { tol: TOL, ..EulerAParams::default() };
    ThreadComm::run(ranks, |comm| {
        let mut e = EulerA::<D, K>::new(comm, grid.clone(), ALPHA, params.clone()).unwrap();
        let mut mine = Particles::owned_of(e.slab(), all).unwrap();
        let e0 = e.energy(comm, &mine).unwrap();
        let mut iterations = Vec::new();
        let mut moves = 0;
        for _ in 0..steps {
            let info = e.step(comm, &mut mine, dt).unwrap();
            iterations.push(info.iterations);
            moves += info.migrated;
        }
        let e1 = e.energy(comm, &mine).unwrap();
        Run { parts: gather(comm, &mine, all.len()).unwrap(), energy: (e0, e1), iterations, moves }
    })
    .unwrap()
}

/// Max over particles of |P'·J' − P·J| / max |P·J| (J = I at the start).
fn pj_drift<const D: usize>(start: &Particles<D>, end: &Particles<D>) -> f64 {
    let j = end.j.as_ref().unwrap();
    let mut pj = vec![0.0; end.p.len()];
    for b in 0..end.len() {
        for c in 0..D {
            pj[b * D + c] = (0..D).map(|i| end.p[b * D + i] * j[b * D * D + i * D + c]).sum();
        }
    }
    rel_diff(&pj, &start.p)
}

/// Run the serial scheme and the distributed one on 1, 2 and 3 ranks and check the
/// acceptance's equality figures.
fn compare<const D: usize, K: Basis1d>(grid: Grid<D>, ppc: usize, tracers: usize, dt: f64, steps: usize) {
    compare_from::<D, K>(grid.clone(), initial(&grid, ppc, tracers), dt, steps);
}

/// [`compare`] from the particles `all`.
fn compare_from<const D: usize, K: Basis1d>(grid: Grid<D>, all: Particles<D>, dt: f64, steps: usize) {
    let s = serial::<D, K>(&grid, &all, dt, steps);
    let sj = s.parts.j.as_ref().unwrap();
    eprintln!(
        "euler-a {D}D {:?} {} {} particles, {steps} steps: serial iterations {:?}, P·J drift {:.1e}, energy {:.15e} -> {:.15e}",
        grid.cells(),
        K::NAME,
        all.len(),
        s.iterations,
        pj_drift(&all, &s.parts),
        s.energy.0,
        s.energy.1
    );
    for ranks in 1..=3 {
        let out = distributed::<D, K>(&grid, &all, dt, steps, ranks);
        let r0 = &out[0];
        let (dq, dp) = (rel_diff(&r0.parts.q, &s.parts.q), rel_diff(&r0.parts.p, &s.parts.p));
        let dj = rel_diff(r0.parts.j.as_ref().unwrap(), sj);
        let de = ((r0.energy.0 - s.energy.0) / s.energy.0)
            .abs()
            .max(((r0.energy.1 - s.energy.1) / s.energy.1).abs());
        let bitwise = r0.parts == s.parts;
        let drift = pj_drift(&all, &r0.parts);
        let moves: usize = out.iter().map(|r| r.moves).sum();
        eprintln!(
            "  {ranks} ranks: rel diff Q {dq:.1e} P {dp:.1e} J {dj:.1e}, energy {de:.1e}, bitwise {bitwise}, \
             P·J drift {drift:.1e}, {moves} migrations, iterations equal to serial {}",
            r0.iterations == s.iterations
        );
        assert!(dq <= 1e-12 && dp <= 1e-12 && dj <= 1e-12, "{ranks} ranks: Q {dq:e} P {dp:e} J {dj:e}");
        assert!(de <= 1e-12, "{ranks} ranks: energy differs by {de:e}");
        assert!(drift <= 1e-13, "{ranks} ranks: P·J drifts by {drift:e}");
        if ranks > 1 {
            assert!(moves > all.len() / 20, "{ranks} ranks: only {moves} migrations");
        }
        for (rank, r) in out.iter().enumerate() {
            assert_eq!(r.iterations, r0.iterations, "rank {rank}'s iteration counts differ from rank 0's");
            assert_eq!(r.energy.1.to_bits(), r0.energy.1.to_bits(), "rank {rank}'s energy differs");
            assert_eq!(r.parts, r0.parts, "rank {rank}'s gathered particles differ from rank 0's");
        }
        assert_eq!(r0.iterations, s.iterations, "{ranks} ranks: iteration counts differ from serial");
    }
}

#[test]
fn euler_a_2d_cubic_matches_serial_on_1_to_3_ranks() {
    compare::<2, BSpline3>(Grid::new([24, 20], [1.0, 1.0]).unwrap(), 4, 0, 0.01, 20);
}

#[test]
fn euler_a_2d_quadratic_with_tracers_matches_serial_on_1_to_3_ranks() {
    compare::<2, BSpline2>(Grid::new([16, 14], [1.0, 0.9]).unwrap(), 3, 7, 0.01, 20);
}

#[test]
fn euler_a_3d_cubic_matches_serial_on_1_to_3_ranks() {
    compare::<3, BSpline3>(Grid::new([12, 12, 10], [1.0, 1.0, 1.0]).unwrap(), 2, 0, 0.01, 20);
}

#[test]
fn euler_a_3d_quadratic_matches_serial_on_1_to_3_ranks() {
    compare::<3, BSpline2>(Grid::new([12, 11, 10], [1.0, 1.1, 1.0]).unwrap(), 2, 0, 0.01, 20);
}

#[test]
fn euler_a_1d_cubic_matches_serial_on_1_to_3_ranks() {
    compare::<1, BSpline3>(Grid::new([40], [1.0]).unwrap(), 4, 0, 0.01, 20);
}

#[test]
fn particles_exactly_on_plane_edges_match_serial() {
    // Nodes and half nodes of a 16×14 grid (every particle starts on a plane edge or
    // midway), with the swirling momenta of `initial`: the mapping onto a rank's local grid
    // must keep each in its plane.
    let grid = Grid::new([16, 14], [1.0, 0.7]).unwrap();
    let mut all = initial(&grid, 4, 0);
    let h = grid.spacing();
    for (k, qb) in all.q.chunks_exact_mut(2).enumerate() {
        let (cell, sub) = (k / 4, k % 4);
        qb[0] = ((cell % 16) as f64 + 0.5 * (sub % 2) as f64) * h[0];
        qb[1] = ((cell / 16) as f64 + 0.5 * (sub / 2) as f64) * h[1];
    }
    compare_from::<2, BSpline3>(grid, all, 0.01, 10);
}

/// A lattice of 2 × 2 particles per cell with equal momenta along the last axis: the grid
/// velocity is uniform, 1 per unit time.
fn uniform_flow(grid: &Grid<2>) -> Particles<2> {
    let [n0, n1] = grid.cells();
    let h = grid.spacing();
    let mut q = Vec::new();
    for k in 0..n0 * n1 * 4 {
        let (cell, sub) = (k / 4, k % 4);
        q.push(((cell % n0) as f64 + 0.25 + 0.5 * (sub % 2) as f64) * h[0]);
        q.push(((cell / n0) as f64 + 0.25 + 0.5 * (sub / 2) as f64) * h[1]);
    }
    let n = q.len() / 2;
    let p = (0..2 * n).map(|i| if i % 2 == 1 { grid.cell_volume() / 4.0 } else { 0.0 }).collect();
    Particles { index: (0..n).collect(), q, p, j: None, mass: None }
}

#[test]
fn a_step_that_crosses_two_slabs_is_a_typed_migration_error_on_every_rank() {
    // 4 ranks over 20 planes: slabs of 5; a step of 0.45 moves every particle 9 planes.
    let grid = Grid::new([16, 20], [1.0, 1.0]).unwrap();
    let all = uniform_flow(&grid);
    let out = ThreadComm::run(4, |comm| {
        let mut e = EulerA::<2, BSpline3>::new(comm, grid.clone(), ALPHA, EulerAParams::default()).unwrap();
        let mut mine = Particles::owned_of(e.slab(), &all).unwrap();
        let small = e.step(comm, &mut mine, 0.01).map(|i| i.iterations);
        (small, e.step(comm, &mut mine, 0.45))
    })
    .unwrap();
    for (rank, (small, big)) in out.iter().enumerate() {
        assert!(small.is_ok(), "rank {rank}: the small step failed: {small:?}");
        match big {
            Err(EulerAError::Migrate(MigrateError::MovedTooFar { step: 2, index, from_rank, to_rank })) => {
                assert_eq!(big, &out[0].1, "rank {rank} reports another error than rank 0");
                eprintln!("rank {rank}: {}", big.as_ref().unwrap_err());
                assert!(index < &all.len() && from_rank != to_rank);
            }
            other => panic!("rank {rank}: expected MovedTooFar at step 2, got {other:?}"),
        }
    }
}

#[test]
fn a_solve_that_does_not_converge_names_the_step_and_the_rank_on_every_rank() {
    let grid = Grid::new([16, 14], [1.0, 1.0]).unwrap();
    let all = initial(&grid, 2, 0);
    let params = EulerAParams { max_iter: 2, ..EulerAParams::default() };
    let out = ThreadComm::run(3, |comm| {
        let mut e = EulerA::<2, BSpline3>::new(comm, grid.clone(), ALPHA, params.clone()).unwrap();
        let mut mine = Particles::owned_of(e.slab(), &all).unwrap();
        let before = mine.clone();
        let err = e.step(comm, &mut mine, 0.01).unwrap_err();
        (err, mine == before)
    })
    .unwrap();
    for (rank, (err, unchanged)) in out.iter().enumerate() {
        assert_eq!(err, &out[0].0, "rank {rank} reports another error than rank 0");
        assert!(unchanged, "rank {rank}: a failed step changed the particles");
        match err {
            EulerAError::NotConverged { step: 1, rank: r, particle, iterations: 2, residual } => {
                assert!(*r < 3 && *particle < all.len() && *residual > TOL, "{err}");
            }
            other => panic!("rank {rank}: expected NotConverged at step 1, got {other:?}"),
        }
    }
    eprintln!("{}", out[0].0);
}

#[test]
fn bad_parameters_and_particles_outside_the_slab_are_typed_errors() {
    let grid = Grid::new([16, 14], [1.0, 1.0]).unwrap();
    let all = initial(&grid, 2, 0);
    let out = ThreadComm::run(2, |comm| {
        let bad = EulerA::<2, BSpline3>::new(comm, grid.clone(), -1.0, EulerAParams::default()).err();
        let mut e = EulerA::<2, BSpline3>::new(comm, grid.clone(), ALPHA, EulerAParams::default()).unwrap();
        // Every rank is handed every particle: those of the other rank are not its own.
        let mut every = all.clone();
        (bad, e.step(comm, &mut every, 0.01).err())
    })
    .unwrap();
    for (bad, not_owned) in &out {
        assert!(matches!(bad, Some(EulerAError::BadInput { .. })), "{bad:?}");
        assert!(matches!(not_owned, Some(EulerAError::NotOwned { step: 1, rank: 0, .. })), "{not_owned:?}");
    }
}
