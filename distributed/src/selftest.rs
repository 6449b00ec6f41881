//! The decomposition's checks against the serial vpm passes, over any [`Communicator`]: what
//! `examples/mpi_selftest.rs` runs under `mpirun`, and what the tests run over
//! [`ThreadComm`](crate::ThreadComm). Collective: every rank runs every check and gets the
//! same verdict (each compares gathered, global data). Each check returns one line of
//! measurements, or the reason it failed.
//!
//! - spread + halo sum, and halo fill + interpolation, 2D and 3D, ≤ 1e-13 relative;
//! - the distributed solve of $H = M + \alpha^2 K$, 2D and 3D, ≤ 1e-13 relative;
//! - 25 steps with migration, gathered in input order, bit for bit the serial arrays;
//! - reductions bit-identical on every rank, and the exact sum equal to the one-rank sum;
//! - 10 distributed Euler-A steps of EPDiff-H¹ ([`EulerA`]), 2D and 3D, against the serial
//!   `vpm::Integrator` (same scheme, solver and tolerance), ≤ 1e-12 relative, with the same
//!   iteration counts on every rank and as the serial run.

use vpm::basis::BSpline3;
use vpm::distribution::{BSplineDistribution, VpmDistribution};
use vpm::grid::{Grid, GridField};
use vpm::linalg::circulant::CirculantOperator;
use vpm::linalg::fe;
use vpm::{CirculantLagrangian, Integrator, ParticleState, Predictor, Scheme, SolverParams};

use crate::comm::{Communicator, SelfComm};
use crate::euler_a::{EulerA, EulerAParams};
use crate::fft::DistributedCirculant;
use crate::migrate::{gather, migrate, owner, Particles};
use crate::slab::{block_start, Halo, Slab};
use crate::{reduce, spread};

/// Uniform numbers in [0, 1) from a seed (xorshift64*), the same on every rank.
fn uniform(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Every rank's owned nodes of a `comps`-component local field, assembled in global order.
fn assemble<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    s: &Slab<D>,
    local: &[f64],
    comps: usize,
) -> Result<Vec<f64>, String> {
    let mine = s.owned_from_local(local, comps).map_err(|e| e.to_string())?;
    let parts = comm.all_gather(&mine).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for c in 0..comps {
        for p in &parts {
            let n = p.len() / comps;
            out.extend_from_slice(&p[c * n..(c + 1) * n]);
        }
    }
    Ok(out)
}

/// Spread and interpolation on `grid` with `n` particles against the serial distribution.
pub fn spread_check<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    grid: Grid<D>,
    n: usize,
) -> Result<String, String> {
    let len = grid.length();
    let q: Vec<f64> = uniform(7, n * D).iter().enumerate().map(|(i, x)| x * len[i % D]).collect();
    let c: Vec<f64> = uniform(8, n * D).iter().map(|x| 2.0 * x - 1.0).collect();
    let u: Vec<f64> = uniform(9, D * grid.nodes()).iter().map(|x| 2.0 * x - 1.0).collect();
    let mut serial = BSplineDistribution::<D, BSpline3>::try_new(grid.clone()).map_err(|e| e.to_string())?;
    serial.locate(&q);
    let mut b = GridField::<D>::zeros(grid.nodes());
    serial.spread(&c, &mut b);
    let mut v_serial = vec![0.0; n * D];
    serial.gather(&GridField::<D>::from_vec(grid.nodes(), u.clone()), Some(&mut v_serial), None);
    let s = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).map_err(|e| e.to_string())?;
    let mine: Vec<usize> = (0..n).filter(|&k| owner(&s, q[k * D + D - 1]) == Some(s.rank())).collect();
    let pick = |x: &[f64]| -> Vec<f64> { mine.iter().flat_map(|&k| x[k * D..k * D + D].to_vec()).collect() };
    let (qm, cm) = (pick(&q), pick(&c));
    let mut local = vec![0.0; D * s.local_nodes()];
    spread::spread::<D, BSpline3>(&s, &qm, &cm, D, &mut local).map_err(|e| e.to_string())?;
    s.sum_halos(comm, &mut local, D).map_err(|e| e.to_string())?;
    let d_spread = rel_diff(&assemble(comm, &s, &local, D)?, b.as_slice());
    let own: Vec<f64> = u.chunks_exact(grid.nodes()).flat_map(|uc| s.owned_of(uc)).collect();
    let mut lu = s.local_from_owned(&own, D).map_err(|e| e.to_string())?;
    s.fill_halos(comm, &mut lu, D).map_err(|e| e.to_string())?;
    let mut v = vec![0.0; qm.len()];
    spread::interpolate::<D, BSpline3>(&s, &lu, D, &qm, &mut v).map_err(|e| e.to_string())?;
    let err: f64 = mine
        .iter()
        .enumerate()
        .flat_map(|(i, &k)| (0..D).map(move |a| (i, k, a)))
        .fold(0.0f64, |m, (i, k, a)| m.max((v[i * D + a] - v_serial[k * D + a]).abs()));
    let scale = v_serial.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let d_interp = reduce::max(comm, err / scale).map_err(|e| e.to_string())?;
    let line =
        format!("spread {D}D {:?}: max rel diff {d_spread:.2e}; interpolation {d_interp:.2e}", grid.cells());
    if d_spread <= 1e-13 && d_interp <= 1e-13 {
        Ok(line)
    } else {
        Err(line)
    }
}

/// The distributed solve of $H = M + 0.04 K$ of all `D` components of a field at once
/// against the serial solve.
pub fn solve_check<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    grid: Grid<D>,
) -> Result<String, String> {
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, 0.04));
    let n = grid.nodes();
    let b = GridField::<D>::from_vec(n, uniform(11, D * n).iter().map(|x| 2.0 * x - 1.0).collect());
    let mut op = CirculantOperator::new(grid.clone(), terms.clone()).map_err(|e| e.to_string())?;
    let mut u = GridField::<D>::zeros(n);
    op.solve(&b, &mut u);
    let s = Slab::for_comm(grid.clone(), comm, Halo { lo: 0, hi: 0 }).map_err(|e| e.to_string())?;
    let bl: Vec<f64> = b.as_slice().chunks_exact(n).flat_map(|bc| s.owned_of(bc)).collect();
    let mut ul = vec![0.0; bl.len()];
    let mut solver = DistributedCirculant::new(s.clone(), terms).map_err(|e| e.to_string())?;
    solver.solve(comm, &bl, &mut ul, D).map_err(|e| e.to_string())?;
    let local = s.local_from_owned(&ul, D).map_err(|e| e.to_string())?;
    let ud = assemble(comm, &s, &local, D)?;
    let d = rel_diff(&ud, u.as_slice());
    let bitwise = ud == u.as_slice();
    let line =
        format!("solve of {D} components {D}D {:?}: max rel diff {d:.2e}, bitwise {bitwise}", grid.cells());
    if d <= 1e-13 {
        Ok(line)
    } else {
        Err(line)
    }
}

/// One made-up step: a swirl moves Q (≤ 0.06 per step), P and J change with the position.
fn toy_step<const D: usize>(parts: &mut Particles<D>, t: f64) {
    for b in 0..parts.len() {
        let q: Vec<f64> = parts.q[b * D..b * D + D].to_vec();
        for a in 0..D {
            parts.q[b * D + a] += 0.06 * (std::f64::consts::TAU * q[(a + 1) % D] + t).sin();
            parts.p[b * D + a] *= 1.0 + 0.1 * (3.0 * q[a]).cos();
        }
        if let Some(j) = &mut parts.j {
            for k in 0..D * D {
                j[b * D * D + k] += 0.01 * q[k % D];
            }
        }
    }
}

/// `steps` toy steps with migration after each, gathered back, against the serial steps.
pub fn migration_check<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    grid: Grid<D>,
    n: usize,
    steps: u64,
) -> Result<String, String> {
    let len = grid.length();
    let q = uniform(3, n * D).iter().enumerate().map(|(i, x)| x * len[i % D]).collect();
    let all = Particles::<D> {
        index: (0..n).collect(),
        q,
        p: uniform(4, n * D),
        j: Some(uniform(5, n * D * D)),
        mass: Some(uniform(6, n)),
    };
    let mut serial = all.clone();
    let s = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<BSpline3>(0)).map_err(|e| e.to_string())?;
    let mut mine = Particles::owned_of(&s, &all).map_err(|e| e.to_string())?;
    let mut moved = 0;
    for k in 0..steps {
        toy_step(&mut serial, k as f64);
        toy_step(&mut mine, k as f64);
        moved += migrate(comm, &s, &mut mine, k + 1).map_err(|e| e.to_string())?;
    }
    let moved = reduce::sum(comm, moved as f64).map_err(|e| e.to_string())?;
    let back = gather(comm, &mine, n).map_err(|e| e.to_string())?;
    let line = format!(
        "migration {D}D {:?}: {moved} moves in {steps} steps, bitwise {}",
        grid.cells(),
        back == serial
    );
    if back == serial {
        Ok(line)
    } else {
        Err(line)
    }
}

/// Reductions of rank-dependent data: every rank must hold the same bits.
pub fn reduce_check<C: Communicator + ?Sized>(comm: &C) -> Result<String, String> {
    let x = uniform(20 + comm.rank() as u64, 333);
    let y = uniform(40 + comm.rank() as u64, 333);
    let vals = [
        reduce::dot(comm, &x, &y),
        reduce::norm2(comm, &x),
        reduce::sum_all(comm, &x),
        reduce::max_abs(comm, &y),
        reduce::grid_energy(comm, &x, &y),
    ];
    let vals: Vec<f64> = vals.into_iter().collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    let all = comm.all_gather(&vals).map_err(|e| e.to_string())?;
    let same = all.iter().all(|v| v.iter().zip(&vals).all(|(a, b)| a.to_bits() == b.to_bits()));
    // The exact sum of one data set split over the ranks equals the one-rank value bit for bit.
    let n = 999;
    let data: Vec<f64> =
        uniform(50, n).iter().enumerate().map(|(i, x)| (x - 0.5) * 10f64.powi(i as i32 % 40 - 20)).collect();
    let (lo, hi) = (block_start(n, comm.size(), comm.rank()), block_start(n, comm.size(), comm.rank() + 1));
    let exact = reduce::sum_exact(comm, &data[lo..hi]).map_err(|e| e.to_string())?;
    let serial = reduce::sum_exact(&SelfComm, &data).map_err(|e| e.to_string())?;
    let exact_same = exact.to_bits() == serial.to_bits();
    let line = format!(
        "reductions on {} ranks: bit-identical on every rank {same} (dot {:.15e}); exact sum equals the one-rank sum bit for bit {exact_same}",
        comm.size(),
        vals[0]
    );
    if same && exact_same {
        Ok(line)
    } else {
        Err(line)
    }
}

/// The initial particles of [`euler_a_check`]: `n` uniform positions, momenta (× volume) of a
/// drift along the last axis plus a swirl, so that particles cross slabs; J = I.
fn scheme_input<const D: usize>(grid: &Grid<D>, n: usize) -> Particles<D> {
    let (len, vol) = (grid.length(), grid.length().iter().product::<f64>() / n as f64);
    let q: Vec<f64> = uniform(31, n * D).iter().enumerate().map(|(i, x)| x * len[i % D]).collect();
    let noise = uniform(32, n * D);
    let p = (0..n * D)
        .map(|i| {
            let (b, a) = (i / D, i % D);
            let other = q[b * D + (a + 1) % D] / len[(a + 1) % D];
            let drift = if a == D - 1 { 0.8 } else { 0.0 };
            vol * (drift + 0.4 * (std::f64::consts::TAU * other).sin() + 0.1 * noise[i])
        })
        .collect();
    let j = (0..n * D * D).map(|i| if i % (D * D) % (D + 1) == 0 { 1.0 } else { 0.0 }).collect();
    Particles { index: (0..n).collect(), q, p, j: Some(j), mass: None }
}

/// `steps` distributed Euler-A steps (cubic, α = 0.1, Δt = 0.01, tol 1e-12) of `n`
/// particles against the serial integrator, gathered in input order.
pub fn euler_a_check<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    grid: Grid<D>,
    n: usize,
    steps: usize,
) -> Result<String, String> {
    let (alpha, dt, tol) = (0.1, 0.01, 1e-12);
    let all = scheme_input(&grid, n);
    let mut terms = fe::mass(&grid, 1.0);
    terms.extend(fe::stiffness(&grid, alpha * alpha));
    let lag = CirculantLagrangian::new(grid.clone(), terms).map_err(|e| e.to_string())?;
    let dist = BSplineDistribution::<D, BSpline3>::try_new(grid.clone()).map_err(|e| e.to_string())?;
    let solver = SolverParams { tol, predictor: Predictor::None, ..SolverParams::default() };
    let mut integ =
        Integrator::new(lag, dist, Scheme::symplectic_euler_a(), solver).map_err(|e| e.to_string())?;
    let mut st = ParticleState::new(all.q.clone(), all.p.clone()).with_deformation();
    let mut serial_iters = Vec::new();
    for _ in 0..steps {
        serial_iters.push(integ.step(&mut st, dt).map_err(|e| e.to_string())?.iterations as f64);
    }
    let params = EulerAParams { tol, ..EulerAParams::default() };
    let mut e = EulerA::<D, BSpline3>::new(comm, grid.clone(), alpha, params).map_err(|e| e.to_string())?;
    let mut mine = Particles::owned_of(e.slab(), &all).map_err(|e| e.to_string())?;
    let (mut iters, mut moved) = (Vec::new(), 0);
    for _ in 0..steps {
        let info = e.step(comm, &mut mine, dt).map_err(|e| e.to_string())?;
        iters.push(info.iterations as f64);
        moved += info.migrated;
    }
    let moved = reduce::sum(comm, moved as f64).map_err(|e| e.to_string())?;
    let back = gather(comm, &mine, n).map_err(|e| e.to_string())?;
    let same_iters = comm.all_gather(&iters).map_err(|e| e.to_string())?.iter().all(|v| v == &serial_iters);
    let (sj, bj) = (st.j().unwrap_or(&[]), back.j.as_deref().unwrap_or(&[]));
    let d = [rel_diff(&back.q, st.q()), rel_diff(&back.p, st.p()), rel_diff(bj, sj)];
    let line = format!(
        "euler-a {D}D {:?}, {n} particles, {steps} steps on {} ranks: max rel diff Q {:.1e} P {:.1e} J {:.1e}, \
         {moved} migrations, iterations equal on every rank and to serial {same_iters}",
        grid.cells(),
        comm.size(),
        d[0],
        d[1],
        d[2]
    );
    if d.iter().all(|&x| x <= 1e-12) && same_iters && sj.len() == bj.len() {
        Ok(line)
    } else {
        Err(line)
    }
}

/// Every check above on the grids of the tests, in order; stops at the first failure.
pub fn run_all<C: Communicator + ?Sized>(comm: &C) -> Result<Vec<String>, String> {
    let g2 = |c: [usize; 2]| Grid::new(c, [1.0, 0.9]).map_err(|e| e.to_string());
    let g3 = |c: [usize; 3]| Grid::new(c, [1.0, 1.1, 0.8]).map_err(|e| e.to_string());
    Ok(vec![
        spread_check(comm, g2([12, 11])?, 600)?,
        spread_check(comm, g3([6, 7, 9])?, 500)?,
        solve_check(comm, g2([12, 11])?)?,
        solve_check(comm, g3([8, 6, 9])?)?,
        migration_check(comm, g2([8, 10])?, 400, 25)?,
        migration_check(comm, g3([4, 5, 9])?, 300, 25)?,
        reduce_check(comm)?,
        euler_a_check(comm, g2([16, 14])?, 900, 10)?,
        euler_a_check(comm, g3([12, 10, 10])?, 2400, 10)?,
    ])
}
