//! Particles on a slab-decomposed grid: each rank holds the particles whose position lies in
//! its block, and after every position update the ones that left it move to the
//! neighbouring rank ([`migrate`]).
//!
//! A particle is owned by the rank whose block contains the plane
//! $\lfloor Q_{D-1}/h_{D-1} \rfloor \bmod n_{D-1}$. It travels as one record of `f64`s: its
//! input index (exact as an `f64` below $2^{53}$), $Q$, $P$, and $J$ and its mass when the
//! run carries them. A time step may carry a particle across at most one block (the halos
//! are sized for that): one that lands farther away is a typed error naming its input index
//! and the step, which every rank returns (the ranks agree on the offender before anyone
//! sends). [`gather`] puts every rank's particles back in input order.

use std::fmt;

use crate::comm::{CommError, Communicator};
use crate::slab::Slab;

/// Per-particle arrays of one rank (all `n`-long in particles; `q`, `p`: `n D`; `j`: `n D²`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Particles<const D: usize> {
    /// Input index of each particle (its place in the scene's arrays and the outputs).
    pub index: Vec<usize>,
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    pub j: Option<Vec<f64>>,
    pub mass: Option<Vec<f64>>,
}

/// Why a migration or gather failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MigrateError {
    /// A particle crossed more than one block in one step.
    MovedTooFar {
        index: usize,
        step: u64,
        from_rank: usize,
        to_rank: usize,
    },
    /// A particle's position is not finite.
    NotFinite {
        index: usize,
        step: u64,
    },
    /// A gathered input index is missing, repeated or out of range.
    BadIndex {
        index: usize,
        total: usize,
    },
    /// A message of the wrong length.
    BadRecord {
        got: usize,
        record: usize,
    },
    Comm(CommError),
}

impl fmt::Display for MigrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MigrateError::MovedTooFar { index, step, from_rank, to_rank } => write!(
                f,
                "step {step}: particle {index} moved from rank {from_rank}'s slab to rank {to_rank}'s, more than one \
                 slab in one step (shorten the time step or use fewer ranks)"
            ),
            MigrateError::NotFinite { index, step } => write!(f, "step {step}: particle {index} has a non-finite position"),
            MigrateError::BadIndex { index, total } => {
                write!(f, "gather: input index {index} missing or repeated among {total} particles")
            }
            MigrateError::BadRecord { got, record } => {
                write!(f, "migration message of {got} values is not a whole number of {record}-value records")
            }
            MigrateError::Comm(e) => write!(f, "migration: {e}"),
        }
    }
}

impl std::error::Error for MigrateError {}

impl From<CommError> for MigrateError {
    fn from(e: CommError) -> Self {
        MigrateError::Comm(e)
    }
}

/// The rank owning a position with last coordinate `x` (`None` if it is not finite).
pub fn owner<const D: usize>(slab: &Slab<D>, x: f64) -> Option<usize> {
    let cell = (x / slab.grid().spacing()[D - 1]).floor();
    if !cell.is_finite() {
        return None;
    }
    let plane = (cell as i64).rem_euclid(slab.planes() as i64) as usize;
    Some(slab.owner_of_plane(plane))
}

impl<const D: usize> Particles<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.index.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }
    /// Values per record: index, Q, P, then J and mass when present.
    pub fn record_len(&self) -> usize {
        1 + 2 * D + self.j.as_ref().map_or(0, |_| D * D) + usize::from(self.mass.is_some())
    }
    /// An empty set with the same fields as `self`.
    fn empty_like(&self) -> Self {
        Self {
            j: self.j.as_ref().map(|_| Vec::new()),
            mass: self.mass.as_ref().map(|_| Vec::new()),
            ..Self::default()
        }
    }
    /// Append particle `b`'s record to `buf`.
    fn pack(&self, b: usize, buf: &mut Vec<f64>) {
        buf.push(self.index[b] as f64);
        buf.extend_from_slice(&self.q[b * D..b * D + D]);
        buf.extend_from_slice(&self.p[b * D..b * D + D]);
        if let Some(j) = &self.j {
            buf.extend_from_slice(&j[b * D * D..(b + 1) * D * D]);
        }
        if let Some(m) = &self.mass {
            buf.push(m[b]);
        }
    }
    /// Append the particles of the records in `buf`.
    fn unpack(&mut self, buf: &[f64]) -> Result<(), MigrateError> {
        let rl = self.record_len();
        if buf.len() % rl != 0 {
            return Err(MigrateError::BadRecord { got: buf.len(), record: rl });
        }
        for rec in buf.chunks_exact(rl) {
            self.index.push(rec[0] as usize);
            self.q.extend_from_slice(&rec[1..1 + D]);
            self.p.extend_from_slice(&rec[1 + D..1 + 2 * D]);
            let mut at = 1 + 2 * D;
            if let Some(j) = &mut self.j {
                j.extend_from_slice(&rec[at..at + D * D]);
                at += D * D;
            }
            if let Some(m) = &mut self.mass {
                m.push(rec[at]);
            }
        }
        Ok(())
    }
    /// Keep the particles for which `keep(b)` holds, in order, in place.
    fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let mut to = 0;
        for b in 0..self.len() {
            if !keep(b) {
                continue;
            }
            if to != b {
                self.index[to] = self.index[b];
                self.q.copy_within(b * D..b * D + D, to * D);
                self.p.copy_within(b * D..b * D + D, to * D);
                if let Some(j) = &mut self.j {
                    j.copy_within(b * D * D..(b + 1) * D * D, to * D * D);
                }
                if let Some(m) = &mut self.mass {
                    m[to] = m[b];
                }
            }
            to += 1;
        }
        self.index.truncate(to);
        self.q.truncate(to * D);
        self.p.truncate(to * D);
        if let Some(j) = &mut self.j {
            j.truncate(to * D * D);
        }
        if let Some(m) = &mut self.mass {
            m.truncate(to);
        }
    }
    /// The particles of `self` for which `keep(b)` holds, in order.
    fn filtered(&self, keep: impl Fn(usize) -> bool) -> Self {
        let mut out = self.empty_like();
        let mut buf = Vec::new();
        for b in (0..self.len()).filter(|&b| keep(b)) {
            buf.clear();
            self.pack(b, &mut buf);
            // Records made by `pack` always unpack.
            let _ = out.unpack(&buf);
        }
        out
    }

    /// The particles of a whole input (`index` `0..n`) that `slab`'s rank owns: the start of
    /// a run, where every rank reads the scene. Particles with non-finite positions are an
    /// error at step 0.
    pub fn owned_of(slab: &Slab<D>, all: &Self) -> Result<Self, MigrateError> {
        let mut owners = Vec::with_capacity(all.len());
        for b in 0..all.len() {
            owners.push(
                owner(slab, all.q[b * D + D - 1])
                    .ok_or(MigrateError::NotFinite { index: all.index[b], step: 0 })?,
            );
        }
        Ok(all.filtered(|b| owners[b] == slab.rank()))
    }
}

/// After the position update of step `step`: send the particles that left this rank's block
/// to the neighbour owning them and take in theirs. Collective. Returns how many particles
/// left this rank.
pub fn migrate<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    slab: &Slab<D>,
    parts: &mut Particles<D>,
    step: u64,
) -> Result<usize, MigrateError> {
    let (down, up) = slab.neighbours();
    let me = slab.rank();
    let mut owners = Vec::with_capacity(parts.len());
    // The first offender on this rank: (input index, kind, target rank); kind 1 = too far,
    // 2 = not finite.
    let mut bad: Option<(usize, u8, usize)> = None;
    for b in 0..parts.len() {
        let o = owner(slab, parts.q[b * D + D - 1]);
        let offence = match o {
            None => Some((parts.index[b], 2, me)),
            Some(r) if r != me && r != up && r != down => Some((parts.index[b], 1, r)),
            _ => None,
        };
        if let Some(off) = offence {
            bad = Some(bad.map_or(off, |cur: (usize, u8, usize)| if off.0 < cur.0 { off } else { cur }));
        }
        owners.push(o.unwrap_or(me));
    }
    agree_on_offender(comm, bad, step)?;
    if slab.ranks() == 1 {
        return Ok(0);
    }
    let mut to_up = Vec::new();
    let mut to_down = Vec::new();
    for (b, &o) in owners.iter().enumerate() {
        if o == up && o != me {
            parts.pack(b, &mut to_up);
        } else if o == down && o != me {
            parts.pack(b, &mut to_down);
        }
    }
    let from_down = comm.sendrecv(&to_up, up, down)?;
    let from_up = comm.sendrecv(&to_down, down, up)?;
    let before = parts.len();
    parts.retain(|b| owners[b] == me);
    let left = before - parts.len();
    parts.unpack(&from_down)?;
    parts.unpack(&from_up)?;
    Ok(left)
}

/// Every rank's first offender → the same error on every rank (the smallest input index).
fn agree_on_offender<C: Communicator + ?Sized>(
    comm: &C,
    bad: Option<(usize, u8, usize)>,
    step: u64,
) -> Result<(), MigrateError> {
    let mine = match bad {
        Some((index, kind, to)) => vec![index as f64, f64::from(kind), to as f64],
        None => Vec::new(),
    };
    let all = comm.all_gather(&mine)?;
    let mut worst: Option<(usize, u8, usize, usize)> = None;
    for (rank, v) in all.iter().enumerate() {
        if let [index, kind, to] = v[..] {
            let cand = (index as usize, kind as u8, to as usize, rank);
            worst = Some(worst.map_or(cand, |w| if cand.0 < w.0 { cand } else { w }));
        }
    }
    match worst {
        None => Ok(()),
        Some((index, 2, _, _)) => Err(MigrateError::NotFinite { index, step }),
        Some((index, _, to_rank, from_rank)) => {
            Err(MigrateError::MovedTooFar { index, step, from_rank, to_rank })
        }
    }
}

/// Every rank's particles, on every rank, in input order (`total` particles with indices
/// `0..total`, each exactly once). Collective.
pub fn gather<C: Communicator + ?Sized, const D: usize>(
    comm: &C,
    parts: &Particles<D>,
    total: usize,
) -> Result<Particles<D>, MigrateError> {
    let mut buf = Vec::with_capacity(parts.len() * parts.record_len());
    for b in 0..parts.len() {
        parts.pack(b, &mut buf);
    }
    let mut all = parts.empty_like();
    for part in comm.all_gather(&buf)? {
        all.unpack(&part)?;
    }
    let mut order = vec![usize::MAX; total];
    for (b, &i) in all.index.iter().enumerate() {
        match order.get_mut(i) {
            Some(slot) if *slot == usize::MAX => *slot = b,
            _ => return Err(MigrateError::BadIndex { index: i, total }),
        }
    }
    if let Some(i) = order.iter().position(|&b| b == usize::MAX) {
        return Err(MigrateError::BadIndex { index: i, total });
    }
    let mut out = all.empty_like();
    let mut rec = Vec::new();
    for &b in &order {
        rec.clear();
        all.pack(b, &mut rec);
        out.unpack(&rec)?;
    }
    Ok(out)
}
