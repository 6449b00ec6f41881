//! Shared test helpers: a small deterministic generator and comparisons.

use vpm::grid::Grid;
use vpm_distributed::{Halo, Slab};

/// xorshift64*: uniform numbers in [0, 1), the same on every run.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| lo + (hi - lo) * self.uniform()).collect()
    }
}

/// `max |a - b| / max |b|`.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Uniform positions in the box of `grid` (`n D`).
pub fn positions<const D: usize>(rng: &mut Rng, grid: &Grid<D>, n: usize) -> Vec<f64> {
    let len = grid.length();
    (0..n * D).map(|i| len[i % D] * rng.uniform()).collect()
}

/// The whole-grid field (component-major, `comps` components) from every rank's owned parts
/// (per rank: component-major owned nodes), blocks being consecutive in rank order.
pub fn assemble(parts: &[Vec<f64>], comps: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for c in 0..comps {
        for p in parts {
            let n = p.len() / comps;
            out.extend_from_slice(&p[c * n..(c + 1) * n]);
        }
    }
    out
}

/// The slab of `rank` of `ranks`, panicking in a test on a refused decomposition.
pub fn slab<const D: usize>(grid: &Grid<D>, ranks: usize, rank: usize, halo: Halo) -> Slab<D> {
    Slab::new(grid.clone(), ranks, rank, halo).expect("valid decomposition")
}
