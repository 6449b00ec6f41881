//! The message-passing interface every distributed pass is written against.
//!
//! A [`Communicator`] is one rank of a group of `size` ranks that run the same program
//! (SPMD). The passes need four primitives — a personalized all-to-all of `f64` buffers of
//! any lengths ([`Communicator::all_to_all_v`]), a paired send/receive with a neighbour
//! ([`Communicator::sendrecv`]), a barrier, and an abort that ends every rank — and two
//! reductions derived from them. The derived reductions are *deterministic*: every rank
//! receives every rank's contribution and adds them in rank order `0, 1, …, size-1`, so all
//! ranks hold the same bits and take the same solver decisions (an MPI library's own
//! `MPI_Allreduce` does not promise that).
//!
//! Implementations: [`SelfComm`] (one rank, every call a copy), [`ThreadComm`](crate::ThreadComm)
//! (ranks on threads of one process, for tests) and, with the `mpi` feature,
//! `MpiComm` over MPI.
//!
//! Messages between one pair of ranks arrive in the order they were sent, and every rank
//! calls the collectives in the same order (as MPI requires).

use std::fmt;

/// Why a communication failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum CommError {
    /// A rank called [`Communicator::abort`]: every other rank's next receive fails with it.
    Aborted { rank: usize, message: String },
    /// A rank ended (returned or failed) while another still waited for its message.
    Disconnected { rank: usize },
    /// No message came from `rank` within the communicator's timeout (a deadlock or a rank
    /// stuck elsewhere).
    Timeout { rank: usize, seconds: u64 },
    /// A rank outside `0..size` was named.
    BadRank { rank: usize, size: usize },
    /// A call was given the wrong number of buffers or values.
    BadLength { what: &'static str, expected: usize, got: usize },
    /// A rank's thread panicked ([`ThreadComm::run`](crate::ThreadComm::run)).
    Panicked { rank: usize },
    /// The transport itself failed (the MPI library's message).
    Transport(String),
}

impl fmt::Display for CommError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CommError::Aborted { rank, message } => write!(f, "rank {rank} aborted the job: {message}"),
            CommError::Disconnected { rank } => {
                write!(f, "rank {rank} ended while another rank waited for its message")
            }
            CommError::Timeout { rank, seconds } => {
                write!(f, "no message from rank {rank} within {seconds} s (deadlock or a stuck rank)")
            }
            CommError::BadRank { rank, size } => write!(f, "rank {rank} named, but the job has {size} ranks"),
            CommError::BadLength { what, expected, got } => {
                write!(f, "{what}: expected {expected} values, got {got}")
            }
            CommError::Panicked { rank } => write!(f, "rank {rank} panicked"),
            CommError::Transport(m) => write!(f, "message passing failed: {m}"),
        }
    }
}

impl std::error::Error for CommError {}

/// One rank of a group of ranks running the same program.
pub trait Communicator {
    /// This rank, in `0..size`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Personalized all-to-all: `send[r]` goes to rank `r`; the result's entry `r` is what
    /// rank `r` sent to this one. `send.len()` must be `size`; lengths may differ.
    fn all_to_all_v(&self, send: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CommError>;
    /// Send `send` to rank `dest` and receive what rank `source` sends to this one in the
    /// same call (any lengths; `dest` and `source` may be this rank).
    fn sendrecv(&self, send: &[f64], dest: usize, source: usize) -> Result<Vec<f64>, CommError>;
    /// Wait until every rank has reached the barrier.
    fn barrier(&self) -> Result<(), CommError>;
    /// End the job on every rank with `message` (this rank's typed error). MPI ends every
    /// process at once (`MPI_Abort`, exit status `code`) and never returns; in-process ranks
    /// see [`CommError::Aborted`] at their next receive, and the caller gets that error back
    /// to return.
    fn abort(&self, code: i32, message: &str) -> CommError;

    /// Every rank's `x`, in rank order, on every rank.
    fn all_gather(&self, x: &[f64]) -> Result<Vec<Vec<f64>>, CommError> {
        let send = vec![x.to_vec(); self.size()];
        self.all_to_all_v(&send)
    }
    /// Element-wise sum over the ranks, in place, added in rank order on every rank: the same
    /// bits everywhere.
    fn all_reduce_sum(&self, x: &mut [f64]) -> Result<(), CommError> {
        reduce_in_rank_order(self, x, |acc, v| acc + v)
    }
    /// Element-wise maximum over the ranks, in place (NaN wins, so a NaN residual on one rank
    /// is seen by all).
    fn all_reduce_max(&self, x: &mut [f64]) -> Result<(), CommError> {
        reduce_in_rank_order(self, x, |acc, v| if acc.is_nan() || v.is_nan() { f64::NAN } else { acc.max(v) })
    }
}

/// Gather `x` from every rank and fold the contributions in rank order into `x`.
fn reduce_in_rank_order<C: Communicator + ?Sized>(
    comm: &C,
    x: &mut [f64],
    op: impl Fn(f64, f64) -> f64,
) -> Result<(), CommError> {
    let all = comm.all_gather(x)?;
    if let Some(part) = all.iter().find(|p| p.len() != x.len()) {
        return Err(CommError::BadLength {
            what: "all_reduce (a rank's contribution)",
            expected: x.len(),
            got: part.len(),
        });
    }
    for (i, xi) in x.iter_mut().enumerate() {
        let mut acc = all[0][i];
        for part in &all[1..] {
            acc = op(acc, part[i]);
        }
        *xi = acc;
    }
    Ok(())
}

/// The one-rank communicator: every exchange is a copy to itself.
#[derive(Clone, Copy, Debug, Default)]
pub struct SelfComm;

impl Communicator for SelfComm {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_to_all_v(&self, send: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CommError> {
        if send.len() != 1 {
            return Err(CommError::BadLength { what: "all_to_all_v buffers", expected: 1, got: send.len() });
        }
        Ok(send.to_vec())
    }
    fn sendrecv(&self, send: &[f64], dest: usize, source: usize) -> Result<Vec<f64>, CommError> {
        for r in [dest, source] {
            if r != 0 {
                return Err(CommError::BadRank { rank: r, size: 1 });
            }
        }
        Ok(send.to_vec())
    }
    fn barrier(&self) -> Result<(), CommError> {
        Ok(())
    }
    fn abort(&self, _code: i32, message: &str) -> CommError {
        CommError::Aborted { rank: 0, message: message.to_string() }
    }
}
