//! In-process ranks: `n` threads joined by channels, so that the decomposition is tested by
//! `cargo test` on a machine without MPI.
//!
//! Every ordered pair of ranks `(i, j)` has its own unbounded FIFO channel, so sends never
//! block and messages between a pair arrive in the order they were sent — the matching rule
//! MPI gives to messages of one tag. A receive waits at most [`ThreadComm::TIMEOUT`], so a
//! deadlock in a test fails it instead of hanging it. A rank that returns drops its senders:
//! a peer still waiting for it gets [`CommError::Disconnected`]; [`Communicator::abort`]
//! sends an abort message to every other rank, whose next receive from it fails with
//! [`CommError::Aborted`].

use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::time::Duration;

use crate::comm::{CommError, Communicator};

/// What travels between two in-process ranks.
enum Message {
    Data(Vec<f64>),
    Abort(String),
}

/// One of `n` ranks on threads of this process ([`ThreadComm::run`]).
pub struct ThreadComm {
    rank: usize,
    size: usize,
    /// `to[j]`: the channel from this rank to rank `j`.
    to: Vec<Sender<Message>>,
    /// `from[j]`: the channel from rank `j` to this rank.
    from: Vec<Receiver<Message>>,
}

impl ThreadComm {
    /// Longest wait for one message.
    pub const TIMEOUT: Duration = Duration::from_secs(60);

    /// Run `f` on `n` ranks, each on its own thread with its own communicator, and return
    /// every rank's result in rank order. `n = 0` is refused as [`CommError::BadRank`]; a
    /// rank that panics gives [`CommError::Panicked`] (the others then see it disconnected).
    pub fn run<T, F>(n: usize, f: F) -> Result<Vec<T>, CommError>
    where
        T: Send,
        F: Fn(&ThreadComm) -> T + Sync,
    {
        if n == 0 {
            return Err(CommError::BadRank { rank: 0, size: 0 });
        }
        // senders[i][j] / receivers[j][i]: the channel i → j.
        let mut senders: Vec<Vec<Sender<Message>>> = (0..n).map(|_| Vec::with_capacity(n)).collect();
        let mut receivers: Vec<Vec<Option<Receiver<Message>>>> =
            (0..n).map(|_| (0..n).map(|_| None).collect()).collect();
        for (i, row) in senders.iter_mut().enumerate() {
            for recv_row in receivers.iter_mut() {
                let (tx, rx) = channel();
                row.push(tx);
                recv_row[i] = Some(rx);
            }
        }
        let comms: Vec<ThreadComm> = senders
            .into_iter()
            .zip(receivers)
            .enumerate()
            .map(|(rank, (to, from))| ThreadComm {
                rank,
                size: n,
                to,
                from: from.into_iter().flatten().collect(),
            })
            .collect();
        let f = &f;
        std::thread::scope(|s| {
            let handles: Vec<_> = comms.into_iter().map(|comm| s.spawn(move || f(&comm))).collect();
            handles
                .into_iter()
                .enumerate()
                .map(|(rank, h)| h.join().map_err(|_| CommError::Panicked { rank }))
                .collect()
        })
    }

    fn check_rank(&self, r: usize) -> Result<(), CommError> {
        if r < self.size {
            Ok(())
        } else {
            Err(CommError::BadRank { rank: r, size: self.size })
        }
    }

    /// Queue `data` for `dest`. A destination that has ended drops it (like a message to a
    /// dead process): this rank learns of the end at its next receive from it, which first
    /// yields what that rank sent before it ended (an abort message, say).
    fn send(&self, dest: usize, data: Vec<f64>) {
        let _ = self.to[dest].send(Message::Data(data));
    }

    fn recv(&self, source: usize) -> Result<Vec<f64>, CommError> {
        match self.from[source].recv_timeout(Self::TIMEOUT) {
            Ok(Message::Data(d)) => Ok(d),
            Ok(Message::Abort(message)) => Err(CommError::Aborted { rank: source, message }),
            Err(RecvTimeoutError::Timeout) => {
                Err(CommError::Timeout { rank: source, seconds: Self::TIMEOUT.as_secs() })
            }
            Err(RecvTimeoutError::Disconnected) => Err(CommError::Disconnected { rank: source }),
        }
    }
}

impl Communicator for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn all_to_all_v(&self, send: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CommError> {
        if send.len() != self.size {
            return Err(CommError::BadLength {
                what: "all_to_all_v buffers",
                expected: self.size,
                got: send.len(),
            });
        }
        for (dest, buf) in send.iter().enumerate() {
            self.send(dest, buf.clone());
        }
        (0..self.size).map(|source| self.recv(source)).collect()
    }
    fn sendrecv(&self, send: &[f64], dest: usize, source: usize) -> Result<Vec<f64>, CommError> {
        self.check_rank(dest)?;
        self.check_rank(source)?;
        self.send(dest, send.to_vec());
        self.recv(source)
    }
    fn barrier(&self) -> Result<(), CommError> {
        self.all_to_all_v(&vec![Vec::new(); self.size]).map(|_| ())
    }
    fn abort(&self, _code: i32, message: &str) -> CommError {
        for (r, tx) in self.to.iter().enumerate() {
            if r != self.rank {
                // A rank that has already ended needs no message.
                let _ = tx.send(Message::Abort(message.to_string()));
            }
        }
        CommError::Aborted { rank: self.rank, message: message.to_string() }
    }
}
