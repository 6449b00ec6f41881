//! The communicators themselves: exchanges, errors, abort.

use vpm_distributed::{CommError, Communicator, SelfComm, ThreadComm};

#[test]
fn all_to_all_v_delivers_every_buffer_to_its_rank() {
    for n in 1..=4 {
        let got = ThreadComm::run(n, |c| {
            // Rank r sends to rank q a buffer of q + 1 values 100 r + q.
            let send: Vec<Vec<f64>> = (0..n).map(|q| vec![(100 * c.rank() + q) as f64; q + 1]).collect();
            c.all_to_all_v(&send).unwrap()
        })
        .unwrap();
        for (q, recv) in got.iter().enumerate() {
            for (r, buf) in recv.iter().enumerate() {
                assert_eq!(buf, &vec![(100 * r + q) as f64; q + 1], "{n} ranks: {r} -> {q}");
            }
        }
    }
}

#[test]
fn sendrecv_passes_around_the_ring_and_barrier_returns() {
    for n in 1..=4 {
        let got = ThreadComm::run(n, |c| {
            let (r, s) = (c.rank(), c.size());
            c.barrier().unwrap();
            c.sendrecv(&[r as f64], (r + 1) % s, (r + s - 1) % s).unwrap()
        })
        .unwrap();
        for (r, v) in got.iter().enumerate() {
            assert_eq!(v, &vec![((r + n - 1) % n) as f64]);
        }
    }
}

#[test]
fn self_comm_copies_and_refuses_other_ranks() {
    let c = SelfComm;
    assert_eq!(c.all_to_all_v(&[vec![1.0, 2.0]]).unwrap(), vec![vec![1.0, 2.0]]);
    assert_eq!(c.sendrecv(&[3.0], 0, 0).unwrap(), vec![3.0]);
    assert_eq!(c.sendrecv(&[3.0], 1, 0), Err(CommError::BadRank { rank: 1, size: 1 }));
    let mut x = [1.5, -2.0];
    c.all_reduce_max(&mut x).unwrap();
    assert_eq!(x, [1.5, -2.0]);
    assert!(matches!(
        c.all_to_all_v(&[vec![], vec![]]),
        Err(CommError::BadLength { expected: 1, got: 2, .. })
    ));
}

/// A rank that aborts makes every other rank's next collective fail with its message.
#[test]
fn abort_reaches_every_rank() {
    let got = ThreadComm::run(3, |c| {
        if c.rank() == 1 {
            return Err(c.abort(3, "solver not converged at step 7"));
        }
        let mut x = [1.0];
        c.all_reduce_sum(&mut x)
    })
    .unwrap();
    for (r, res) in got.iter().enumerate() {
        match res {
            Err(CommError::Aborted { rank: 1, message }) => {
                assert_eq!(message, "solver not converged at step 7")
            }
            other => panic!("rank {r}: {other:?}"),
        }
    }
}

/// A rank that ends early leaves its peers an error, not a hang.
#[test]
fn an_ended_rank_is_reported_disconnected() {
    let got = ThreadComm::run(2, |c| if c.rank() == 0 { Ok(Vec::new()) } else { c.sendrecv(&[1.0], 0, 0) })
        .unwrap();
    assert_eq!(got[1], Err(CommError::Disconnected { rank: 0 }));
    assert!(ThreadComm::run(0, |_| ()).is_err());
}

/// The checks the MPI example runs, here over in-process ranks.
#[test]
fn selftest_passes_on_1_to_4_thread_ranks() {
    for n in 1..=4 {
        let got = ThreadComm::run(n, vpm_distributed::selftest::run_all).unwrap();
        for (r, res) in got.iter().enumerate() {
            let lines = res.as_ref().unwrap_or_else(|e| panic!("{n} ranks, rank {r}: {e}"));
            assert_eq!(lines.len(), 9);
            assert_eq!(lines, got[0].as_ref().unwrap(), "ranks disagree");
        }
    }
}

/// A rank that dies (panics) mid-run: the others get an error instead of hanging, and the
/// run reports the dead rank.
#[test]
fn a_panicking_rank_ends_the_run_with_an_error() {
    let got = ThreadComm::run(3, |c| {
        if c.rank() == 1 {
            panic!("rank 1 dies (expected in this test)");
        }
        c.barrier()
    });
    assert_eq!(got.err(), Some(CommError::Panicked { rank: 1 }));
}
