//! A rank's particles on its local grid, through vpm's own fast passes.
//!
//! The local field of a slab (its planes plus the halos) is itself a small grid:
//! `n_0 × … × n_{D-2} × (lo + len + hi)` nodes of the global spacing. A particle of the block
//! has its whole stencil inside it (the halos hold the basis' reach), so the serial
//! [`BSplineDistribution`] on that grid — periodic along the undecomposed axes, and never
//! wrapping along the last one — runs the particle–grid passes on the local field unchanged:
//! its SIMD stencils, the fused gather–update–spread sweep of the fixed point, and the
//! tracers' interpolation. Only the positions along the last axis are mapped, to
//! `(d + lo + s) h` for a particle in the block's plane `d` at fraction `s` of it.
//!
//! The momentum carriers are located once per step (their positions stay fixed in the
//! solve); the particles with zero momentum (tracers) have $G_\beta = 0$ whatever $A$ is, so
//! the sweeps skip them and [`LocalParticles::tracer_pass`] interpolates their velocity (and
//! gradient, for $J$) once, from the last map's velocity — the serial split of carriers and
//! tracers.

use std::sync::atomic::{AtomicUsize, Ordering};

use vpm::basis::Basis1d;
use vpm::grid::{Grid, GridError, GridField};
use vpm::linalg::small::row_solve_shifted;
use vpm::{BSplineDistribution, VpmDistribution};

use crate::slab::Slab;

/// Whether a particle's momentum row is zero (a tracer).
pub(crate) fn is_tracer(p: &[f64]) -> bool {
    p.iter().all(|&c| c == 0.0)
}

/// What one rank's sweep measured: the largest weighted residual $w|G - x|$ and the carrier
/// holding it, the largest $w|G|$ (the round-off floor of the tolerance), and the first
/// carrier whose $I + \tau A$ is singular.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sweep {
    pub residual: f64,
    pub worst: usize,
    pub scale: f64,
    pub singular: Option<usize>,
}

/// The local grid's distribution and the split of this rank's particles.
pub(crate) struct LocalParticles<const D: usize, K: Basis1d> {
    dist: BSplineDistribution<D, K>,
    /// Local places of the carriers and of the tracers.
    pub carriers: Vec<usize>,
    pub tracers: Vec<usize>,
    /// The carriers' momenta at the start of the step and the tracers' local positions.
    pub p0: Vec<f64>,
    qt: Vec<f64>,
    /// Scratch: the carriers' local positions.
    qc: Vec<f64>,
}

impl<const D: usize, K: Basis1d> LocalParticles<D, K> {
    /// The passes of `slab`'s local field.
    pub fn new(slab: &Slab<D>) -> Result<Self, GridError> {
        let mut cells = slab.grid().cells();
        let mut length = slab.grid().length();
        cells[D - 1] = slab.local_planes();
        length[D - 1] = slab.grid().spacing()[D - 1] * cells[D - 1] as f64;
        let dist = BSplineDistribution::<D, K>::new(Grid::new(cells, length)?);
        let (carriers, tracers, p0, qt, qc) = Default::default();
        Ok(Self { dist, carriers, tracers, p0, qt, qc })
    }

    /// The position of particle `q` (in the block) on the local grid, into `out`; `None` if it
    /// is not in the block.
    fn local_position(&self, slab: &Slab<D>, q: &[f64], out: &mut [f64]) -> Option<()> {
        out[..D - 1].copy_from_slice(&q[..D - 1]);
        let h = slab.grid().spacing()[D - 1];
        let x = q[D - 1] / h;
        let fl = x.floor();
        if !fl.is_finite() {
            return None;
        }
        let n = slab.planes() as f64;
        let d = (fl.rem_euclid(n) - slab.start() as f64).rem_euclid(n);
        if d >= slab.len() as f64 {
            return None;
        }
        // The local grid's spacing and the distribution's reading of a position, q · (1/h').
        let hl = self.dist.grid().spacing()[D - 1];
        let (lo, hi) = ((slab.halo().lo as f64 + d), (slab.halo().lo as f64 + d + 1.0));
        // (lo + s) h ≥ 0: one step of its bits is one ulp.
        let mut ql = (lo + (x - fl)) * hl;
        // Round-off may carry it across its plane's edge: keep it inside the plane.
        for _ in 0..8 {
            let cell = (ql * (1.0 / hl)).floor();
            if cell >= hi && ql > 0.0 {
                ql = f64::from_bits(ql.to_bits() - 1);
            } else if cell < lo {
                ql = f64::from_bits(ql.to_bits() + 1);
            } else {
                break;
            }
        }
        out[D - 1] = ql;
        Some(())
    }

    /// Split the particles `(q, p)` into carriers and tracers and locate the carriers; the
    /// first particle outside the block is the error (its local place).
    pub fn prepare(&mut self, slab: &Slab<D>, q: &[f64], p: &[f64]) -> Result<(), usize> {
        let (mut qc, mut qt) = (std::mem::take(&mut self.qc), std::mem::take(&mut self.qt));
        qc.clear();
        qt.clear();
        self.carriers.clear();
        self.tracers.clear();
        self.p0.clear();
        let mut out = Ok(());
        let mut ql = [0.0; 3];
        for (beta, (qb, pb)) in q.chunks_exact(D).zip(p.chunks_exact(D)).enumerate() {
            if self.local_position(slab, qb, &mut ql[..D]).is_none() {
                out = Err(beta);
                break;
            }
            if is_tracer(pb) {
                self.tracers.push(beta);
                qt.extend_from_slice(&ql[..D]);
            } else {
                self.carriers.push(beta);
                qc.extend_from_slice(&ql[..D]);
                self.p0.extend_from_slice(pb);
            }
        }
        self.dist.locate(&qc);
        (self.qc, self.qt) = (qc, qt);
        out
    }

    /// `b = \[c\]^G` of the carriers' vectors `c` (compact, `n_c D`) on the local grid.
    pub fn spread(&mut self, c: &[f64], b: &mut GridField<D>) {
        self.dist.spread(c, b);
    }

    /// One fused sweep of the map $x \mapsto G(x)$ over the carriers (compact arrays): from
    /// the local velocity `u` (halos filled), $G_\beta = P_\beta (I + \tau A_\beta)^{-1}$ into
    /// `gx`, $\[u\]^P$ into `v`, and $\[G(x)\]^G$ into `b_next`; then the residual against `x`.
    pub fn map(
        &mut self,
        u: &GridField<D>,
        (x, tau, weight): (&[f64], f64, f64),
        gx: &mut [f64],
        v: &mut [f64],
        b_next: &mut GridField<D>,
    ) -> Sweep {
        let p0 = &self.p0;
        let singular = AtomicUsize::new(usize::MAX);
        self.dist.gradient_map_spread(
            u,
            |beta, vb, a, out, eb| {
                eb.copy_from_slice(vb);
                if !row_solve_shifted::<D>(&p0[beta * D..beta * D + D], a, tau, out) {
                    singular.fetch_min(beta, Ordering::Relaxed);
                    out.iter_mut().for_each(|o| *o = 0.0);
                }
            },
            gx,
            v,
            D,
            b_next,
        );
        let s = singular.into_inner();
        let mut out = Sweep { residual: 0.0, worst: 0, scale: 0.0, singular: (s != usize::MAX).then_some(s) };
        for (i, (g, xi)) in gx.iter().zip(x).enumerate() {
            let d = (g - xi).abs() * weight;
            // NaN wins, so that a non-finite map is seen on every rank.
            if !out.residual.is_nan() && (d.is_nan() || d > out.residual) {
                out.residual = d;
                out.worst = i / D;
            }
            out.scale = out.scale.max((g * weight).abs());
        }
        out
    }

    /// The carriers' $A$ (compact, `n_c D²`) from the local velocity `u`.
    pub fn carrier_gradients(&mut self, u: &GridField<D>, a: &mut [f64]) {
        self.dist.gather(u, None, Some(a));
    }

    /// The tracers' $\[u\]^P$ (compact, `n_t D`) and, with `a`, their $A$ (`n_t D²`).
    pub fn tracer_pass(&mut self, u: &GridField<D>, v: &mut [f64], a: Option<&mut [f64]>) {
        let qt = std::mem::take(&mut self.qt);
        self.dist.interpolate(u, &qt, v, a);
        self.qt = qt;
    }
}
