//! This machine's limits, against which the particle passes are measured (BENCHMARKS §2):
//!
//! - **peak f64 arithmetic**: 12 independent 4-lane accumulators per thread (`wide::f64x4`,
//!   the width the kernels use), each step `acc = acc·a + b`, once as a fused multiply–add
//!   and once as a separate multiply and add (the kernels' form: FMA would change their
//!   bits), counted as 2 flops per lane;
//! - **memory bandwidth**: the STREAM triad `a = b + s·c` and a read-only sum on arrays of
//!   2²⁴ f64 (128 MiB each, far beyond the caches), counted as STREAM counts (24 and 8 bytes
//!   per element, no write-allocate traffic);
//!
//! each on one thread and on every thread of rayon's pool, median of `REPS` runs.
//!
//! `cargo run --release --example machine_limits [-- REPS]`

use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;
use wide::f64x4;

const ACC: usize = 12;
const FLOP_STEPS: usize = 20_000_000;
const STREAM_LEN: usize = 1 << 24;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds for `FLOP_STEPS` steps of `ACC` accumulators on one thread.
fn arithmetic(fused: bool) -> f64 {
    let a = f64x4::splat(black_box(0.999_999_9));
    let b = f64x4::splat(black_box(1e-7));
    let mut acc = [f64x4::splat(1.0); ACC];
    for (k, x) in acc.iter_mut().enumerate() {
        *x = f64x4::splat(1.0 + k as f64);
    }
    let t = Instant::now();
    for _ in 0..FLOP_STEPS {
        for x in &mut acc {
            *x = if fused { x.mul_add(a, b) } else { *x * a + b };
        }
    }
    let s = t.elapsed().as_secs_f64();
    black_box(acc);
    s
}

/// GFLOP/s of `threads` threads running [`arithmetic`] at once.
fn gflops(threads: usize, fused: bool) -> f64 {
    let t = Instant::now();
    if threads == 1 {
        black_box(arithmetic(fused));
    } else {
        // Once on every thread of the pool, at the same time.
        black_box(rayon::broadcast(|_| arithmetic(fused)));
    }
    let flops = (threads * FLOP_STEPS * ACC * 4 * 2) as f64;
    flops / t.elapsed().as_secs_f64() / 1e9
}

/// GB/s of the triad and of the read-only sum, with the work split into `threads` parts.
fn bandwidth(threads: usize, a: &mut [f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    let part = a.len().div_ceil(threads);
    let s = black_box(3.0);
    let t = Instant::now();
    a.par_chunks_mut(part).zip(b.par_chunks(part)).zip(c.par_chunks(part)).for_each(|((a, b), c)| {
        for ((x, &y), &z) in a.iter_mut().zip(b).zip(c) {
            *x = y + s * z;
        }
    });
    let triad = (3 * 8 * a.len()) as f64 / t.elapsed().as_secs_f64() / 1e9;
    let t = Instant::now();
    let sum: f64 = b
        .par_chunks(part)
        .map(|b| {
            // Four partial sums so the adds are not one latency-bound chain.
            let mut s = [0.0; 4];
            for q in b.chunks_exact(4) {
                for k in 0..4 {
                    s[k] += q[k];
                }
            }
            s.iter().sum::<f64>()
        })
        .sum();
    let read = (8 * b.len()) as f64 / t.elapsed().as_secs_f64() / 1e9;
    black_box(sum);
    (triad, read)
}

fn main() {
    let reps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5).max(1);
    let all = rayon::current_num_threads();
    println!("threads available: {all}; median of {reps} runs");
    let mut a = vec![0.0; STREAM_LEN];
    let b: Vec<f64> = (0..STREAM_LEN).map(|i| i as f64).collect();
    let c: Vec<f64> = (0..STREAM_LEN).map(|i| 1.0 / (1.0 + i as f64)).collect();
    let mut counts = vec![1];
    if all > 1 {
        counts.push(all);
    }
    for &threads in &counts {
        let fma = median((0..reps).map(|_| gflops(threads, true)).collect());
        let mul_add = median((0..reps).map(|_| gflops(threads, false)).collect());
        let runs: Vec<(f64, f64)> = (0..reps).map(|_| bandwidth(threads, &mut a, &b, &c)).collect();
        let triad = median(runs.iter().map(|r| r.0).collect());
        let read = median(runs.iter().map(|r| r.1).collect());
        println!(
            "{threads} thread(s): f64x4 FMA {fma:.1} GFLOP/s, f64x4 mul+add {mul_add:.1} GFLOP/s, \
             triad {triad:.1} GB/s, read {read:.1} GB/s"
        );
    }
}
