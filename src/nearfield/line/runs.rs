//! The runs of the line sums: for every particle, the pieces of its neighbour buckets on
//! which $\delta K$ has one form (see the parent module), found once per set of positions,
//! and the contraction of the prefix sums over them.

use rayon::prelude::*;

use super::{LineSums, POW};

/// One run of a bucket's sorted particles as seen from one particle: prefix-sum rows
/// `lo..hi`, the bucket's offset index `oi` $= o + R + 1$, and what lies there.
#[derive(Clone, Copy, Debug)]
pub(super) struct Run {
    pub lo: usize,
    pub hi: usize,
    pub oi: usize,
    pub kind: Kind,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Kind {
    /// In the switch, left (`side` 0) or right (1) of $x$, with $S$ and $\partial_r S$ as
    /// polynomials in $v$ at `polys[poly]`.
    Switch { side: usize, poly: usize },
    /// The exact kernel where $S = 1$, left or right.
    Flat { side: usize },
    /// $d = 0$: $G(0)$.
    Zero,
    /// The mesh kernel where $S = 1$ (both flat runs and $d = 0$ together).
    Mesh,
}

/// One chunk of buckets' runs, switch polynomials and runs per particle.
#[derive(Debug, Default)]
pub(super) struct ChunkRuns {
    runs: Vec<Run>,
    counts: Vec<usize>,
    polys: Vec<Poly>,
}

/// $S$ and $\partial_r S$ along a run, as coefficients of $v^0 \dots v^5$.
pub(super) type Poly = ([f64; POW], [f64; POW]);

/// Coefficients of the switch along a run, $S = \sum_k \sigma_k v^k$ where
/// $t = t_0 + e v$, and of $\partial_r S = \sum_k \sigma'_k v^k$ (`scale` $= 1/(r_c - r_1)$
/// in physical units, so $\partial_r S = $ `scale` $\cdot\, dS/dt$).
pub(super) fn switch_poly(t0: f64, e: f64, scale: f64) -> Poly {
    // The Taylor coefficients S⁽ᵏ⁾(t0)/k! of 1 − 10t³ + 15t⁴ − 6t⁵, in closed form.
    let t = t0;
    let c = [
        1.0 + t * t * t * (-10.0 + t * (15.0 - 6.0 * t)),
        t * t * (-30.0 + t * (60.0 - 30.0 * t)),
        t * (-30.0 + t * (90.0 - 60.0 * t)),
        -10.0 + t * (60.0 - 60.0 * t),
        15.0 - 30.0 * t,
        -6.0,
    ];
    // σ_k = c_k e^k; dS/dv = e dS/dt, so ∂_r S = scale/e · dS/dv: σ'_k = (k + 1) c_{k+1} e^k scale.
    let (mut s, mut ds) = ([0.0; POW], [0.0; POW]);
    let mut ek = 1.0;
    for k in 0..POW {
        s[k] = c[k] * ek;
        if k + 1 < POW {
            ds[k] = (k + 1) as f64 * c[k + 1] * ek * scale;
        }
        ek *= e;
    }
    (s, ds)
}

impl LineSums {
    /// Every particle's runs (they depend on the positions only). Within a bucket the
    /// particles come in increasing $v$, so each split of a neighbour bucket only moves
    /// forward: a sweep, not a search per particle.
    pub(super) fn fill_runs(&mut self) {
        let cells = self.buckets;
        const CHUNK: usize = 32;
        // The chunks' storage is kept from one preparation to the next.
        let mut per = std::mem::take(&mut self.at.chunks);
        per.resize_with(cells.div_ceil(CHUNK), ChunkRuns::default);
        per.par_iter_mut().enumerate().for_each(|(chunk, out)| {
            let ChunkRuns { runs, counts, polys } = out;
            runs.clear();
            counts.clear();
            polys.clear();
            let mut near: Vec<(usize, &[f64], [usize; 6])> = Vec::new();
            for c in chunk * CHUNK..((chunk + 1) * CHUNK).min(cells) {
                self.bucket_runs(c, &mut near, runs, counts, polys);
            }
        });
        let at = &mut self.at;
        at.run_start.clear();
        at.run_start.push(0);
        at.runs.clear();
        at.polys.clear();
        for ChunkRuns { runs, counts, polys } in &per {
            // The chunk's polynomial indices, made global.
            let offset = at.polys.len();
            at.runs.extend(runs.iter().map(|&r| {
                let mut r = r;
                if let Kind::Switch { poly, .. } = &mut r.kind {
                    *poly += offset;
                }
                r
            }));
            at.polys.extend_from_slice(polys);
            let mut last = *at.run_start.last().unwrap_or(&0);
            for c in counts {
                last += c;
                at.run_start.push(last);
            }
        }
        at.chunks = per;
    }

    /// The runs of bucket `c`'s particles, in their sorted order (`near` is scratch).
    fn bucket_runs<'a>(
        &'a self,
        c: usize,
        near: &mut Vec<(usize, &'a [f64], [usize; 6])>,
        runs: &mut Vec<Run>,
        counts: &mut Vec<usize>,
        polys: &mut Vec<Poly>,
    ) {
        let w = self.rc - self.r1;
        let rr = self.breach as i64 + 1;
        let (cells, r1, rc, bw) = (self.buckets, self.r1, self.rc, self.bucket as f64);
        let scale = 1.0 / (w * self.h);
        let at = &self.at;
        near.clear();
        near.extend((-rr..=rr).map(|o| {
            let b = (c as i64 + o).rem_euclid(cells as i64) as usize;
            (at.start[b] + b, &at.v[at.start[b]..at.start[b + 1]], [0; 6])
        }));
        for &va in &at.v[at.start[c]..at.start[c + 1]] {
            let before = runs.len();
            for (oi, (zero, v, k)) in near.iter_mut().enumerate() {
                let xi = va - bw * (oi as i64 - rr) as f64;
                // k[0..6]: #(v ≤ ξ−r_c), #(v ≤ ξ−r_1), #(v < ξ), #(v ≤ ξ), #(v < ξ+r_1), #(v < ξ+r_c).
                let limits = [
                    (xi - rc, true),
                    (xi - r1, true),
                    (xi, false),
                    (xi, true),
                    (xi + r1, false),
                    (xi + rc, false),
                ];
                for (kj, (t, inclusive)) in k.iter_mut().zip(limits) {
                    while *kj < v.len() && (v[*kj] < t || (inclusive && v[*kj] == t)) {
                        *kj += 1;
                    }
                }
                let mut push = |lo: usize, hi: usize, kind: Kind| {
                    if lo < hi {
                        runs.push(Run { lo: *zero + lo, hi: *zero + hi, oi, kind });
                    }
                };
                // Left: t = (ξ − v − r1)/w; right: t = (v − ξ − r1)/w.
                for (side, lo, hi) in [(0, k[0], k[1]), (1, k[4], k[5])] {
                    if lo < hi {
                        let sgn = if side == 0 { 1.0 } else { -1.0 };
                        polys.push(switch_poly((sgn * xi - r1) / w, -sgn / w, scale));
                        let poly = polys.len() - 1;
                        push(lo, hi, Kind::Switch { side, poly });
                    }
                }
                push(k[1], k[2], Kind::Flat { side: 0 });
                push(k[3], k[4], Kind::Flat { side: 1 });
                push(k[2], k[3], Kind::Zero);
                if self.mesh {
                    push(k[1], k[4], Kind::Mesh);
                }
            }
            counts.push(runs.len() - before);
        }
    }

    /// $\sum_b \delta K_{ab} P_b$ and $\sum_b P_b\,\partial_1\delta K_{ab}$ for particle `a`.
    pub(super) fn particle(&self, a: usize, prefix: &[f64]) -> (f64, f64) {
        let row = self.row();
        let (span, width) = (self.span(), self.width);
        let at = &self.at;
        let win = if self.mesh { &at.windows[a * 2 * span..(a + 1) * 2 * span] } else { &[][..] };
        let own = &at.own[a * 2 * self.terms.len()..(a + 1) * 2 * self.terms.len()];
        let mesh0 = 1 + self.rates.len() * POW;
        let (mut val, mut grad) = (0.0, 0.0);
        let i = at.pos[a];
        for run in &at.runs[at.run_start[i]..at.run_start[i + 1]] {
            let (lo, hi) = (&prefix[run.lo * row..][..row], &prefix[run.hi * row..][..row]);
            let d = |j: usize| hi[j] - lo[j];
            let oi = run.oi;
            let (wv, wg) = if self.mesh {
                (&win[oi..oi + width], &win[span + oi..span + oi + width])
            } else {
                (&[][..], &[][..])
            };
            // The exact kernel's factor c_m e^{∓κ_m hξ} per term and side.
            let factor =
                |m: usize, side: usize| self.terms[m].0 * own[2 * m + side] * self.shift[m][oi][side];
            match run.kind {
                Kind::Switch { side, poly } => {
                    let sgn = if side == 0 { 1.0 } else { -1.0 };
                    let (s, ds) = &at.polys[poly];
                    for (m, &(_, kappa)) in self.terms.iter().enumerate() {
                        let mo = 1 + (2 * m + side) * POW;
                        let (mut sv, mut sg) = (0.0, 0.0);
                        for j in 0..POW {
                            let x = d(mo + j);
                            sv += s[j] * x;
                            sg += (ds[j] - kappa * s[j]) * x;
                        }
                        let f = factor(m, side);
                        val += f * sv;
                        grad += sgn * f * sg;
                    }
                    for r in (0..width).filter(|_| self.mesh) {
                        let (mut tv, mut tg) = (0.0, 0.0);
                        for j in 0..POW {
                            let t = d(mesh0 + j * width + r);
                            tv += s[j] * t;
                            tg += ds[j] * t;
                        }
                        val -= wv[r] * tv;
                        grad -= wg[r] * tv + sgn * wv[r] * tg;
                    }
                }
                Kind::Flat { side } => {
                    let sgn = if side == 0 { 1.0 } else { -1.0 };
                    for (m, &(_, kappa)) in self.terms.iter().enumerate() {
                        let f = factor(m, side) * d(1 + (2 * m + side) * POW);
                        val += f;
                        grad -= sgn * kappa * f;
                    }
                }
                Kind::Zero => val += self.g0 * d(0),
                Kind::Mesh => {
                    for r in 0..width {
                        val -= wv[r] * d(mesh0 + r);
                        grad -= wg[r] * d(mesh0 + r);
                    }
                }
            }
        }
        (val, grad)
    }
}
