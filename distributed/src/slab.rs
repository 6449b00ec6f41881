//! Slab decomposition of a periodic grid along its slowest axis, and the halo exchanges of
//! the particle–grid passes.
//!
//! The grid stores axis 0 fastest ([`vpm::grid::Grid`]), so the last axis `D-1` is the
//! slowest and a set of consecutive *planes* (nodes with equal index along it, `P = Π_{a<D-1}
//! n_a` nodes each, `P = 1` in 1D) is one contiguous block of the flat numbering. Rank `r` of
//! `R` owns the planes `[⌊r n/R⌋, ⌊(r+1) n/R⌋)` of the `n = n_{D-1}` planes (blocks differ by
//! at most one plane, so any `R ≤ n` works, also when `R` does not divide `n`).
//!
//! Its local field holds its planes plus `lo` halo planes below and `hi` above (periodic):
//! local plane `i` is global plane `start - lo + i (mod n)`. A B-spline of width `W` puts a
//! particle of cell `i` on nodes `i + b … i + b + W - 1` (`b` the base offset), so a rank's
//! particles reach `lo = -b_min` planes below its block and `hi = b_max + W - 1` above it
//! ([`Halo::for_basis`]), plus a margin for particles that leave the block inside a step.
//! Every halo must come from the neighbouring rank alone, so each block must be at least
//! `max(lo, hi)` planes thick: [`Slab::new`] refuses a thinner decomposition with the largest
//! rank count allowed, `⌊n / max(lo, hi)⌋`.
//!
//! The two exchanges ([`Slab::sum_halos`], [`Slab::fill_halos`]) send the halo planes to the
//! neighbours `r ± 1 (mod R)` with one [`Communicator::sendrecv`] per direction.

use std::fmt;

use vpm::basis::Basis1d;
use vpm::grid::Grid;

use crate::comm::{CommError, Communicator};

/// Halo widths in planes below (`lo`) and above (`hi`) a rank's block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Halo {
    pub lo: usize,
    pub hi: usize,
}

impl Halo {
    /// The reach of basis `K` from a particle in the block, plus `margin` planes each way
    /// (how far a particle may travel outside its block before it migrates).
    pub fn for_basis<K: Basis1d>(margin: usize) -> Self {
        let first = K::weights(0.0).base;
        let last = K::weights(1.0 - f64::EPSILON).base;
        let lo = (-first).max(0) as usize;
        let hi = (last + K::WIDTH as i64 - 1).max(0) as usize;
        Halo { lo: lo + margin, hi: hi + margin }
    }
    /// The wider of the two halos.
    pub fn width(&self) -> usize {
        self.lo.max(self.hi)
    }
}

/// Why a grid cannot be decomposed on this many ranks.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SlabError {
    /// More ranks than planes along the decomposed axis.
    TooManyRanks { ranks: usize, planes: usize, max_ranks: usize },
    /// A block would be thinner than the halo, so a halo would need a rank beyond the
    /// neighbour.
    TooThin { ranks: usize, planes: usize, thinnest: usize, halo: usize, max_ranks: usize },
    /// The grid has no axis to decompose (`D = 0`).
    NoAxis,
    /// A communication of an exchange failed.
    Comm(CommError),
    /// A local field of the wrong size was passed.
    BadField { expected: usize, got: usize },
}

impl fmt::Display for SlabError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SlabError::TooManyRanks { ranks, planes, max_ranks } => write!(
                f,
                "{ranks} ranks but the decomposed axis has {planes} planes: this grid allows at most {max_ranks} ranks"
            ),
            SlabError::TooThin { ranks, planes, thinnest, halo, max_ranks } => write!(
                f,
                "{ranks} ranks over {planes} planes give slabs of {thinnest} planes, thinner than the halo of {halo}: \
                 this grid and basis allow at most {max_ranks} ranks"
            ),
            SlabError::NoAxis => write!(f, "a 0-dimensional grid cannot be decomposed"),
            SlabError::Comm(e) => write!(f, "halo exchange: {e}"),
            SlabError::BadField { expected, got } => {
                write!(f, "local field has {got} values, the slab needs {expected}")
            }
        }
    }
}

impl std::error::Error for SlabError {}

impl From<CommError> for SlabError {
    fn from(e: CommError) -> Self {
        SlabError::Comm(e)
    }
}

/// First plane of block `r` of `n` planes over `ranks` ranks.
pub fn block_start(n: usize, ranks: usize, r: usize) -> usize {
    r * n / ranks
}

/// Rank `r`'s block of a periodic grid and its halos.
#[derive(Clone, Debug, PartialEq)]
pub struct Slab<const D: usize> {
    grid: Grid<D>,
    ranks: usize,
    rank: usize,
    halo: Halo,
    start: usize,
    len: usize,
}

impl<const D: usize> Slab<D> {
    /// Rank `rank` of `ranks`'s block of `grid` with halos `halo`; refuses more ranks than
    /// planes, or blocks thinner than the halo, naming the largest rank count allowed.
    pub fn new(grid: Grid<D>, ranks: usize, rank: usize, halo: Halo) -> Result<Self, SlabError> {
        if D == 0 {
            return Err(SlabError::NoAxis);
        }
        let n = grid.cells()[D - 1];
        let width = halo.width().max(1);
        let max_ranks = n / width;
        if ranks > n || ranks == 0 {
            return Err(SlabError::TooManyRanks { ranks, planes: n, max_ranks });
        }
        let thinnest = n / ranks;
        if thinnest < halo.width() {
            return Err(SlabError::TooThin { ranks, planes: n, thinnest, halo: halo.width(), max_ranks });
        }
        if rank >= ranks {
            return Err(SlabError::Comm(CommError::BadRank { rank, size: ranks }));
        }
        let start = block_start(n, ranks, rank);
        let len = block_start(n, ranks, rank + 1) - start;
        Ok(Self { grid, ranks, rank, halo, start, len })
    }

    /// This rank's block of a communicator's group.
    pub fn for_comm<C: Communicator + ?Sized>(
        grid: Grid<D>,
        comm: &C,
        halo: Halo,
    ) -> Result<Self, SlabError> {
        Self::new(grid, comm.size(), comm.rank(), halo)
    }

    /// The whole grid.
    pub fn grid(&self) -> &Grid<D> {
        &self.grid
    }
    /// Number of ranks.
    pub fn ranks(&self) -> usize {
        self.ranks
    }
    /// This rank.
    pub fn rank(&self) -> usize {
        self.rank
    }
    /// The halo widths.
    pub fn halo(&self) -> Halo {
        self.halo
    }
    /// First owned plane (global index along the last axis).
    pub fn start(&self) -> usize {
        self.start
    }
    /// Number of owned planes.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the block has no planes (never, for a valid slab).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Planes along the decomposed axis.
    pub fn planes(&self) -> usize {
        self.grid.cells()[D - 1]
    }
    /// Nodes per plane.
    pub fn plane_nodes(&self) -> usize {
        self.grid.cells()[..D - 1].iter().product()
    }
    /// Planes of the local field (halos included).
    pub fn local_planes(&self) -> usize {
        self.halo.lo + self.len + self.halo.hi
    }
    /// Nodes of one component of the local field.
    pub fn local_nodes(&self) -> usize {
        self.local_planes() * self.plane_nodes()
    }
    /// Nodes this rank owns.
    pub fn owned_nodes(&self) -> usize {
        self.len * self.plane_nodes()
    }
    /// The rank owning global plane `plane` (in `0..planes`).
    pub fn owner_of_plane(&self, plane: usize) -> usize {
        let n = self.planes();
        // The largest r with ⌊r n / R⌋ ≤ plane.
        let mut r = ((plane + 1) * self.ranks).div_ceil(n).saturating_sub(1).min(self.ranks - 1);
        while block_start(n, self.ranks, r) > plane {
            r -= 1;
        }
        while r + 1 < self.ranks && block_start(n, self.ranks, r + 1) <= plane {
            r += 1;
        }
        r
    }
    /// The neighbour ranks below and above (periodic; this rank itself when alone).
    pub fn neighbours(&self) -> (usize, usize) {
        ((self.rank + self.ranks - 1) % self.ranks, (self.rank + 1) % self.ranks)
    }

    /// Copy this rank's owned nodes out of a whole-grid scalar field (`grid.nodes()` values).
    pub fn owned_of(&self, global: &[f64]) -> Vec<f64> {
        let p = self.plane_nodes();
        global[self.start * p..(self.start + self.len) * p].to_vec()
    }

    /// A local field (`comps` components, halos zero) holding this rank's owned nodes
    /// `owned` (component-major, [`owned_nodes`](Self::owned_nodes) each).
    pub fn local_from_owned(&self, owned: &[f64], comps: usize) -> Result<Vec<f64>, SlabError> {
        let (on, ln, at) = (self.owned_nodes(), self.local_nodes(), self.halo.lo * self.plane_nodes());
        if owned.len() != comps * on {
            return Err(SlabError::BadField { expected: comps * on, got: owned.len() });
        }
        let mut local = vec![0.0; comps * ln];
        for c in 0..comps {
            local[c * ln + at..c * ln + at + on].copy_from_slice(&owned[c * on..(c + 1) * on]);
        }
        Ok(local)
    }

    /// The owned nodes of every component of a local field, component-major.
    pub fn owned_from_local(&self, local: &[f64], comps: usize) -> Result<Vec<f64>, SlabError> {
        self.check_field(local, comps)?;
        let ln = self.local_nodes();
        Ok((0..comps).flat_map(|c| self.owned_part(&local[c * ln..(c + 1) * ln]).to_vec()).collect())
    }

    /// The owned part of one component of a local field.
    pub fn owned_part<'a>(&self, local: &'a [f64]) -> &'a [f64] {
        let p = self.plane_nodes();
        &local[self.halo.lo * p..(self.halo.lo + self.len) * p]
    }

    /// After a spread into a local field (`comps` components of [`local_nodes`](Self::local_nodes)
    /// values, component-major): add every halo plane onto the rank owning it and zero the
    /// halos. The upper halo goes up, the lower halo down; each rank adds what it receives in
    /// that order.
    pub fn sum_halos<C: Communicator + ?Sized>(
        &self,
        comm: &C,
        local: &mut [f64],
        comps: usize,
    ) -> Result<(), SlabError> {
        self.check_field(local, comps)?;
        let (down, up) = self.neighbours();
        let Halo { lo, hi } = self.halo;
        let len = self.len;
        // Upper halo (local planes lo+len .. lo+len+hi) onto the first hi owned planes above.
        let got = comm.sendrecv(&self.pack(local, comps, lo + len, hi), up, down)?;
        self.unpack(local, comps, lo, hi, &got, true)?;
        // Lower halo (local planes 0..lo) onto the last lo owned planes below.
        let got = comm.sendrecv(&self.pack(local, comps, 0, lo), down, up)?;
        self.unpack(local, comps, lo + len - lo, lo, &got, true)?;
        let p = self.plane_nodes();
        for c in 0..comps {
            let field = &mut local[c * self.local_nodes()..(c + 1) * self.local_nodes()];
            field[..lo * p].fill(0.0);
            field[(lo + len) * p..].fill(0.0);
        }
        Ok(())
    }

    /// Before an interpolation: fill the halos of a local field from the ranks owning them.
    pub fn fill_halos<C: Communicator + ?Sized>(
        &self,
        comm: &C,
        local: &mut [f64],
        comps: usize,
    ) -> Result<(), SlabError> {
        self.check_field(local, comps)?;
        let (down, up) = self.neighbours();
        let Halo { lo, hi } = self.halo;
        let len = self.len;
        // My last lo owned planes are the upper neighbour's lower halo.
        let got = comm.sendrecv(&self.pack(local, comps, lo + len - lo, lo), up, down)?;
        self.unpack(local, comps, 0, lo, &got, false)?;
        // My first hi owned planes are the lower neighbour's upper halo.
        let got = comm.sendrecv(&self.pack(local, comps, lo, hi), down, up)?;
        self.unpack(local, comps, lo + len, hi, &got, false)?;
        Ok(())
    }

    fn check_field(&self, local: &[f64], comps: usize) -> Result<(), SlabError> {
        let expected = comps * self.local_nodes();
        if local.len() == expected {
            Ok(())
        } else {
            Err(SlabError::BadField { expected, got: local.len() })
        }
    }

    /// Local planes `[from, from + count)` of every component, one after the other.
    fn pack(&self, local: &[f64], comps: usize, from: usize, count: usize) -> Vec<f64> {
        let (p, ln) = (self.plane_nodes(), self.local_nodes());
        let mut out = Vec::with_capacity(comps * count * p);
        for c in 0..comps {
            out.extend_from_slice(&local[c * ln + from * p..c * ln + (from + count) * p]);
        }
        out
    }

    /// Add (or copy) a packed message into local planes `[at, at + count)`.
    fn unpack(
        &self,
        local: &mut [f64],
        comps: usize,
        at: usize,
        count: usize,
        msg: &[f64],
        add: bool,
    ) -> Result<(), SlabError> {
        let (p, ln) = (self.plane_nodes(), self.local_nodes());
        if msg.len() != comps * count * p {
            return Err(SlabError::Comm(CommError::BadLength {
                what: "halo message",
                expected: comps * count * p,
                got: msg.len(),
            }));
        }
        for (c, part) in msg.chunks_exact((count * p).max(1)).take(comps).enumerate() {
            let dst = &mut local[c * ln + at * p..c * ln + (at + count) * p];
            if add {
                dst.iter_mut().zip(part).for_each(|(d, x)| *d += x);
            } else {
                dst.copy_from_slice(part);
            }
        }
        Ok(())
    }
}
