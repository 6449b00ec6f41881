//! The line sums without the mesh kernel's part (the grid form, [`crate::nearfield::NearForm::Grid`]):
//! $\sum_b S(|d_{ab}|)\,G(d_{ab})\,P_b$ and its gradient, with the runs found per particle and
//! their coefficients folded once per set of positions.
//!
//! For particle $a$ (sorted position $i$, bucket $c$, $v_a$) and the bucket $o$ buckets away,
//! $\xi = v_a - Bo$ and the bucket's sorted $v$ split at $\xi - r_c$, $\xi - r_1$, $\xi$,
//! $\xi + r_1$, $\xi + r_c$ (counts by bisection: a particle needs no other's state, so the
//! preparation is one parallel loop over particles into slots of fixed size). On a switch run
//! on side $s$ ($s = 0$ left of $x$, sign $\varsigma = +1$; $s = 1$ right, $\varsigma = -1$)
//! the contribution of term $m$ is
//! $$u \mathrel{+}= \sum_k \underbrace{f\,\sigma_k}_{\alpha_k}\,\Delta M_{m,s,k},\qquad
//! \partial_x u \mathrel{+}= \sum_k \underbrace{\varsigma f\,(\sigma'_k - \kappa_m\sigma_k)}_{\beta_k}
//! \,\Delta M_{m,s,k},\qquad f = c_m\,e^{\mp\kappa_m h\xi},$$
//! with $\Delta M_{m,s,k}$ the run's difference of the prefix sums of $v^k e^{\pm\kappa_m h v} P$
//! and $\sigma$, $\sigma'$ the switch and its radial derivative as polynomials in $v$
//! ([`switch_poly`](super::runs::switch_poly)); on a flat run ($S = 1$) $u \mathrel{+}= f\,\Delta
//! M_{m,s,0}$, $\partial_x u \mathrel{-}= \varsigma\kappa_m f\,\Delta M_{m,s,0}$; on the run at
//! $d = 0$, $u \mathrel{+}= G(0)\,\Delta M_0$. The $\alpha$, $\beta$ (and the flat runs' pair) are
//! stored per run, so that an application is prefix differences and two dot products of
//! length 6 per switch run; the value and the gradient are taken separately where only one is
//! asked for (the Euler A stage's iterations need the gradient alone).

use rayon::prelude::*;

use super::runs::switch_poly;
use super::{LineSums, POW, TASK};

/// Side value of the run at $d = 0$.
const ZERO_SIDE: usize = 2;
/// The most exponential terms the exact-only sums take ([`LineSums::new`] refuses more).
pub(super) const MAX_TERMS: usize = 4;

/// A switch run of one term: the offsets in the prefix sums of its first moment at the
/// run's two ends, and $\alpha_0\dots\alpha_5$, $\beta_0\dots\beta_5$.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SwitchEntry {
    lo: usize,
    hi: usize,
    c: [f64; 2 * POW],
}

/// A flat run of one term (or the run at $d = 0$): the offsets of its moment at the run's
/// two ends, and the factors of the value and the gradient.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct FlatEntry {
    lo: usize,
    hi: usize,
    value: f64,
    grad: f64,
}

/// Every particle's runs and coefficients (sorted order, fixed slots per particle).
#[derive(Debug, Default)]
pub(super) struct ExactRuns {
    switch: Vec<SwitchEntry>,
    flat: Vec<FlatEntry>,
    /// Per particle: the switch entries and the flat entries in use, and the pairs.
    counts: Vec<[usize; 3]>,
}

/// `#(v ≤ t)` (`inclusive`) or `#(v < t)` for sorted `v`.
fn count(v: &[f64], t: f64, inclusive: bool) -> usize {
    match (v.first(), v.last()) {
        (Some(&first), Some(&last)) if first <= t => {
            if last < t {
                v.len()
            } else if inclusive {
                v.partition_point(|&x| x <= t)
            } else {
                v.partition_point(|&x| x < t)
            }
        }
        _ => 0,
    }
}

impl LineSums {
    /// Entries per particle: (switch, flat with the $d = 0$ one). A run of width $w$ cells
    /// meets at most $\lceil w/B\rceil + 1$ buckets (one more for margin); one entry per term.
    fn exact_caps(&self) -> (usize, usize) {
        let meets = |w: f64| (w / self.bucket as f64).ceil() as usize + 2;
        let nt = self.terms.len();
        (2 * meets(self.rc - self.r1) * nt, (2 * meets(self.r1) + 1) * nt)
    }

    /// Every particle's runs and coefficients at the prepared sort (one parallel loop).
    pub(super) fn fill_exact(&mut self) {
        let n = self.at.order.len();
        let (sw, fl) = self.exact_caps();
        let mut ex = std::mem::take(&mut self.at.exact);
        ex.switch.resize(n * sw, SwitchEntry::default());
        ex.flat.resize(n * fl, FlatEntry::default());
        ex.counts.resize(n, [0; 3]);
        ex.switch
            .par_chunks_mut(sw)
            .zip(ex.flat.par_chunks_mut(fl))
            .zip(ex.counts.par_iter_mut())
            .enumerate()
            .with_min_len(TASK)
            .for_each(|(i, ((switch, flat), counts))| *counts = self.particle_runs(i, switch, flat));
        self.at.exact = ex;
    }

    /// The runs of the particle at sorted position `i` into its slots; returns the entries'
    /// counts and the pairs.
    fn particle_runs(&self, i: usize, switch: &mut [SwitchEntry], flat: &mut [FlatEntry]) -> [usize; 3] {
        let at = &self.at;
        let (c, va) = (at.bucket[at.order[i]], at.v[i]);
        let rr = self.breach as i64 + 1;
        let (r1, rc, bw, w) = (self.r1, self.rc, self.bucket as f64, self.rc - self.r1);
        let scale = 1.0 / (w * self.h);
        let row = self.row();
        // e^{∓κ_m h v_a} are the particle's own moment factors at k = 0 (rates ±κ_m h).
        let own = |m: usize, side: usize| at.factors[i * row + 1 + (2 * m + 1 - side) * POW];
        let (mut nsw, mut nfl, mut pairs) = (0, 0, 0);
        let nb = self.buckets as i64;
        for oi in 0..(2 * rr + 1) as usize {
            // The neighbour bucket, wrapped (|o| ≤ R + 1 < buckets).
            let b = c as i64 + oi as i64 - rr;
            let b = if b < 0 {
                b + nb
            } else if b >= nb {
                b - nb
            } else {
                b
            } as usize;
            let v = &at.v[at.start[b]..at.start[b + 1]];
            let xi = va - bw * (oi as i64 - rr) as f64;
            match (v.first(), v.last()) {
                (Some(&first), Some(&last)) if last > xi - rc && first < xi + rc => {}
                _ => continue,
            }
            let zero = at.start[b] + b;
            let k = [
                count(v, xi - rc, true),
                count(v, xi - r1, true),
                count(v, xi, false),
                count(v, xi, true),
                count(v, xi + r1, false),
                count(v, xi + rc, false),
            ];
            pairs += k[5] - k[0];
            // c_m e^{∓κ_m hξ} per term and side.
            let mut f = [[0.0; 2]; MAX_TERMS];
            for (m, &(cm, _)) in self.terms.iter().enumerate() {
                let shift = &self.shift[m][oi];
                f[m] = [cm * own(m, 0) * shift[0], cm * own(m, 1) * shift[1]];
            }
            // Left: t = (ξ − v − r1)/w; right: t = (v − ξ − r1)/w.
            for (side, lo, hi) in [(0, k[0], k[1]), (1, k[4], k[5])].into_iter().filter(|r| r.1 < r.2) {
                let sgn = if side == 0 { 1.0 } else { -1.0 };
                let (s, ds) = switch_poly((sgn * xi - r1) / w, -sgn / w, scale);
                for (m, &(_, kappa)) in self.terms.iter().enumerate() {
                    let (f, mo) = (f[m][side], 1 + (2 * m + side) * POW);
                    let e = &mut switch[nsw];
                    (e.lo, e.hi) = ((zero + lo) * row + mo, (zero + hi) * row + mo);
                    for j in 0..POW {
                        e.c[j] = f * s[j];
                        e.c[POW + j] = sgn * f * (ds[j] - kappa * s[j]);
                    }
                    nsw += 1;
                }
            }
            let flats = [(0, k[1], k[2]), (1, k[3], k[4]), (ZERO_SIDE, k[2], k[3])];
            for (side, lo, hi) in flats.into_iter().filter(|r| r.1 < r.2) {
                let (lo, hi) = ((zero + lo) * row, (zero + hi) * row);
                if side == ZERO_SIDE {
                    flat[nfl] = FlatEntry { lo, hi, value: self.g0, grad: 0.0 };
                    nfl += 1;
                    continue;
                }
                let sgn = if side == 0 { 1.0 } else { -1.0 };
                for (m, &(_, kappa)) in self.terms.iter().enumerate() {
                    let (f, mo) = (f[m][side], 1 + (2 * m + side) * POW);
                    flat[nfl] = FlatEntry { lo: lo + mo, hi: hi + mo, value: f, grad: -sgn * kappa * f };
                    nfl += 1;
                }
            }
        }
        [nsw, nfl, pairs]
    }

    /// $\sum_b S G_{ab} P_b$ (`V`) and $\sum_b P_b\,\partial_1(S G)_{ab}$ (`G`) for the particle
    /// at sorted position `i`, from the prefix sums `prefix`.
    pub(super) fn exact_particle<const V: bool, const G: bool>(
        &self,
        i: usize,
        prefix: &[f64],
    ) -> (f64, f64) {
        let ex = &self.at.exact;
        let (sw, fl) = self.exact_caps();
        let [nsw, nfl, _] = ex.counts[i];
        let (mut val, mut grad) = (0.0, 0.0);
        for e in &ex.switch[i * sw..i * sw + nsw] {
            let (lo, hi) = (&prefix[e.lo..e.lo + POW], &prefix[e.hi..e.hi + POW]);
            let d: [f64; POW] = std::array::from_fn(|j| hi[j] - lo[j]);
            // Summed in pairs (shorter dependency chains).
            let dot = |c: &[f64]| {
                (c[0] * d[0] + c[1] * d[1]) + (c[2] * d[2] + c[3] * d[3]) + (c[4] * d[4] + c[5] * d[5])
            };
            if V {
                val += dot(&e.c[..POW]);
            }
            if G {
                grad += dot(&e.c[POW..]);
            }
        }
        for e in &ex.flat[i * fl..i * fl + nfl] {
            let d = prefix[e.hi] - prefix[e.lo];
            if V {
                val += e.value * d;
            }
            if G {
                grad += e.grad * d;
            }
        }
        (val, grad)
    }

    /// Number of ordered pairs within the cutoff (self pairs included).
    pub(super) fn exact_pairs(&self) -> usize {
        self.at.exact.counts.iter().map(|c| c[2]).sum()
    }
}
