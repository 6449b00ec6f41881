//! Deterministic global reductions: the same bits on every rank.

use approx::assert_relative_eq;
use vpm_distributed::slab::block_start;
use vpm_distributed::{reduce, Communicator, ThreadComm};

use crate::common::Rng;

#[test]
fn reductions_are_bit_identical_on_every_rank_and_match_serial() {
    let n = 1001;
    let mut rng = Rng::new(5);
    let a = rng.vec(n, -1.0, 1.0);
    let b = rng.vec(n, -1.0, 1.0);
    let p = rng.vec(2 * n, -1.0, 1.0);
    let serial_dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let serial_max = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for ranks in 1..=4 {
        let got = ThreadComm::run(ranks, |c| {
            let (lo, hi) = (block_start(n, ranks, c.rank()), block_start(n, ranks, c.rank() + 1));
            let (al, bl, pl) = (&a[lo..hi], &b[lo..hi], &p[2 * lo..2 * hi]);
            let mom: [f64; 2] = reduce::vector_sum(c, pl).unwrap();
            let dots = reduce::dots(c, &[(al, bl), (al, al)]).unwrap();
            [
                reduce::dot(c, al, bl).unwrap(),
                reduce::norm2(c, al).unwrap(),
                reduce::sum_all(c, al).unwrap(),
                reduce::max_abs(c, al).unwrap(),
                reduce::grid_energy(c, al, bl).unwrap(),
                mom[0],
                mom[1],
                dots[0],
                dots[1],
            ]
        })
        .unwrap();
        for (r, v) in got.iter().enumerate() {
            let bits: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
            let bits0: Vec<u64> = got[0].iter().map(|x| x.to_bits()).collect();
            assert_eq!(bits, bits0, "{ranks} ranks: rank {r} differs from rank 0");
        }
        let v = got[0];
        assert_relative_eq!(v[0], serial_dot, max_relative = 1e-13);
        assert_relative_eq!(v[1], a.iter().map(|x| x * x).sum::<f64>().sqrt(), max_relative = 1e-14);
        assert_relative_eq!(v[2], a.iter().sum::<f64>(), max_relative = 1e-12);
        assert_eq!(v[3], serial_max, "max is exact");
        assert_relative_eq!(v[4], 0.5 * serial_dot, max_relative = 1e-13);
        assert_relative_eq!(v[5], p.iter().step_by(2).sum::<f64>(), max_relative = 1e-12);
        assert_eq!(v[7].to_bits(), v[0].to_bits(), "dots and dot agree");
    }
}

/// An iteration stopped by a global residual norm stops at the same step on every rank.
#[test]
fn every_rank_takes_the_same_solver_decision() {
    for ranks in 1..=4 {
        let iters = ThreadComm::run(ranks, |c| {
            let n = 37;
            let (lo, hi) = (block_start(n, ranks, c.rank()), block_start(n, ranks, c.rank() + 1));
            // x <- x / 2 + g: converges to 2 g; stop when the global change is below 1e-10.
            let g: Vec<f64> = (lo..hi).map(|i| (i as f64 * 0.3).sin()).collect();
            let mut x = vec![0.0; hi - lo];
            for it in 1..200 {
                let dx: Vec<f64> = x.iter().zip(&g).map(|(xi, gi)| xi / 2.0 + gi - xi).collect();
                x.iter_mut().zip(&dx).for_each(|(xi, d)| *xi += d);
                if reduce::norm2(c, &dx).unwrap() < 1e-10 {
                    return it;
                }
            }
            0
        })
        .unwrap();
        assert!(iters.iter().all(|&i| i == iters[0] && i > 20), "{ranks} ranks: {iters:?}");
    }
}

#[test]
fn nan_wins_the_max() {
    let got =
        ThreadComm::run(3, |c| reduce::max(c, if c.rank() == 2 { f64::NAN } else { 1.0 }).unwrap()).unwrap();
    assert!(got.iter().all(|x| x.is_nan()));
    let got = ThreadComm::run(2, |c| {
        let mut x = [c.rank() as f64, -(c.rank() as f64)];
        c.all_reduce_max(&mut x).unwrap();
        x
    })
    .unwrap();
    assert_eq!(got, vec![[1.0, 0.0], [1.0, 0.0]]);
}

/// The exact sum is one number for any split of the values: bit for bit on 1–4 ranks, on
/// values spread over 60 orders of magnitude with cancellation.
#[test]
fn exact_sum_is_the_same_bits_on_any_rank_count() {
    let mut rng = Rng::new(17);
    let n = 2000;
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let m = 2.0 * rng.uniform() - 1.0;
            let e = (60.0 * rng.uniform()) as i32 - 30;
            m * 10f64.powi(e) * if i % 7 == 0 { -1.0 } else { 1.0 }
        })
        .collect();
    let serial = reduce::sum_exact(&vpm_distributed::SelfComm, &x).unwrap();
    for ranks in 1..=4 {
        let got = ThreadComm::run(ranks, |c| {
            let (lo, hi) = (block_start(n, ranks, c.rank()), block_start(n, ranks, c.rank() + 1));
            // Reverse each rank's part too: the order must not matter.
            let mine: Vec<f64> = x[lo..hi].iter().rev().copied().collect();
            reduce::sum_exact(c, &mine).unwrap()
        })
        .unwrap();
        assert!(got.iter().all(|g| g.to_bits() == serial.to_bits()), "{ranks} ranks: {got:?} vs {serial}");
    }
    // Cancellation a plain sum gets wrong, and a tie rounded to even.
    let c = vpm_distributed::SelfComm;
    assert_eq!(reduce::sum_exact(&c, &[1e16, 1.0, -1e16]).unwrap(), 1.0);
    assert_eq!(reduce::sum_exact(&c, &[1.0, 1e100, 1.0, -1e100]).unwrap(), 2.0);
    assert_eq!(reduce::sum_exact(&c, &[1.0, 2f64.powi(-53), 2f64.powi(-105)]).unwrap(), 1.0 + f64::EPSILON);
    assert_eq!(reduce::sum_exact(&c, &[1.0, 2f64.powi(-53)]).unwrap(), 1.0, "a tie rounds to even");
    assert_eq!(reduce::sum_exact(&c, &[]).unwrap(), 0.0);
    assert!(reduce::sum_exact(&c, &[1.0, f64::NAN]).unwrap().is_nan());
    assert_eq!(reduce::sum_exact(&c, &[1.0, f64::INFINITY]).unwrap(), f64::INFINITY);
}
