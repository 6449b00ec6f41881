//! The B-spline distribution's fused passes: the gather–map(–scatter) sweep with an optional
//! scalar field, and the scalar spread (alone or with a vector spread in the same sweep).
//!
//! With $u$ the grid velocity and $f$ a scalar grid field, the gather–map computes per
//! particle $v_\beta = [u]^P_\beta$, $A_\beta = \sum_k u_k\otimes\nabla\psi_k(Q_\beta)$ and
//! $g_\beta = \sum_k f_k \nabla\psi_k(Q_\beta)$ from one read of the stencil, hands them to the
//! caller's update and (optionally) scatters the updated vector $c_\beta$. The scalar spread
//! is $\rho_k = \sum_\beta s_\beta\psi_k(Q_\beta)$, in the same chunks and fold order as the
//! vector spread, and with it $[c]^G$ as $D$ more components of the same buffers. Each kernel
//! performs, per component, the operations of the vector kernels in their order, so every
//! result is bit for bit that of the separate passes, on any number of threads.

use rayon::prelude::*;

use super::super::kernels::{gather_one, gradient_one, scatter_scalar};
use super::{scatter, BSplineDistribution, MIN_TASK};
use crate::basis::Basis1d;
use crate::grid::GridField;

/// The particle outputs of a fused pass: the vectors $c$ (`D` per particle) and the extras
/// (`stride` per particle).
type Outputs<'a> = (&'a mut [f64], &'a mut [f64], usize);

impl<const D: usize, K: Basis1d> BSplineDistribution<D, K> {
    /// The gather–map sweep: with `S` the gradient of the scalar field `f` too, with `P` the
    /// scatter of the new vectors into `b` (which must then be `Some`).
    pub(super) fn fused_pass<const S: bool, const P: bool, F>(
        &mut self,
        u: &GridField<D>,
        f: &[f64],
        map: F,
        (c, extra, es): Outputs<'_>,
        b: Option<&mut GridField<D>>,
    ) where
        F: Fn(usize, &[f64], &[f64], &[f64], &mut [f64], &mut [f64]) + Sync,
    {
        assert_eq!(c.len(), self.st.n * D, "gather_map: wrong particle-vector length");
        assert_eq!(extra.len(), self.st.n * es, "gather_map: wrong extra length");
        if self.st.n == 0 {
            if let Some(b) = b {
                b.fill_zero();
            }
            return;
        }
        self.fill_gathered(u);
        if S {
            self.fill_scalar_pad(f);
        }
        let (nchunks, clen) = self.chunking();
        self.ensure_chunks(nchunks, D);
        let (len, strides) = (self.padded.len, self.padded.strides);
        let (st, padded) = (&self.st, &self.padded);
        let (pu, pf) = (&self.gathered, &self.scalar_pad);
        // One chunk: per particle the velocity, gradients, the caller's update, the scatter.
        let chunk = |t: usize, buf: &mut [f64], cc: &mut [f64], ec: &mut [f64]| {
            if P {
                padded.zero_band(buf, st.bands[t], D);
            }
            let lo = t * clen;
            for i in 0..cc.len() / D {
                let s = st.stencil(lo + i, K::WIDTH, D);
                let (vv, aa) = gather_one::<D, true, true>(pu, len, &s, K::WIDTH, &strides);
                let g = if S { gradient_one::<D>(pf, len, &s, K::WIDTH, &strides) } else { [0.0; D] };
                let mut flat = [0.0; 9];
                for r in 0..D {
                    flat[r * D..r * D + D].copy_from_slice(&aa[r]);
                }
                let cb = &mut cc[i * D..i * D + D];
                map(lo + i, &vv, &flat[..D * D], &g, cb, &mut ec[i * es..i * es + es]);
                if P {
                    let cv: [f64; D] = std::array::from_fn(|r| cb[r]);
                    scatter::<D>(buf, len, &s, K::WIDTH, &strides, &cv);
                }
            }
        };
        let chunks = self.chunks[..nchunks].par_iter_mut().zip(c.par_chunks_mut(clen * D)).enumerate();
        if es == 0 {
            chunks.for_each(|(t, (buf, cc))| chunk(t, buf, cc, &mut []));
        } else {
            chunks
                .zip(extra.par_chunks_mut(clen * es))
                .for_each(|((t, (buf, cc)), ec)| chunk(t, buf, cc, ec));
        }
        if let (true, Some(b)) = (P, b) {
            self.reduce_into(nchunks, b);
        }
    }

    /// `out` $= [s]^G$ and, with `vector = Some((c, b))`, `b` $= [c]^G$ in the same sweep.
    pub(super) fn spread_scalars(
        &mut self,
        vector: Option<(&[f64], &mut GridField<D>)>,
        s: &[f64],
        out: &mut [f64],
    ) {
        assert_eq!(s.len(), self.st.n, "spread_scalar: one value per particle");
        assert_eq!(out.len(), self.grid.nodes(), "spread_scalar: one value per node");
        let c = vector.as_ref().map(|(c, _)| *c);
        if let Some(c) = c {
            assert_eq!(c.len(), self.st.n * D, "spread: wrong particle-vector length");
        }
        if self.st.n == 0 {
            out.fill(0.0);
            if let Some((_, b)) = vector {
                b.fill_zero();
            }
            return;
        }
        // The scalar is the component after the vector's.
        let at = if c.is_some() { D } else { 0 };
        let (nchunks, clen) = self.chunking();
        self.ensure_chunks(nchunks, at + 1);
        let (len, strides) = (self.padded.len, self.padded.strides);
        let (st, padded) = (&self.st, &self.padded);
        self.chunks[..nchunks].par_iter_mut().enumerate().for_each(|(t, buf)| {
            padded.zero_band(buf, st.bands[t], at + 1);
            for beta in (t * clen).min(st.n)..((t + 1) * clen).min(st.n) {
                let sten = st.stencil(beta, K::WIDTH, D);
                if let Some(c) = c {
                    let cb: [f64; D] = std::array::from_fn(|i| c[beta * D + i]);
                    scatter::<D>(buf, len, &sten, K::WIDTH, &strides, &cb);
                }
                scatter_scalar::<D>(&mut buf[at * len..(at + 1) * len], &sten, K::WIDTH, &strides, s[beta]);
            }
        });
        let (bufs, bands) = (&self.chunks[..nchunks], &self.st.bands[..nchunks]);
        match vector {
            Some((_, b)) => {
                rayon::join(|| padded.fold(bufs, bands, b), || padded.fold_component(bufs, bands, D, out));
            }
            None => padded.fold_component(bufs, bands, 0, out),
        }
    }

    /// `g` $= \nabla[f]^P$ at every particle.
    pub(super) fn scalar_gradient(&mut self, f: &[f64], g: &mut [f64]) {
        assert_eq!(g.len(), self.st.n * D, "gather_scalar_gradient: wrong gradient length");
        self.fill_scalar_pad(f);
        let (len, strides) = (self.padded.len, self.padded.strides);
        let (st, pf) = (&self.st, &self.scalar_pad);
        g.par_chunks_mut(D).enumerate().with_min_len(MIN_TASK).for_each(|(beta, gb)| {
            let s = st.stencil(beta, K::WIDTH, D);
            gb.copy_from_slice(&gradient_one::<D>(pf, len, &s, K::WIDTH, &strides));
        });
    }

    /// Copy the scalar field `f` onto the first component of the padded scalar buffer.
    fn fill_scalar_pad(&mut self, f: &[f64]) {
        assert_eq!(f.len(), self.grid.nodes(), "scalar field: one value per node");
        let len = self.padded.len;
        if self.scalar_pad.len() != D * len {
            self.scalar_pad = vec![0.0; D * len];
        }
        self.padded.fill_scalar(f, &mut self.scalar_pad[..len]);
    }
}

#[cfg(test)]
mod tests {
    //! The fused passes against the separate ones they replace, bit for bit, in 1D–3D for
    //! every basis width, on one and on two threads.
    use crate::basis::{BSpline1, BSpline2, BSpline3, BSpline4, Basis1d};
    use crate::distribution::{BSplineDistribution, VpmDistribution};
    use crate::grid::{Grid, GridField};

    fn values(len: usize, seed: usize) -> Vec<f64> {
        (0..len).map(|i| ((i * 7919 + seed * 104729) % 1000) as f64 / 1000.0 - 0.3).collect()
    }

    /// Every output of the fused passes, as bits.
    fn fused<const D: usize, K: Basis1d>(cells: usize) -> Vec<u64> {
        let grid = Grid::new([cells; D], [1.0; D]).unwrap();
        let mut dist = BSplineDistribution::<D, K>::new(grid.clone());
        // Over 2048 particles: more than one scatter chunk.
        let n = 5000;
        let (q, c, s) = (values(n * D, 1), values(n * D, 2), values(n, 3));
        let (u, f) =
            (GridField::<D>::from_vec(grid.nodes(), values(D * grid.nodes(), 4)), values(grid.nodes(), 5));
        dist.locate(&q);
        let (mut b, mut rho) = (GridField::<D>::zeros(grid.nodes()), vec![0.0; grid.nodes()]);
        dist.spread_with_scalar(&c, &s, &mut b, &mut rho);
        let mut rho2 = vec![0.0; grid.nodes()];
        dist.spread_scalar(&s, &mut rho2);
        let (mut out, mut extra, mut b2) =
            (vec![0.0; n * D], vec![0.0; n * 3 * D], GridField::<D>::zeros(grid.nodes()));
        let map = |beta: usize, v: &[f64], a: &[f64], g: &[f64], o: &mut [f64], e: &mut [f64]| {
            for i in 0..D {
                o[i] = v[i] + a[i * D] * g[i] + beta as f64;
                e[i] = v[i];
                e[D + i] = a[i * D + D - 1];
                e[2 * D + i] = g[i];
            }
        };
        dist.gather_map(&u, &f, map, (&mut out, &mut extra, 3 * D), Some(&mut b2));
        let mut grad = vec![0.0; n * D];
        dist.gather_scalar_gradient(&f, &mut grad);
        // The separate passes, as before the fusion.
        let (mut b_ref, mut sv) = (GridField::<D>::zeros(grid.nodes()), vec![0.0; n * D]);
        dist.spread(&c, &mut b_ref);
        assert_eq!(b.as_slice(), b_ref.as_slice(), "D = {D}, {}: vector part of the fused spread", K::NAME);
        sv.iter_mut().step_by(D).zip(&s).for_each(|(x, y)| *x = *y);
        dist.spread(&sv, &mut b_ref);
        assert_eq!(rho, b_ref.component(0), "D = {D}, {}: scalar spread", K::NAME);
        assert_eq!(rho, rho2, "D = {D}, {}: scalar spread alone", K::NAME);
        let (mut v, mut a) = (vec![0.0; n * D], vec![0.0; n * D * D]);
        dist.gather(&u, Some(&mut v), Some(&mut a));
        let mut uf = GridField::<D>::zeros(grid.nodes());
        uf.component_mut(0).copy_from_slice(&f);
        let mut af = vec![0.0; n * D * D];
        dist.gather(&uf, None, Some(&mut af));
        let mut expect = vec![0.0; n * D];
        for beta in 0..n {
            let g: Vec<f64> = af[beta * D * D..beta * D * D + D].to_vec();
            assert_eq!(&grad[beta * D..beta * D + D], &g[..], "D = {D}, {}: scalar gradient", K::NAME);
            let mut e = vec![0.0; 3 * D];
            map(
                beta,
                &v[beta * D..][..D],
                &a[beta * D * D..][..D * D],
                &g,
                &mut expect[beta * D..][..D],
                &mut e,
            );
            assert_eq!(
                &extra[beta * 3 * D..(beta + 1) * 3 * D],
                &e[..],
                "D = {D}, {}: gather_map extras",
                K::NAME
            );
        }
        assert_eq!(out, expect, "D = {D}, {}: gather_map output", K::NAME);
        dist.spread(&out, &mut b_ref);
        assert_eq!(b2.as_slice(), b_ref.as_slice(), "D = {D}, {}: gather_map spread", K::NAME);
        [rho, out, extra, b2.as_slice().to_vec()].concat().iter().map(|x| x.to_bits()).collect()
    }

    fn all() -> Vec<Vec<u64>> {
        vec![
            fused::<1, BSpline1>(8),
            fused::<1, BSpline4>(8),
            fused::<2, BSpline1>(6),
            fused::<2, BSpline2>(6),
            fused::<2, BSpline3>(6),
            fused::<2, BSpline4>(6),
            fused::<3, BSpline2>(5),
            fused::<3, BSpline3>(5),
        ]
    }

    #[test]
    fn fused_passes_equal_the_separate_ones_on_any_thread_count() {
        let on = |t: usize| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(all);
        assert_eq!(on(1), on(2));
    }
}
