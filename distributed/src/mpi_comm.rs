//! [`Communicator`] over MPI (the `mpi` feature, the `mpi` crate 0.8 on the system's
//! OpenMPI or MPICH).
//!
//! `MPI_COMM_WORLD` with the deterministic reductions of [`Communicator`] (every rank adds
//! the gathered contributions in rank order). [`Communicator::all_to_all_v`] exchanges the
//! counts with `MPI_Alltoall` and the data with `MPI_Alltoallv` (a rank's part for itself is
//! a copy, outside MPI); [`Communicator::sendrecv`]
//! exchanges the length, then the data, with `MPI_Sendrecv`. MPI's default error handler ends
//! the job on a transport failure; [`Communicator::abort`] prints the rank's message and calls
//! `MPI_Abort`, which ends every rank.

use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
// MPI's own communicator trait, beside ours of the same name.
use mpi::topology::Communicator as _;
use mpi::Count;

use crate::comm::{CommError, Communicator};

/// One rank of `MPI_COMM_WORLD`; MPI is finalized when it is dropped.
pub struct MpiComm {
    world: SimpleCommunicator,
    _universe: Universe,
}

impl MpiComm {
    /// Initialize MPI (once per process).
    pub fn init() -> Result<Self, CommError> {
        let universe = mpi::initialize()
            .ok_or_else(|| CommError::Transport("MPI was already initialized".to_string()))?;
        let world = universe.world();
        Ok(Self { world, _universe: universe })
    }
}

/// Lengths as MPI counts (refusing ones past `i32::MAX`).
fn counts(lens: impl Iterator<Item = usize>) -> Result<Vec<Count>, CommError> {
    lens.map(|n| {
        Count::try_from(n).map_err(|_| CommError::BadLength {
            what: "MPI message",
            expected: Count::MAX as usize,
            got: n,
        })
    })
    .collect()
}

/// Exclusive prefix sums of `c` (displacements).
fn displacements(c: &[Count]) -> Vec<Count> {
    c.iter()
        .scan(0, |acc, &x| {
            let d = *acc;
            *acc += x;
            Some(d)
        })
        .collect()
}

impl Communicator for MpiComm {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }
    fn size(&self) -> usize {
        self.world.size() as usize
    }
    fn all_to_all_v(&self, send: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CommError> {
        let size = self.size();
        if send.len() != size {
            return Err(CommError::BadLength {
                what: "all_to_all_v buffers",
                expected: size,
                got: send.len(),
            });
        }
        // The part for this rank itself is copied here, not sent through MPI.
        let me = self.rank();
        let send_counts = counts(send.iter().enumerate().map(|(r, b)| if r == me { 0 } else { b.len() }))?;
        let mut recv_counts = vec![0 as Count; size];
        self.world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let (sd, rd) = (displacements(&send_counts), displacements(&recv_counts));
        let flat: Vec<f64> =
            send.iter().enumerate().filter(|&(r, _)| r != me).flat_map(|(_, b)| b.iter().copied()).collect();
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut recv = vec![0.0; total];
        {
            let sp = Partition::new(&flat[..], &send_counts[..], &sd[..]);
            let mut rp = PartitionMut::new(&mut recv[..], &recv_counts[..], &rd[..]);
            self.world.all_to_all_varcount_into(&sp, &mut rp);
        }
        Ok(rd
            .iter()
            .zip(&recv_counts)
            .enumerate()
            .map(
                |(r, (&d, &c))| {
                    if r == me {
                        send[me].clone()
                    } else {
                        recv[d as usize..(d + c) as usize].to_vec()
                    }
                },
            )
            .collect())
    }
    fn sendrecv(&self, send: &[f64], dest: usize, source: usize) -> Result<Vec<f64>, CommError> {
        let size = self.size();
        for r in [dest, source] {
            if r >= size {
                return Err(CommError::BadRank { rank: r, size });
            }
        }
        if dest == self.rank() && source == dest {
            return Ok(send.to_vec());
        }
        let (to, from) = (self.world.process_at_rank(dest as i32), self.world.process_at_rank(source as i32));
        let n = counts(std::iter::once(send.len()))?[0];
        let (m, _): (Count, _) = mpi::point_to_point::send_receive(&n, &to, &from);
        let mut buf = vec![0.0; m as usize];
        mpi::point_to_point::send_receive_into(send, &to, &mut buf[..], &from);
        Ok(buf)
    }
    fn barrier(&self) -> Result<(), CommError> {
        self.world.barrier();
        Ok(())
    }
    fn abort(&self, code: i32, message: &str) -> CommError {
        eprintln!("rank {} of {}: {message}", self.rank(), self.size());
        self.world.abort(code)
    }
}
