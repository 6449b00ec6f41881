//! The near sums of a 1D exponential kernel in $O(n)$: prefix sums of moments over particles
//! sorted within their weight cells, instead of a table of pairs.
//!
//! Where $G(d) = \sum_m c_m e^{-\kappa_m |d|}$ (the periodic H¹ kernel has two terms),
//! every part of $\delta K(x, y) = S(|x-y|)\,(G(x-y) - K_h(x,y))$ is, for $y$ in one cell
//! and on one side of $x$, a sum of products of a function of $x$ and a function of $y$.
//! Particles are bucketed by the base node of their weights (all of a bucket's $y$ share
//! $v = y/h - \text{base} \in [v_0, v_0 + 1)$) and sorted by $v$ within it. For particle $a$
//! at $x = h(\text{base}_a + v_a)$ and the bucket $o$ cells away, $d/h = \xi - v$ with
//! $\xi = v_a - o$, and the bucket's particles fall in five contiguous runs: the switch
//! ($r_1 \le |d| < r_c$) and the flat part ($0 < |d| < r_1$) on each side, and $d = 0$.
//! On each run
//! - the switch is a quintic in $v$: $S = \sum_k \sigma_k v^k$ (a Taylor shift of
//!   $1 - 10t^3 + 15t^4 - 6t^5$ to $t_0 = (\pm\xi - r_1)/(r_c - r_1)$), $\partial_r S$ its
//!   derivative;
//! - the exact kernel factors, $e^{-\kappa|d|} = e^{\mp\kappa h\xi}\,e^{\pm\kappa h v}$ (upper
//!   signs left of $x$), and $G(0)$ at $d = 0$ (its gradient there taken as 0, as in the
//!   pair table);
//! - the mesh kernel is $K_h(x, y) = \sum_r w_r(y)\,W_x(\text{base}_y + r)$, with
//!   $W_x(l) = \sum_k \psi_k(x)\,g_{k-l}$ the mesh velocity of a unit momentum at $x$.
//!
//! So the run's sum needs the moments $\sum_b P_b$, $\sum_b v_b^k e^{\rho v_b} P_b$ and
//! $\sum_b v_b^k w_r(y_b) P_b$ ($k \le 5$) over the run: differences of prefix sums along the
//! bucket. A particle costs a bounded amount of work whatever the number of its neighbours
//! (the peakons gather hundreds within the cutoff). Each result is summed in a fixed order,
//! so it does not depend on the thread count; it equals the pair table's to round-off.
//!
//! With the mesh part (the pair form) the runs are found by one sweep per bucket (`runs.rs`);
//! without it (the grid form, $\delta K = S\,G$) each particle's runs are found by bisection
//! into slots of fixed size, with the switch polynomials and the exponential factors folded
//! into two coefficient vectors per run (`exact.rs`).

use std::sync::Mutex;

use rayon::prelude::*;

use super::kernel::Switch;
use crate::basis::{Weights1d, MAX_WIDTH};
use runs::{Kind, Poly, Run};

mod exact;
mod runs;

/// Powers $v^0 \dots v^5$ (the quintic switch).
const POW: usize = 6;
/// The most moments per particle a row may hold.
const MAX_ROW: usize = 64;
/// Particles per task of the parallel loops over particles.
const TASK: usize = 64;

/// The sorted buckets, the moments' position factors and the mesh windows at one set of
/// positions, and the kernel's constants.
#[derive(Debug)]
pub(crate) struct LineSums {
    /// $(c_m, \kappa_m)$.
    terms: Vec<(f64, f64)>,
    /// The moments' rates $\rho$ (of $e^{\rho v}$): per term, $\kappa_m h$ (left) then
    /// $-\kappa_m h$ (right).
    rates: Vec<f64>,
    g0: f64,
    h: f64,
    /// The switch's radii in cells.
    r1: f64,
    rc: f64,
    /// The cutoff in cells, rounded up (the crowding's window).
    reach: usize,
    cells: usize,
    width: usize,
    /// Whether $\delta K$ has the mesh kernel's part $-S K_h$ ([`super::NearForm::Pair`]);
    /// without it ([`super::NearForm::Grid`]) the sums are the exact $S\,G$ alone.
    mesh: bool,
    /// Cells per bucket $B$ (1 with the mesh part; else the largest divisor of the cells not
    /// above the switch's width, so that few buckets span the switch).
    bucket: usize,
    /// Buckets, `cells / bucket`.
    buckets: usize,
    /// The cutoff in buckets, rounded up.
    breach: usize,
    /// The centre of a bucket's $y/h - \text{base}$ (so that $v \in [-\tfrac12, \tfrac12)$).
    centre: f64,
    green: Vec<f64>,
    weights: fn(f64) -> Weights1d,
    /// $e^{\pm\kappa_m h B o}$ for the bucket offsets $o = -(R+1)..=R+1$ ($R$ the cutoff in
    /// buckets): `[m][o + R + 1]`.
    shift: Vec<Vec<[f64; 2]>>,
    at: Positions,
    scratch: Mutex<Vec<f64>>,
}

/// What [`LineSums::prepare`] computes from the positions.
#[derive(Debug, Default)]
struct Positions {
    built_at: Vec<f64>,
    /// Scratch kept between preparations (no large allocation per step): the weights, the
    /// buckets and the per-chunk runs.
    weights: Vec<Weights1d>,
    bucket: Vec<usize>,
    fill: Vec<usize>,
    chunks: Vec<runs::ChunkRuns>,
    /// Bucket $\beta$ holds sorted positions `start[β]..start[β + 1]`.
    start: Vec<usize>,
    /// Sorted position → particle.
    order: Vec<usize>,
    /// $v$ in sorted order.
    v: Vec<f64>,
    /// The moments' position factors in sorted order, `row` per particle.
    factors: Vec<f64>,
    /// Per particle (input order): the unwrapped bucket and $v$.
    home: Vec<(i64, f64)>,
    /// Per particle: $e^{-\kappa_m h v_a}$, $e^{\kappa_m h v_a}$ per term.
    own: Vec<f64>,
    /// Per particle: $W_x$ and $\partial_x W_x$ on the window's `span` nodes.
    windows: Vec<f64>,
    /// Per sorted position `i`, `runs[run_start[i]..run_start[i + 1]]`: the runs of the
    /// prefix sums it sees.
    runs: Vec<Run>,
    run_start: Vec<usize>,
    /// Particle → sorted position.
    pos: Vec<usize>,
    /// The switch runs' polynomials.
    polys: Vec<Poly>,
    /// Without the mesh part: every particle's runs and coefficients.
    exact: exact::ExactRuns,
}

impl LineSums {
    /// The sums for $G = \sum_m c_m e^{-\kappa_m|d|}$ (`terms`) with $G(0)$ = `g0`, the
    /// switch `switch` (physical radii), on `cells` cells of width `h` with the lattice
    /// Green's function `green` and a basis of `width` weights. `None` where the grid is
    /// too small for the buckets to be distinct, the rates would overflow, or (without the
    /// mesh part) there are more than four terms.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        terms: Vec<(f64, f64)>,
        g0: f64,
        switch: Switch,
        h: f64,
        green: Vec<f64>,
        weights: fn(f64) -> Weights1d,
        width: usize,
        mesh: bool,
    ) -> Option<Self> {
        let cells = green.len();
        let reach = (switch.rc / h).ceil() as usize;
        let rates: Vec<f64> = terms.iter().flat_map(|&(_, k)| [k * h, -k * h]).collect();
        let row = 1 + rates.len() * POW + if mesh { POW * width } else { 0 };
        let (bucket, breach) = bucket_width(cells, reach, (switch.rc - switch.r1) / h, mesh)?;
        // e^{±κ h v} and e^{±κ h B o} must stay far from overflow.
        let far = (bucket * (breach + 3)) as f64;
        let finite = terms.iter().all(|&(c, k)| c.is_finite() && (k * h * far).abs() < 300.0);
        if row > MAX_ROW || !finite || width > MAX_WIDTH || (!mesh && terms.len() > exact::MAX_TERMS) {
            return None;
        }
        let rr = breach as i64 + 1;
        let hb = h * bucket as f64;
        // y/h − base is x − base(x) on a cell's worth of x; its mean is the bucket's centre.
        let centre =
            (0..10).map(|i| (i as f64 + 0.5) / 10.0).map(|x| x - weights(x).base as f64).sum::<f64>() / 10.0;
        let shift = terms
            .iter()
            .map(|&(_, k)| {
                (-rr..=rr).map(|o| [(k * hb * o as f64).exp(), (-k * hb * o as f64).exp()]).collect()
            })
            .collect();
        Some(Self {
            terms,
            rates,
            g0,
            h,
            r1: switch.r1 / h,
            rc: switch.rc / h,
            reach,
            cells,
            width,
            mesh,
            bucket,
            buckets: cells / bucket,
            breach,
            centre,
            green,
            weights,
            shift,
            at: Positions::default(),
            scratch: Mutex::new(Vec::new()),
        })
    }

    /// Whether the sums were last prepared at `q`.
    pub fn is_built_at(&self, q: &[f64]) -> bool {
        self.at.built_at == q
    }

    /// The mean number of particles within `2R + 1` cells of a particle at positions `q` (an
    /// upper bound of its pairs within the cutoff, from cell counts alone: $O(n)$).
    pub fn crowding(&self, q: &[f64]) -> f64 {
        let cells = self.cells;
        let mut count = vec![0usize; cells];
        for x in q {
            count[((x / self.h).floor() as i64).rem_euclid(cells as i64) as usize] += 1;
        }
        let r = self.reach as i64;
        let mut window: usize = (-r..=r).map(|o| count[o.rem_euclid(cells as i64) as usize]).sum();
        let mut total = 0usize;
        for c in 0..cells {
            total += count[c] * window;
            window += count[(c as i64 + r + 1).rem_euclid(cells as i64) as usize];
            window -= count[(c as i64 - r).rem_euclid(cells as i64) as usize];
        }
        total as f64 / q.len().max(1) as f64
    }

    /// Moments per particle: $\sum P$, $v^k e^{\rho v}$ per rate, $v^k w_r$ (with the mesh part).
    fn row(&self) -> usize {
        1 + self.rates.len() * POW + if self.mesh { POW * self.width } else { 0 }
    }

    fn span(&self) -> usize {
        self.width + 2 * self.reach + 2
    }

    /// Bucket and sort positions `q` and compute everything that depends on them alone
    /// (nothing is done at the positions of the last call).
    pub fn prepare(&mut self, q: &[f64]) {
        if self.at.built_at == q {
            return;
        }
        let n = q.len();
        let h = self.h;
        let mut w = std::mem::take(&mut self.at.weights);
        w.clear();
        w.extend(q.iter().map(|x| (self.weights)(x / h)));
        let at = &mut self.at;
        at.home.clear();
        // v ∈ [−B/2, B/2) about the bucket's centre.
        let (bw, centre) = (self.bucket as i64, self.centre + 0.5 * (self.bucket as f64 - 1.0));
        at.home.extend(q.iter().zip(&w).map(|(x, wt)| {
            let k = wt.base.div_euclid(bw);
            (k, x / h - (k * bw) as f64 - centre)
        }));
        // A stable counting sort by bucket, then by v within each bucket.
        let cells = self.buckets;
        let mut bucket = std::mem::take(&mut at.bucket);
        bucket.clear();
        bucket.extend(at.home.iter().map(|h| h.0.rem_euclid(cells as i64) as usize));
        at.start.clear();
        at.start.resize(cells + 1, 0);
        for &b in &bucket {
            at.start[b + 1] += 1;
        }
        for c in 0..cells {
            at.start[c + 1] += at.start[c];
        }
        let mut fill = std::mem::take(&mut at.fill);
        fill.clear();
        fill.extend_from_slice(&at.start);
        at.order.clear();
        at.order.resize(n, 0);
        for (a, &b) in bucket.iter().enumerate() {
            at.order[fill[b]] = a;
            fill[b] += 1;
        }
        (at.bucket, at.fill) = (bucket, fill);
        let home = &at.home;
        for c in 0..cells {
            at.order[at.start[c]..at.start[c + 1]]
                .sort_unstable_by(|&i, &j| home[i].1.total_cmp(&home[j].1).then(i.cmp(&j)));
        }
        at.v.clear();
        at.v.extend(at.order.iter().map(|&a| home[a].1));
        self.fill_factors(&w);
        self.at.weights = w;
        let at = &mut self.at;
        at.pos.clear();
        at.pos.resize(at.order.len(), 0);
        for (i, &a) in at.order.iter().enumerate() {
            at.pos[a] = i;
        }
        if self.mesh {
            self.fill_runs();
        } else {
            self.fill_exact();
        }
        self.at.built_at.clear();
        self.at.built_at.extend_from_slice(q);
    }

    /// The moments' position factors, the own exponentials and the mesh windows.
    fn fill_factors(&mut self, w: &[Weights1d]) {
        let (row, span, width) = (self.row(), self.span(), self.width);
        let n = w.len();
        let mesh = self.mesh;
        let (rates, terms, green, h) = (&self.rates, &self.terms, &self.green, self.h);
        let (reach, cells) = (self.reach, self.cells);
        let at = &mut self.at;
        at.factors.clear();
        at.factors.resize(n * row, 0.0);
        let (order, v) = (&at.order, &at.v);
        at.factors.par_chunks_mut(row).enumerate().for_each(|(i, f)| {
            let (wt, vi) = (&w[order[i]], v[i]);
            let mut pw = [0.0; POW];
            let mut x = 1.0;
            for p in pw.iter_mut() {
                *p = x;
                x *= vi;
            }
            f[0] = 1.0;
            for (j, rho) in rates.iter().enumerate() {
                let e = (rho * vi).exp();
                for k in 0..POW {
                    f[1 + j * POW + k] = pw[k] * e;
                }
            }
            let m0 = 1 + rates.len() * POW;
            for k in (0..POW).filter(|_| mesh) {
                for r in 0..width {
                    f[m0 + k * width + r] = pw[k] * wt.w[r];
                }
            }
        });
        at.own.clear();
        at.windows.clear();
        if !mesh {
            // The exact-only runs read e^{∓κ h v_a} from the factors.
            return;
        }
        at.own.extend(at.home.iter().flat_map(|&(_, va)| {
            terms.iter().flat_map(move |&(_, k)| [(-k * h * va).exp(), (k * h * va).exp()])
        }));
        // g_{j − span + R + 1} for j = 0..span + width: the lattice Green's function near 0.
        let local: Vec<f64> = (0..span + width)
            .map(|j| green[(j as i64 - span as i64 + reach as i64 + 1).rem_euclid(cells as i64) as usize])
            .collect();
        at.windows.resize(n * 2 * span, 0.0);
        at.windows.par_chunks_mut(2 * span).zip(w).for_each(|(win, wt)| {
            // W_x(base − R − 1 + l) = Σ_r w_r g_{r + R + 1 − l} (translation invariance).
            for l in 0..span {
                let (mut val, mut grad) = (0.0, 0.0);
                for r in 0..width {
                    let g = local[r + span - l];
                    val += wt.w[r] * g;
                    grad += wt.dw[r] / h * g;
                }
                win[l] = val;
                win[span + l] = grad;
            }
        });
    }

    /// Prefix sums of the moments of momenta `p` along every bucket (a zero row first).
    fn prefix(&self, p: &[f64], out: &mut Vec<f64>) {
        let row = self.row();
        let at = &self.at;
        // Every row but each bucket's leading zero row is written below.
        out.resize((p.len() + self.buckets) * row, 0.0);
        let mut chunks: Vec<(usize, &mut [f64])> = Vec::with_capacity(self.buckets);
        let mut rest = out.as_mut_slice();
        for c in 0..self.buckets {
            let len = at.start[c + 1] - at.start[c];
            let (chunk, tail) = rest.split_at_mut((len + 1) * row);
            chunks.push((c, chunk));
            rest = tail;
        }
        chunks.into_par_iter().for_each(|(c, chunk)| {
            chunk[..row].iter_mut().for_each(|x| *x = 0.0);
            for (k, i) in (at.start[c]..at.start[c + 1]).enumerate() {
                let pb = p[at.order[i]];
                let f = &at.factors[i * row..(i + 1) * row];
                let (done, next) = chunk.split_at_mut((k + 1) * row);
                let prev = &done[k * row..];
                for ((n, pr), fi) in next[..row].iter_mut().zip(prev).zip(f) {
                    *n = pr + pb * fi;
                }
            }
        });
    }

    /// Add $\sum_b \delta K_{ab} P_b$ to `v` and $\sum_b P_b\,\partial_1\delta K_{ab}$ to `a`
    /// at the prepared positions.
    pub fn add(&self, p: &[f64], v: Option<&mut [f64]>, a: Option<&mut [f64]>) {
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let prefix = &mut *guard;
        self.prefix(p, prefix);
        let prefix = &*prefix;
        match (v, a) {
            (Some(v), Some(a)) => {
                v.par_iter_mut().zip(a.par_iter_mut()).enumerate().with_min_len(TASK).for_each(
                    |(i, (vi, ai))| {
                        let (x, g) = self.sums::<true, true>(i, prefix);
                        *vi += x;
                        *ai += g;
                    },
                )
            }
            (Some(v), None) => v
                .par_iter_mut()
                .enumerate()
                .with_min_len(TASK)
                .for_each(|(i, vi)| *vi += self.sums::<true, false>(i, prefix).0),
            (None, Some(a)) => a
                .par_iter_mut()
                .enumerate()
                .with_min_len(TASK)
                .for_each(|(i, ai)| *ai += self.sums::<false, true>(i, prefix).1),
            (None, None) => {}
        }
    }

    /// The value (`V`) and the gradient (`G`) sums for particle `a` (input order).
    fn sums<const V: bool, const G: bool>(&self, a: usize, prefix: &[f64]) -> (f64, f64) {
        if self.mesh {
            self.particle(a, prefix)
        } else {
            self.exact_particle::<V, G>(self.at.pos[a], prefix)
        }
    }

    /// $\tfrac12\sum_{a,b} P_a P_b\,\delta K_{ab}$ at the prepared positions.
    pub fn energy(&self, p: &[f64]) -> f64 {
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let prefix = &mut *guard;
        self.prefix(p, prefix);
        let prefix = &*prefix;
        let u: Vec<f64> = (0..p.len())
            .into_par_iter()
            .with_min_len(TASK)
            .map(|i| self.sums::<true, false>(i, prefix).0)
            .collect();
        // Summed in index order (thread-count independent).
        0.5 * p.iter().zip(&u).map(|(a, b)| a * b).sum::<f64>()
    }

    /// Number of ordered pairs within the cutoff (self pairs included).
    pub fn pairs(&self) -> usize {
        if !self.mesh {
            return self.exact_pairs();
        }
        self.at.runs.iter().filter(|r| !matches!(r.kind, Kind::Mesh)).map(|r| r.hi - r.lo).sum()
    }
}

/// Cells per bucket and the cutoff in buckets: one cell with the mesh part, else the largest
/// divisor $B$ of `cells` not above the switch's width `w` (in cells) with at least
/// $2\lceil R/B\rceil + 5$ buckets; `None` where not even one cell per bucket gives that.
fn bucket_width(cells: usize, reach: usize, w: f64, mesh: bool) -> Option<(usize, usize)> {
    let widest = if mesh { 1 } else { (w.floor() as usize).max(1) };
    (1..=widest.min(cells))
        .rev()
        .filter(|b| cells % b == 0)
        .map(|b| (b, reach.div_ceil(b)))
        .find(|&(b, r)| cells / b >= 2 * r + 5)
}
