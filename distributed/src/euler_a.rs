//! The first distributed scheme step: EPDiff-H¹ with symplectic Euler A (the paper's eqs
//! 12–14), solved by fixed-point iteration, on a slab-decomposed grid in 1D, 2D and 3D.
//!
//! With the grid Lagrangian $L(u) = \tfrac12 u^\top H u$, $H = M + \alpha^2 K$ (P1/Q1 mass and
//! stiffness), one step of size $\Delta t$ is
//! $$P' = P - \Delta t\, P'\, A(Q, u), \qquad u = H^{-1} \[P'\]^G(Q),$$
//! implicit in $P'$, then
//! $$Q' = Q + \Delta t\, \[u\]^P(Q), \qquad J' = (I + \Delta t\, A) J,$$
//! with $A_\beta = \sum_k u_k \otimes \nabla\psi_k(Q_\beta)$, so that $P'_\beta J'_\beta =
//! P_\beta J_\beta$ exactly (up to the rounding of the $D \times D$ products). The fixed-point
//! map is $G(x)_\beta = P_\beta (I + \Delta t A_\beta(x))^{-1}$ from the guess $x = P$, and
//! $P'$, $Q'$, $J'$ come from the *last* map, exactly as the serial `Left` stage of
//! `vpm::integrator` does (`src/stage/left.rs`).
//!
//! Data flow of one step on every rank (each line after the first a collective):
//!
//! 1. check the input and take the global $\max|P|$ (the residual weight $w = 1/\max|P|$);
//!    locate each momentum carrier's stencil once (the positions do not move in the solve);
//!    particles with $P = 0$ are passive tracers ($G_\beta = 0$ whatever $A$ is), skipped by
//!    the sweeps and moved in the last map's velocity in step 6, as the serial split does;
//! 2. spread $x$ into the local field (halos included) → [`Slab::sum_halos`] → the owned
//!    grid momentum $b = \[x\]^G$;
//! 3. [`DistributedCirculant::solve`] of the `D` components (one transpose each way) → the
//!    owned $u$ → [`Slab::fill_halos`];
//! 4. one fused sweep per particle: gather $\[u\]^P$ and $A$, $G_\beta = P_\beta(I + \Delta t
//!    A_\beta)^{-1}$, the residual $w|G_\beta - x_\beta|$, and the spread of $G_\beta$ into
//!    the next iteration's $b$;
//! 5. the global residual $r = \max$ over ranks (a maximum is exact, so every rank holds the
//!    same bits and takes the same decision: the same iteration count everywhere); stop as
//!    the serial fixed point does (plain Picard): $r \le \mathrm{tol}'$ or the contraction
//!    bound $\theta/(1-\theta)\, r \le \mathrm{tol}'/10$, $\mathrm{tol}' = \max(\mathrm{tol},
//!    8\varepsilon \max w|G|)$; else $x \leftarrow G(x)$ and back to 3;
//! 6. $Q'$, $P'$, $J'$ from the last map (the tracers' $\[u\]^P$ and every $A$ the $J$ update
//!    needs gathered in one pass);
//! 7. [`migrate`]: particles that left the block go to the neighbour owning them; one that
//!    crossed more than one slab is [`MigrateError::MovedTooFar`] on every rank.
//!
//! The particle passes (steps 1, 2, 4, 6) are vpm's own `BSplineDistribution` run on the
//! rank's local field taken as a grid of its own (see `passes.rs`), so the distributed step
//! costs one rank little more than the serial one; the grid work is the halo exchanges and
//! the distributed solve.
//!
//! Every failure is typed and the same on every rank: a solve that does not converge or
//! diverges names the step, the rank holding the largest residual and that particle's input
//! index. What the serial solver has that this one has not (yet): Anderson mixing, Newton,
//! the predictor, and the acceptance of a stalled solve at the measured round-off floor (a
//! stall here is [`EulerAError::NotConverged`]).

use std::fmt;

use vpm::basis::Basis1d;
use vpm::grid::{Grid, GridField};
use vpm::linalg::fe;
use vpm::linalg::small::{mat, store_mat, Mat};

use crate::comm::{CommError, Communicator};
use crate::fft::{DistributedCirculant, SolveError};
use crate::migrate::{migrate, MigrateError, Particles};
use crate::passes::{LocalParticles, Sweep};
use crate::reduce;
use crate::slab::{Halo, Slab, SlabError};

/// Parameters of the fixed-point solve (the serial [`vpm::SolverParams`] defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct EulerAParams {
    /// Stop when the weighted residual $\max_\beta w|G_\beta - x_\beta|$ is at most `tol`.
    pub tol: f64,
    /// Most fixed-point iterations per step.
    pub max_iter: usize,
    /// Give up after this many iterations in a row without a decrease of the residual.
    pub stall_window: usize,
}

impl Default for EulerAParams {
    fn default() -> Self {
        Self { tol: 1e-12, max_iter: 100, stall_window: 4 }
    }
}

/// What one step did (the same on every rank, except `migrated`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EulerAInfo {
    /// Fixed-point iterations (maps) of the step.
    pub iterations: usize,
    /// The final global weighted residual.
    pub residual: f64,
    /// The residual of the first map (at the guess $x = P$).
    pub initial_residual: f64,
    /// Particles that left this rank in the migration.
    pub migrated: usize,
}

/// Why a step (or the construction) failed. Step numbers count from 1: step `n` takes the
/// particles from $t_{n-1}$ to $t_n$.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum EulerAError {
    /// Bad parameters or particle arrays (the reason says which).
    BadInput { rank: usize, reason: String },
    /// The grid cannot be decomposed on this many ranks.
    Decomposition(SlabError),
    /// The fixed-point iteration did not reach the tolerance (`max_iter`, or a stall).
    NotConverged { step: u64, rank: usize, particle: usize, iterations: usize, residual: f64 },
    /// The residual became non-finite or grew by 10⁶.
    Diverged { step: u64, rank: usize, particle: usize, iterations: usize, residual: f64 },
    /// $I + \Delta t A_\beta$ of a particle is singular.
    SingularLocal { step: u64, rank: usize, particle: usize, iterations: usize },
    /// A particle was not in this rank's block at the start of a step.
    NotOwned { step: u64, rank: usize, particle: usize },
    /// The migration failed (a particle crossed more than one slab, or left the box).
    Migrate(MigrateError),
    /// The distributed solve failed.
    Solve(SolveError),
    /// A halo exchange failed.
    Halo(SlabError),
    /// A reduction failed.
    Comm(CommError),
}

impl fmt::Display for EulerAError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use EulerAError as E;
        match self {
            E::BadInput { rank, reason } => write!(f, "rank {rank}: {reason}"),
            E::Decomposition(e) => write!(f, "decomposition: {e}"),
            E::NotConverged { step, rank, particle, iterations, residual } => write!(
                f,
                "step {step}: fixed point did not converge in {iterations} iterations (residual {residual:e}, \
                 largest at particle {particle} on rank {rank})"
            ),
            E::Diverged { step, rank, particle, iterations, residual } => write!(
                f,
                "step {step}: fixed point diverged after {iterations} iterations (residual {residual:e}, \
                 largest at particle {particle} on rank {rank}): shorten the time step"
            ),
            E::SingularLocal { step, rank, particle, iterations } => write!(
                f,
                "step {step}, iteration {iterations}: I + Δt A of particle {particle} on rank {rank} is singular"
            ),
            E::NotOwned { step, rank, particle } => {
                write!(f, "step {step}: particle {particle} given to rank {rank} lies outside its slab")
            }
            E::Migrate(e) => write!(f, "{e}"),
            E::Solve(e) => write!(f, "{e}"),
            E::Halo(e) => write!(f, "{e}"),
            E::Comm(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for EulerAError {}

impl From<CommError> for EulerAError {
    fn from(e: CommError) -> Self {
        EulerAError::Comm(e)
    }
}

/// Grid and particle buffers of a step, kept between steps (the carriers' arrays compact).
struct Work<const D: usize, K: Basis1d> {
    local: LocalParticles<D, K>,
    b_local: GridField<D>,
    u_local: GridField<D>,
    b_owned: Vec<f64>,
    u_owned: Vec<f64>,
    x: Vec<f64>,
    gx: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    vt: Vec<f64>,
    at: Vec<f64>,
}

/// Symplectic Euler A for EPDiff-H¹ on one rank's slab, with the basis `K` (collective:
/// every rank of the communicator builds one and steps it together).
pub struct EulerA<const D: usize, K: Basis1d> {
    slab: Slab<D>,
    solver: DistributedCirculant<D>,
    params: EulerAParams,
    steps: u64,
    work: Work<D, K>,
}

impl<const D: usize, K: Basis1d> EulerA<D, K> {
    /// The stepper of this rank of `comm` on `grid`, $H = M + \alpha^2 K$. Refuses `D` outside
    /// 1–3, a negative or non-finite `alpha`, invalid `params`, a grid axis narrower than the
    /// basis, and decompositions thinner than the basis' halo (naming the largest rank count).
    pub fn new<C: Communicator + ?Sized>(
        comm: &C,
        grid: Grid<D>,
        alpha: f64,
        params: EulerAParams,
    ) -> Result<Self, EulerAError> {
        let bad = |reason: String| EulerAError::BadInput { rank: comm.rank(), reason };
        if !(1..=3).contains(&D) {
            return Err(bad(format!("{D} dimensions: the distributed step supports 1, 2 and 3")));
        }
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(bad(format!("alpha = {alpha}: must be a non-negative number")));
        }
        if !(params.tol.is_finite() && params.tol > 0.0) || params.max_iter == 0 || params.stall_window == 0 {
            return Err(bad(format!(
                "{params:?}: tol must be positive, max_iter and stall_window at least 1"
            )));
        }
        if let Some(a) = grid.cells().iter().position(|&c| c < K::WIDTH) {
            return Err(bad(format!(
                "axis {a} has fewer cells than the {} basis' width {}",
                K::NAME,
                K::WIDTH
            )));
        }
        let slab = Slab::for_comm(grid.clone(), comm, Halo::for_basis::<K>(0))
            .map_err(EulerAError::Decomposition)?;
        let mut terms = fe::mass(&grid, 1.0);
        terms.extend(fe::stiffness(&grid, alpha * alpha));
        let solver = DistributedCirculant::new(slab.clone(), terms).map_err(EulerAError::Solve)?;
        let local = LocalParticles::new(&slab).map_err(|e| bad(format!("the local grid: {e}")))?;
        let ln = slab.local_nodes();
        let (b_local, u_local) = (GridField::zeros(ln), GridField::zeros(ln));
        let (b_owned, u_owned, x, gx, v, a, vt, at) = Default::default();
        let work = Work { local, b_local, u_local, b_owned, u_owned, x, gx, v, a, vt, at };
        Ok(Self { slab, solver, params, steps: 0, work })
    }

    /// This rank's slab.
    pub fn slab(&self) -> &Slab<D> {
        &self.slab
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The solver parameters.
    pub fn params(&self) -> &EulerAParams {
        &self.params
    }

    /// Advance this rank's particles (each in its block, as [`Particles::owned_of`] and
    /// [`migrate`] leave them) by `dt`, and migrate them. Collective. On an error before the
    /// migration the particles are unchanged; on a migration error they hold the new step's
    /// values on their old ranks.
    pub fn step<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        parts: &mut Particles<D>,
        dt: f64,
    ) -> Result<EulerAInfo, EulerAError> {
        let step = self.steps + 1;
        let scale = self.begin(comm, parts, dt, step)?;
        let weight = if scale > 0.0 { 1.0 / scale } else { 1.0 };
        let mut info = self.solve(comm, parts, dt, weight, step)?;
        self.finish(parts, dt);
        info.migrated = migrate(comm, &self.slab, parts, step).map_err(EulerAError::Migrate)?;
        self.steps = step;
        Ok(info)
    }

    /// The Hamiltonian $\tfrac12 b^\top H^{-1} b$, $b = \[P\]^G(Q)$, of every rank's particles:
    /// the same bits on every rank. Collective.
    pub fn energy<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        parts: &Particles<D>,
    ) -> Result<f64, EulerAError> {
        self.begin(comm, parts, 0.0, self.steps)?;
        self.spread_solve(comm)?;
        let w = &self.work;
        Ok(reduce::grid_energy(comm, &w.b_owned, &w.u_owned)?)
    }

    /// Check the arrays and the ownership of every particle, locate the stencils, and
    /// agree on the outcome and on the global $\max|P|$. Collective.
    fn begin<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        parts: &Particles<D>,
        dt: f64,
        step: u64,
    ) -> Result<f64, EulerAError> {
        let n = parts.len();
        // (kind, particle): 1 = bad shapes or dt, 2 = a particle outside the block.
        let mut fault: Option<(u8, usize)> = None;
        let jl = parts.j.as_ref().map_or(n * D * D, Vec::len);
        if parts.q.len() != n * D || parts.p.len() != n * D || jl != n * D * D || !dt.is_finite() {
            fault = Some((1, 0));
        } else if let Err(b) = self.work.local.prepare(&self.slab, &parts.q, &parts.p) {
            fault = Some((2, parts.index[b]));
        }
        let pmax = if fault.is_none() { parts.p.iter().fold(0.0f64, |m, x| m.max(x.abs())) } else { 0.0 };
        let mine = match fault {
            None => vec![pmax],
            Some((kind, particle)) => vec![pmax, f64::from(kind), particle as f64],
        };
        let all = comm.all_gather(&mine)?;
        let mut scale = 0.0f64;
        for (rank, msg) in all.iter().enumerate() {
            match msg[..] {
                [m] => scale = if scale.is_nan() || m.is_nan() { f64::NAN } else { scale.max(m) },
                [_, kind, particle] => return Err(input_fault(rank, kind, particle as usize, step, dt, n)),
                _ => {
                    return Err(
                        CommError::BadLength { what: "step check", expected: 1, got: msg.len() }.into()
                    )
                }
            }
        }
        Ok(scale)
    }

    /// The fixed-point iteration of one step, from $x = P$ (steps 2–5 of the module doc).
    fn solve<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        parts: &Particles<D>,
        tau: f64,
        weight: f64,
        step: u64,
    ) -> Result<EulerAInfo, EulerAError> {
        let prm = self.params.clone();
        let mut info = EulerAInfo::default();
        let w = &mut self.work;
        w.x.clone_from(&w.local.p0);
        for buf in [&mut w.gx, &mut w.v] {
            buf.clear();
            buf.resize(w.x.len(), 0.0);
        }
        w.local.spread(&w.x, &mut w.b_local);
        let (mut prev, mut first, mut stalled) = (f64::INFINITY, f64::NAN, 0);
        let mut last = None;
        for it in 0..prm.max_iter {
            let sweep = self.map(comm, tau, weight)?;
            let mut g = [sweep.residual, sweep.scale, if sweep.singular.is_some() { 1.0 } else { 0.0 }];
            comm.all_reduce_max(&mut g)?;
            let r = g[0];
            info.iterations = it + 1;
            info.residual = r;
            if it == 0 {
                info.initial_residual = r;
            }
            if g[2] > 0.0 {
                let place = sweep.singular.map(|c| (1.0, parts.index[self.work.local.carriers[c]]));
                let (rank, particle) = blame(comm, place)?;
                return Err(EulerAError::SingularLocal { step, rank, particle, iterations: it + 1 });
            }
            let tol = prm.tol.max(8.0 * f64::EPSILON * g[1]);
            if r <= tol || contraction_bound(r, prev) <= 0.1 * tol {
                return Ok(info);
            }
            if it == 0 {
                first = r;
            }
            let diverged = r.is_nan() || !r.is_finite() || r > 1e6 * first.max(prm.tol);
            stalled = if r >= prev { stalled + 1 } else { 0 };
            last = worst_of(&sweep, &self.work.local.carriers, &parts.index);
            if diverged || stalled >= prm.stall_window {
                let (rank, particle) = blame(comm, last)?;
                let iterations = it + 1;
                return Err(if diverged {
                    EulerAError::Diverged { step, rank, particle, iterations, residual: r }
                } else {
                    EulerAError::NotConverged { step, rank, particle, iterations, residual: r }
                });
            }
            prev = r;
            std::mem::swap(&mut self.work.x, &mut self.work.gx);
        }
        let (rank, particle) = blame(comm, last)?;
        let (iterations, residual) = (info.iterations, info.residual);
        Err(EulerAError::NotConverged { step, rank, particle, iterations, residual })
    }

    /// Spread the carriers' momenta and solve: the owned $b$ and $u$, and the halo-filled
    /// local $u$.
    fn spread_solve<C: Communicator + ?Sized>(&mut self, comm: &C) -> Result<(), EulerAError> {
        let w = &mut self.work;
        w.local.spread(&w.local.p0.clone(), &mut w.b_local);
        self.sum_solve_fill(comm)
    }

    /// Halo sum of the local $b$, the distributed solve, the halo fill of the local $u$.
    fn sum_solve_fill<C: Communicator + ?Sized>(&mut self, comm: &C) -> Result<(), EulerAError> {
        let (slab, w) = (&self.slab, &mut self.work);
        let b_local = w.b_local.as_mut_slice();
        slab.sum_halos(comm, b_local, D).map_err(EulerAError::Halo)?;
        let (on, ln, at) = (slab.owned_nodes(), slab.local_nodes(), slab.halo().lo * slab.plane_nodes());
        w.b_owned.resize(D * on, 0.0);
        for c in 0..D {
            w.b_owned[c * on..(c + 1) * on].copy_from_slice(&b_local[c * ln + at..c * ln + at + on]);
        }
        w.u_owned.resize(D * on, 0.0);
        self.solver.solve(comm, &w.b_owned, &mut w.u_owned, D).map_err(EulerAError::Solve)?;
        let u_local = w.u_local.as_mut_slice();
        for c in 0..D {
            u_local[c * ln + at..c * ln + at + on].copy_from_slice(&w.u_owned[c * on..(c + 1) * on]);
        }
        slab.fill_halos(comm, u_local, D).map_err(EulerAError::Halo)?;
        Ok(())
    }

    /// One map $G(x)$ at `work.x` (whose spread is in `work.b_local`): the solve, then the
    /// fused sweep, which leaves $\[G(x)\]^G$ in `work.b_local` for the next map.
    fn map<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        tau: f64,
        weight: f64,
    ) -> Result<Sweep, EulerAError> {
        self.sum_solve_fill(comm)?;
        let w = &mut self.work;
        Ok(w.local.map(&w.u_local, (&w.x, tau, weight), &mut w.gx, &mut w.v, &mut w.b_local))
    }

    /// $Q' = Q + \Delta t \[u\]^P$, $P' = G(x)$, $J' = (I + \Delta t A)J$ from the last map: the
    /// carriers' velocities from the last sweep, the tracers' interpolated now.
    fn finish(&mut self, parts: &mut Particles<D>, tau: f64) {
        let w = &mut self.work;
        let (nc, nt, dd) = (w.local.carriers.len(), w.local.tracers.len(), D * D);
        w.vt.resize(nt * D, 0.0);
        let tracked = parts.j.is_some();
        if tracked {
            w.a.resize(nc * dd, 0.0);
            w.at.resize(nt * dd, 0.0);
            w.local.carrier_gradients(&w.u_local, &mut w.a);
        }
        w.local.tracer_pass(&w.u_local, &mut w.vt, tracked.then_some(&mut w.at[..]));
        let groups = [(&w.local.carriers, &w.v, &w.a), (&w.local.tracers, &w.vt, &w.at)];
        for (places, v, a) in groups {
            for (i, &b) in places.iter().enumerate() {
                for c in 0..D {
                    parts.q[b * D + c] += tau * v[i * D + c];
                }
                if let Some(j) = parts.j.as_mut() {
                    let m = Mat::<D>::identity() + mat::<D>(&a[i * dd..(i + 1) * dd]) * tau;
                    let jb = &mut j[b * dd..(b + 1) * dd];
                    store_mat(&(m * mat::<D>(jb)), jb);
                }
            }
        }
        for (i, &b) in w.local.carriers.iter().enumerate() {
            parts.p[b * D..b * D + D].copy_from_slice(&w.gx[i * D..i * D + D]);
        }
    }
}

/// The error of a rank's failed input check (`kind` 1: arrays or `dt`; 2: ownership).
fn input_fault(rank: usize, kind: f64, particle: usize, step: u64, dt: f64, n: usize) -> EulerAError {
    if kind == 2.0 {
        EulerAError::NotOwned { step, rank, particle }
    } else {
        let reason = format!(
            "step {step}: particle arrays of inconsistent lengths (index {n}) or a non-finite time step {dt}"
        );
        EulerAError::BadInput { rank, reason }
    }
}

/// This rank's largest residual of a sweep (NaN counted as infinite) and the input index of
/// its particle (`None` without particles).
fn worst_of(sweep: &Sweep, carriers: &[usize], index: &[usize]) -> Option<(f64, usize)> {
    let score = if sweep.residual.is_nan() { f64::INFINITY } else { sweep.residual };
    carriers.get(sweep.worst).and_then(|&b| index.get(b)).map(|&p| (score, p))
}

/// The rank (and its particle) with the largest score among the ranks that name one (the
/// lowest such rank on ties; rank 0 and particle 0 when none does). Collective.
fn blame<C: Communicator + ?Sized>(
    comm: &C,
    mine: Option<(f64, usize)>,
) -> Result<(usize, usize), CommError> {
    let msg = mine.map_or_else(Vec::new, |(s, p)| vec![s, p as f64]);
    let all = comm.all_gather(&msg)?;
    let mut best: Option<(f64, usize, usize)> = None;
    for (rank, m) in all.iter().enumerate() {
        if let [s, p] = m[..] {
            if best.map_or(true, |(bs, _, _)| s > bs) {
                best = Some((s, rank, p as usize));
            }
        }
    }
    Ok(best.map_or((0, 0), |(_, rank, p)| (rank, p)))
}

/// $\theta/(1-\theta)\, r$ with $\theta = r/r_{\text{prev}}$; infinite unless $r < r_{\text{prev}}$
/// (the serial fixed point's early stop).
fn contraction_bound(r: f64, prev: f64) -> f64 {
    if r < prev && prev.is_finite() {
        let theta = r / prev;
        theta / (1.0 - theta) * r
    } else {
        f64::INFINITY
    }
}
