//! Passive points moved by a frozen grid velocity in one pass: for the particles `idx`
//! (ascending) $Q'_\beta = Q_\beta + \tau\,\[u\]^P(Q_\beta)$, reading `q` and writing `q_next`
//! only. The stencils are computed on the fly ([`LANES`](crate::basis::LANES) points at a
//! time from a small batch of copied positions that stays in L1), so a tracer streams its
//! position in and out once: 32 bytes in 2D, against 112 when the points and their
//! velocities went through buffers (a million tracers: ≈ 80 MB less memory traffic per step).

use rayon::prelude::*;

use super::kernels::gather_one;
use super::locate::{for_stencils, Locator};
use crate::basis::Basis1d;

/// Particles of `q_next` per rayon task.
const PAR: usize = 4096;
/// Points per batch of copied positions.
const BATCH: usize = 256;

/// `pu`: the velocity on the padded grid (`len` nodes per component, `strides`).
#[allow(clippy::too_many_arguments)]
pub(super) fn advect_points<const D: usize, K: Basis1d>(
    geo: &Locator<D>,
    (pu, len, strides): (&[f64], usize, &[usize; D]),
    tau: f64,
    idx: &[u32],
    q: &[f64],
    q_next: &mut [f64],
) {
    q_next.par_chunks_mut(D * PAR).enumerate().for_each(|(c, qn)| {
        let (lo, hi) = (c * PAR, c * PAR + qn.len() / D);
        let (from, to) = (crate::stage::range_start(idx, lo), crate::stage::range_start(idx, hi));
        if from == to {
            return;
        }
        let mut pts = vec![0.0; BATCH.min(to - from) * D];
        for part in idx[from..to].chunks(BATCH) {
            for (x, beta) in pts.chunks_exact_mut(D).zip(part.iter().map(|&b| b as usize)) {
                x.copy_from_slice(&q[beta * D..beta * D + D]);
            }
            for_stencils::<D, K, false>(geo, &pts[..part.len() * D], 0, |i, s| {
                let (v, _) = gather_one::<D, true, false>(pu, len, s, K::WIDTH, strides);
                let beta = part[i] as usize;
                let l = beta - lo;
                for a in 0..D {
                    qn[l * D + a] = q[beta * D + a] + tau * v[a];
                }
            });
        }
    });
}
