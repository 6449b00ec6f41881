//! The B-spline VPM distribution: stencils computed once per `locate` ([`LANES`] particles at
//! a time, the weights in SIMD), fused parallel passes; passive positions
//! ([`VpmDistribution::interpolate`]) computed on the fly.

use std::marker::PhantomData;

use rayon::prelude::*;

mod fused;

use super::kernels::{gather_one, visit, visit_hessian, Stencil};
use super::locate::{for_stencils, Block, Locator};
use super::padded::Padded;
use super::VpmDistribution;
use super::{kernels2d, kernels3d};
use crate::basis::{Basis1d, LANES};
use crate::grid::{Grid, GridField};

/// Particles per chunk below which spreading runs in one chunk.
const PARTICLES_PER_CHUNK: usize = 2048;
/// Most scatter chunks. The chunking depends only on the particle count, never on the thread
/// count, so results are bit-identical on any number of threads.
const MAX_CHUNKS: usize = 8;
/// Smallest rayon task in particle loops.
const MIN_TASK: usize = 512;
/// Particles per rayon task in the passes that compute stencils [`LANES`] at a time.
const LANES_TASK: usize = 512;

/// Tensor-product B-spline distribution of basis `K` on a periodic grid.
///
/// `locate` stores, per particle, the first node of its stencil on a padded grid and the
/// 1D weights and derivatives per axis; every later pass only reads them. Spreading runs on
/// per-chunk padded buffers that are then summed in a fixed order and folded periodically,
/// so it is race-free and deterministic.
#[derive(Clone, Debug)]
pub struct BSplineDistribution<const D: usize, K: Basis1d> {
    grid: Grid<D>,
    padded: Padded<D>,
    geo: Locator<D>,
    st: Stencils,
    /// One padded buffer (component-major) per scatter chunk.
    chunks: Vec<Vec<f64>>,
    /// Padded copy of the field being gathered.
    gathered: Vec<f64>,
    /// Padded copy of the scalar field being gathered (`D` components, the first one used:
    /// the others stay zero for the 3D gradient kernel).
    scalar_pad: Vec<f64>,
    _basis: PhantomData<K>,
}

/// Per-particle stencil data of the last `locate`.
#[derive(Clone, Debug, Default)]
struct Stencils {
    n: usize,
    first: Vec<usize>,
    w: Vec<f64>,
    dw: Vec<f64>,
    /// Positions of the last `locate` (for second derivatives, computed on demand).
    q: Vec<f64>,
    /// Per scatter chunk, the padded node range `[lo, hi)` its stencils touch. Particles
    /// stored in spatial order give narrow bands, so zeroing and folding the chunk buffers
    /// cost about one grid in total instead of one grid per chunk.
    bands: Vec<(usize, usize)>,
}

/// A grid with fewer nodes along an axis than the basis is wide.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridTooSmall {
    pub axis: usize,
    pub cells: usize,
    /// The basis' scene name (`"bspline3"`).
    pub basis: &'static str,
    /// Its support width in nodes.
    pub width: usize,
}

impl std::fmt::Display for GridTooSmall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "axis {} has {} cells but basis {} needs at least {} (its support width)",
            self.axis, self.cells, self.basis, self.width
        )
    }
}

impl std::error::Error for GridTooSmall {}

impl<const D: usize, K: Basis1d> BSplineDistribution<D, K> {
    /// A distribution on `grid` with no particles yet.
    ///
    /// # Panics
    /// If the grid is too small for the basis ([`Self::check_grid`]); [`Self::try_new`]
    /// returns that as an error instead.
    pub fn new(grid: Grid<D>) -> Self {
        match Self::try_new(grid) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        }
    }

    /// A distribution on `grid` with no particles yet, or [`GridTooSmall`] if the grid has
    /// fewer nodes along an axis than the basis is wide (the stencil would wrap onto itself).
    pub fn try_new(grid: Grid<D>) -> Result<Self, GridTooSmall> {
        assert!((1..=3).contains(&D), "BSplineDistribution supports 1 to 3 dimensions");
        Self::check_grid(&grid)?;
        let padded = Padded::new(&grid, K::WIDTH);
        Ok(Self {
            geo: Locator::new(&grid, padded.strides),
            grid,
            chunks: Vec::new(),
            gathered: vec![0.0; D * padded.len],
            scalar_pad: Vec::new(),
            padded,
            st: Stencils::default(),
            _basis: PhantomData,
        })
    }

    /// Whether `grid` is large enough for this basis: at least `WIDTH` nodes per axis.
    pub fn check_grid(grid: &Grid<D>) -> Result<(), GridTooSmall> {
        for (axis, &cells) in grid.cells().iter().enumerate() {
            if cells < K::WIDTH {
                return Err(GridTooSmall { axis, cells, basis: K::NAME, width: K::WIDTH });
            }
        }
        Ok(())
    }

    /// `(number of chunks, particles per chunk)`; every chunk is non-empty.
    fn chunking(&self) -> (usize, usize) {
        let n = self.st.n;
        let k = (n / PARTICLES_PER_CHUNK).clamp(1, MAX_CHUNKS);
        let clen = n.div_ceil(k).max(1);
        (n.div_ceil(clen).max(1), clen)
    }

    /// Copy `u` onto the padded grid.
    fn fill_gathered(&mut self, u: &GridField<D>) {
        self.padded.fill(u, &mut self.gathered);
    }

    /// Fold the chunk buffers onto `b` (see [`Padded::fold`]).
    fn reduce_into(&mut self, nchunks: usize, b: &mut GridField<D>) {
        self.padded.fold(&self.chunks[..nchunks], &self.st.bands[..nchunks], b);
    }

    /// At least `nchunks` scatter buffers of at least `comps` padded components each.
    fn ensure_chunks(&mut self, nchunks: usize, comps: usize) {
        let len = comps * self.padded.len;
        if self.chunks.len() < nchunks {
            self.chunks.resize_with(nchunks, Vec::new);
        }
        for c in &mut self.chunks[..nchunks] {
            if c.len() < len {
                c.resize(len, 0.0);
            }
        }
    }

    /// The chunked, race-free spreading pass: `add(β, stencil, buf)` adds particle β's
    /// contribution to a zeroed per-chunk padded buffer (component-major, `len` per
    /// component); the buffers are then summed in a fixed order and folded onto `b`.
    fn spread_with<F>(&mut self, add: F, b: &mut GridField<D>)
    where
        F: Fn(usize, &Stencil<'_>, &mut [f64]) + Sync,
    {
        if self.st.n == 0 {
            b.fill_zero();
            return;
        }
        let (nchunks, clen) = self.chunking();
        self.ensure_chunks(nchunks, D);
        let (st, padded) = (&self.st, &self.padded);
        self.chunks[..nchunks].par_iter_mut().enumerate().for_each(|(t, buf)| {
            padded.zero_band(buf, st.bands[t], D);
            let lo = (t * clen).min(st.n);
            let hi = ((t + 1) * clen).min(st.n);
            for beta in lo..hi {
                add(beta, &st.stencil(beta, K::WIDTH, D), buf);
            }
        });
        self.reduce_into(nchunks, b);
    }
}

/// Add $c\,\psi_k$ over one particle's stencil into the padded buffer (row slices in 1D–3D).
#[inline(always)]
fn scatter<const D: usize>(
    buf: &mut [f64],
    len: usize,
    s: &Stencil<'_>,
    width: usize,
    strides: &[usize; D],
    c: &[f64; D],
) {
    let w = width;
    if D == 1 {
        let r = &mut buf[s.first..s.first + w];
        for j in 0..w {
            r[j] += s.w[j] * c[0];
        }
        return;
    }
    if D == 2 {
        let (b0, b1) = buf.split_at_mut(len);
        let cc = [c[0], c[1]];
        match w {
            2 => return kernels2d::scatter::<2>(b0, b1, s.first, strides[1], s.w, cc),
            3 => return kernels2d::scatter::<3>(b0, b1, s.first, strides[1], s.w, cc),
            4 => return kernels2d::scatter4(b0, b1, s.first, strides[1], s.w, cc),
            5 => return kernels2d::scatter::<5>(b0, b1, s.first, strides[1], s.w, cc),
            _ => {}
        }
    }
    if D == 3 {
        let (b0, rest) = buf.split_at_mut(len);
        let (b1, b2) = rest.split_at_mut(len);
        let (cc, f, st) = ([c[0], c[1], c[2]], s.first, (strides[1], strides[2]));
        match w {
            2 => return kernels3d::scatter::<2>([b0, b1, b2], f, st, s.w, cc),
            3 => return kernels3d::scatter::<3>([b0, b1, b2], f, st, s.w, cc),
            4 => return kernels3d::scatter4([b0, b1, b2], f, st, s.w, cc),
            5 => return kernels3d::scatter::<5>([b0, b1, b2], f, st, s.w, cc),
            _ => {}
        }
    }
    visit::<D, _>(s, width, strides, |k, wt, _| {
        for (comp, &cv) in c.iter().enumerate() {
            buf[comp * len + k] += wt * cv;
        }
    });
}

impl Stencils {
    #[inline(always)]
    fn stencil(&self, beta: usize, width: usize, d: usize) -> Stencil<'_> {
        let o = beta * d * width;
        Stencil { first: self.first[beta], w: &self.w[o..o + d * width], dw: &self.dw[o..o + d * width] }
    }
}

impl<const D: usize, K: Basis1d> VpmDistribution<D> for BSplineDistribution<D, K> {
    fn grid(&self) -> &Grid<D> {
        &self.grid
    }

    fn particles(&self) -> usize {
        self.st.n
    }

    fn locate(&mut self, q: &[f64]) {
        assert_eq!(q.len() % D, 0, "locate: positions must be n_p * D");
        let n = q.len() / D;
        let block = D * K::WIDTH;
        let st = &mut self.st;
        st.n = n;
        st.first.resize(n, 0);
        st.w.resize(n * block, 0.0);
        st.dw.resize(n * block, 0.0);
        st.q.clear();
        st.q.extend_from_slice(q);
        let geo = &self.geo;
        let task = LANES_TASK;
        st.first
            .par_chunks_mut(task)
            .zip(st.w.par_chunks_mut(task * block).zip(st.dw.par_chunks_mut(task * block)))
            .zip(q.par_chunks(task * D))
            .for_each(|((first, (w, dw)), qc)| {
                // Constants spelled inside the closure: a captured `block` is a load from the
                // closure's environment, so its copies became libc memcpy calls.
                let block = D * K::WIDTH;
                let mut blk = Block::new();
                for (i, quad) in qc.chunks(LANES * D).enumerate() {
                    geo.block::<K, true>(quad, &mut blk);
                    for l in 0..quad.len() / D {
                        let (beta, s) = (i * LANES + l, blk.stencil(l, block));
                        first[beta] = s.first;
                        w[beta * block..][..block].copy_from_slice(&s.w[..block]);
                        dw[beta * block..][..block].copy_from_slice(&s.dw[..block]);
                    }
                }
            });
        let (nchunks, clen) = self.chunking();
        let span = 1 + (K::WIDTH - 1) * self.padded.strides.iter().sum::<usize>();
        let row_len = self.padded.row_len();
        let st = &mut self.st;
        st.bands.clear();
        st.bands.extend((0..nchunks).map(|t| {
            let firsts = &st.first[(t * clen).min(n)..((t + 1) * clen).min(n)];
            // Rounded out to whole padded rows (the fold works row by row).
            let lo = firsts.iter().copied().min().unwrap_or(0) / row_len * row_len;
            let hi = firsts.iter().copied().max().map_or(0, |m| (m + span).div_ceil(row_len) * row_len);
            (lo, hi)
        }));
    }

    fn interpolate(&mut self, u: &GridField<D>, q: &[f64], v: &mut [f64], a: Option<&mut [f64]>) {
        assert_eq!(q.len() % D, 0, "interpolate: positions must be n_p * D");
        assert_eq!(v.len(), q.len(), "interpolate: wrong velocity length");
        self.fill_gathered(u);
        let (geo, pu, len) = (&self.geo, &self.gathered, self.padded.len);
        let strides = self.padded.strides;
        let (dd, task) = (D * D, LANES_TASK);
        let qs = q.par_chunks(D * task).zip(v.par_chunks_mut(D * task));
        match a {
            Some(a) => {
                assert_eq!(a.len(), q.len() * D, "interpolate: wrong gradient length");
                qs.zip(a.par_chunks_mut(dd * task)).for_each(|((qc, vc), ac)| {
                    for_stencils::<D, K, true>(geo, qc, 0, |i, s| {
                        let (vv, aa) = gather_one::<D, true, true>(pu, len, s, K::WIDTH, &strides);
                        vc[i * D..i * D + D].copy_from_slice(&vv);
                        for r in 0..D {
                            ac[i * D * D + r * D..][..D].copy_from_slice(&aa[r]);
                        }
                    })
                });
            }
            None => qs.for_each(|(qc, vc)| {
                for_stencils::<D, K, false>(geo, qc, 0, |i, s| {
                    let (vv, _) = gather_one::<D, true, false>(pu, len, s, K::WIDTH, &strides);
                    vc[i * D..i * D + D].copy_from_slice(&vv);
                })
            }),
        }
    }

    fn advect_points(&mut self, u: &GridField<D>, tau: f64, idx: &[u32], q: &[f64], q_next: &mut [f64]) {
        self.fill_gathered(u);
        let padded = (self.gathered.as_slice(), self.padded.len, &self.padded.strides);
        super::passive::advect_points::<D, K>(&self.geo, padded, tau, idx, q, q_next);
    }

    fn spread(&mut self, c: &[f64], b: &mut GridField<D>) {
        assert_eq!(c.len(), self.st.n * D, "spread: wrong particle-vector length");
        let (len, strides) = (self.padded.len, self.padded.strides);
        self.spread_with(
            |beta, s, buf| {
                let cb: [f64; D] = std::array::from_fn(|i| c[beta * D + i]);
                scatter::<D>(buf, len, s, K::WIDTH, &strides, &cb);
            },
            b,
        );
    }

    fn spread_position_derivative(&mut self, c: &[f64], dq: &[f64], b: &mut GridField<D>) {
        assert_eq!(c.len(), self.st.n * D);
        assert_eq!(dq.len(), self.st.n * D);
        let (len, strides) = (self.padded.len, self.padded.strides);
        self.spread_with(
            |beta, s, buf| {
                let cb = &c[beta * D..beta * D + D];
                let db = &dq[beta * D..beta * D + D];
                visit::<D, _>(s, K::WIDTH, &strides, |k, _, g| {
                    let mut dir = 0.0;
                    for a in 0..D {
                        dir += g[a] * db[a];
                    }
                    for (comp, &cv) in cb.iter().enumerate() {
                        buf[comp * len + k] += dir * cv;
                    }
                });
            },
            b,
        );
    }

    fn gather(&mut self, u: &GridField<D>, v: Option<&mut [f64]>, a: Option<&mut [f64]>) {
        self.fill_gathered(u);
        let len = self.padded.len;
        let strides = self.padded.strides;
        let st = &self.st;
        let pu = &self.gathered;
        match (v, a) {
            (Some(v), Some(a)) => {
                assert_eq!(v.len(), st.n * D);
                assert_eq!(a.len(), st.n * D * D);
                v.par_chunks_mut(D).zip(a.par_chunks_mut(D * D)).enumerate().with_min_len(MIN_TASK).for_each(
                    |(beta, (vb, ab))| {
                        let s = st.stencil(beta, K::WIDTH, D);
                        let (vv, aa) = gather_one::<D, true, true>(pu, len, &s, K::WIDTH, &strides);
                        vb.copy_from_slice(&vv);
                        for i in 0..D {
                            ab[i * D..i * D + D].copy_from_slice(&aa[i]);
                        }
                    },
                );
            }
            (Some(v), None) => {
                assert_eq!(v.len(), st.n * D);
                v.par_chunks_mut(D).enumerate().with_min_len(MIN_TASK).for_each(|(beta, vb)| {
                    let s = st.stencil(beta, K::WIDTH, D);
                    let (vv, _) = gather_one::<D, true, false>(pu, len, &s, K::WIDTH, &strides);
                    vb.copy_from_slice(&vv);
                });
            }
            (None, Some(a)) => {
                assert_eq!(a.len(), st.n * D * D);
                a.par_chunks_mut(D * D).enumerate().with_min_len(MIN_TASK).for_each(|(beta, ab)| {
                    let s = st.stencil(beta, K::WIDTH, D);
                    let (_, aa) = gather_one::<D, false, true>(pu, len, &s, K::WIDTH, &strides);
                    for i in 0..D {
                        ab[i * D..i * D + D].copy_from_slice(&aa[i]);
                    }
                });
            }
            (None, None) => {}
        }
    }

    fn gradient_position_derivative(&mut self, u: &GridField<D>, dq: &[f64], da: &mut [f64]) {
        assert_eq!(dq.len(), self.st.n * D);
        assert_eq!(da.len(), self.st.n * D * D);
        self.fill_gathered(u);
        let len = self.padded.len;
        let strides = self.padded.strides;
        let st = &self.st;
        let pu = &self.gathered;
        let h = self.grid.spacing();
        da.par_chunks_mut(D * D).enumerate().with_min_len(MIN_TASK).for_each(|(beta, dab)| {
            let s = st.stencil(beta, K::WIDTH, D);
            let mut d2w = [0.0; 5 * 3];
            for a in 0..D {
                let wa = K::weights(st.q[beta * D + a] / h[a]);
                for j in 0..K::WIDTH {
                    d2w[a * K::WIDTH + j] = wa.d2w[j] / (h[a] * h[a]);
                }
            }
            let db = &dq[beta * D..beta * D + D];
            let mut acc = [[0.0; D]; D];
            visit_hessian::<D, _>(&s, &d2w, K::WIDTH, &strides, |k, hess| {
                for j in 0..D {
                    let mut hd = 0.0;
                    for l in 0..D {
                        hd += hess[j][l] * db[l];
                    }
                    for (i, row) in acc.iter_mut().enumerate() {
                        row[j] += pu[i * len + k] * hd;
                    }
                }
            });
            for i in 0..D {
                dab[i * D..i * D + D].copy_from_slice(&acc[i]);
            }
        });
    }

    fn gradient_map_spread<F>(
        &mut self,
        u: &GridField<D>,
        f: F,
        c: &mut [f64],
        extra: &mut [f64],
        extra_stride: usize,
        b: &mut GridField<D>,
    ) where
        F: Fn(usize, &[f64], &[f64], &mut [f64], &mut [f64]) + Sync,
    {
        let map = |beta: usize, v: &[f64], a: &[f64], _: &[f64], cb: &mut [f64], eb: &mut [f64]| {
            f(beta, v, a, cb, eb)
        };
        self.fused_pass::<false, true, _>(u, &[], map, (c, extra, extra_stride), Some(b));
    }

    fn gather_map<F>(
        &mut self,
        u: &GridField<D>,
        f: &[f64],
        map: F,
        out: (&mut [f64], &mut [f64], usize),
        b: Option<&mut GridField<D>>,
    ) where
        F: Fn(usize, &[f64], &[f64], &[f64], &mut [f64], &mut [f64]) + Sync,
    {
        match (f.is_empty(), b.is_some()) {
            (true, false) => self.fused_pass::<false, false, _>(u, f, map, out, b),
            (true, true) => self.fused_pass::<false, true, _>(u, f, map, out, b),
            (false, false) => self.fused_pass::<true, false, _>(u, f, map, out, b),
            (false, true) => self.fused_pass::<true, true, _>(u, f, map, out, b),
        }
    }

    fn spread_scalar(&mut self, c: &[f64], out: &mut [f64]) {
        self.spread_scalars(None, c, out);
    }

    fn spread_with_scalar(&mut self, c: &[f64], s: &[f64], b: &mut GridField<D>, out: &mut [f64]) {
        self.spread_scalars(Some((c, b)), s, out);
    }

    fn gather_scalar_gradient(&mut self, f: &[f64], g: &mut [f64]) {
        self.scalar_gradient(f, g);
    }
}
