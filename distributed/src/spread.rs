//! Particle–grid passes on a rank's slab: the spread $b_k = \sum_\beta c_\beta \psi_k(Q_\beta)$
//! into the local field (halos included) and the interpolation
//! $\[u\]^P_\beta = \sum_k u_k \psi_k(Q_\beta)$ from it.
//!
//! The weights are the basis' own [`Basis1d::weights`] of the global grid coordinate
//! $x_a / h_a$, so a particle gets the same weights on any rank count; only the node indices
//! are mapped: along the undecomposed axes periodically, along the decomposed axis onto the
//! local planes (the particle's cell offset from the block start, plus the lower halo). A
//! stencil that leaves the local field (a particle farther from the block than the halo
//! margin) is a typed error. These are the reference passes of the decomposition (plain
//! loops); the scheme step ([`crate::euler_a`]) runs the fast padded passes of
//! `vpm::distribution` on the local field instead, treating the slab and its halos as a
//! small grid of their own.

use std::fmt;

use vpm::basis::{Basis1d, MAX_WIDTH};

use crate::slab::Slab;

/// A particle whose stencil does not fit in the rank's local field.
#[derive(Clone, Debug, PartialEq)]
pub struct OutsideHalo {
    /// Its place in the rank's particle arrays.
    pub particle: usize,
    /// The rank.
    pub rank: usize,
    /// Its position along the decomposed axis.
    pub position: f64,
}

impl fmt::Display for OutsideHalo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "particle {} of rank {} at {} along the decomposed axis is outside the rank's slab and halos",
            self.particle, self.rank, self.position
        )
    }
}

impl std::error::Error for OutsideHalo {}

/// Node indices (local numbering per axis) and weights of one particle.
struct Stencil<const D: usize> {
    idx: [[usize; MAX_WIDTH]; D],
    w: [[f64; MAX_WIDTH]; D],
}

/// The stencil of particle `beta` at `q` (its `D` coordinates) on `slab`.
fn stencil<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    beta: usize,
    q: &[f64],
) -> Result<Stencil<D>, OutsideHalo> {
    let grid = slab.grid();
    let (cells, h) = (grid.cells(), grid.spacing());
    let mut st = Stencil { idx: [[0; MAX_WIDTH]; D], w: [[0.0; MAX_WIDTH]; D] };
    for a in 0..D {
        let x = q[a] / h[a];
        let wt = K::weights(x);
        st.w[a] = wt.w;
        let n = cells[a] as i64;
        if a + 1 < D {
            for r in 0..K::WIDTH {
                st.idx[a][r] = (wt.base + r as i64).rem_euclid(n) as usize;
            }
            continue;
        }
        let outside = OutsideHalo { particle: beta, rank: slab.rank(), position: q[a] };
        let fl = x.floor();
        if !fl.is_finite() {
            return Err(outside);
        }
        let fl = fl as i64;
        let d = signed_offset(fl.rem_euclid(n), slab);
        let first = d + slab.halo().lo as i64 + (wt.base - fl);
        if first < 0 || first + K::WIDTH as i64 > slab.local_planes() as i64 {
            return Err(outside);
        }
        for r in 0..K::WIDTH {
            st.idx[a][r] = first as usize + r;
        }
    }
    Ok(st)
}

/// Periodic offset of plane `c` from the block start, negative for planes nearer below the
/// block than above it.
fn signed_offset<const D: usize>(c: i64, slab: &Slab<D>) -> i64 {
    let n = slab.planes() as i64;
    let d = (c - slab.start() as i64).rem_euclid(n);
    let len = slab.len() as i64;
    if d >= len && d - len >= n - d {
        d - n
    } else {
        d
    }
}

/// Visit every node of a stencil with its flat local index and weight.
fn for_nodes<const D: usize>(slab: &Slab<D>, width: usize, st: &Stencil<D>, mut f: impl FnMut(usize, f64)) {
    let cells = slab.grid().cells();
    let mut off = [0usize; D];
    loop {
        let (mut k, mut w, mut stride) = (0, 1.0, 1);
        for a in 0..D {
            k += st.idx[a][off[a]] * stride;
            w *= st.w[a][off[a]];
            stride *= cells[a];
        }
        f(k, w);
        let mut a = 0;
        while a < D {
            off[a] += 1;
            if off[a] < width {
                break;
            }
            off[a] = 0;
            a += 1;
        }
        if a == D {
            return;
        }
    }
}

/// Add $\sum_\beta c_\beta \psi_k(Q_\beta)$ of the particles `q` (`n D`) with values `c`
/// (`n comps`) into `local` (`comps` components of [`Slab::local_nodes`], component-major).
pub fn spread<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    q: &[f64],
    c: &[f64],
    comps: usize,
    local: &mut [f64],
) -> Result<(), OutsideHalo> {
    let ln = slab.local_nodes();
    for (beta, (qb, cb)) in q.chunks_exact(D).zip(c.chunks_exact(comps)).enumerate() {
        let st = stencil::<D, K>(slab, beta, qb)?;
        for_nodes(slab, K::WIDTH, &st, |k, w| {
            for (comp, &x) in cb.iter().enumerate() {
                local[comp * ln + k] += x * w;
            }
        });
    }
    Ok(())
}

/// $v_\beta = \sum_k u_k \psi_k(Q_\beta)$ (`v`: `n comps`) from a local field whose halos are
/// filled ([`Slab::fill_halos`]).
pub fn interpolate<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    local: &[f64],
    comps: usize,
    q: &[f64],
    v: &mut [f64],
) -> Result<(), OutsideHalo> {
    let ln = slab.local_nodes();
    for (beta, (qb, vb)) in q.chunks_exact(D).zip(v.chunks_exact_mut(comps)).enumerate() {
        let st = stencil::<D, K>(slab, beta, qb)?;
        vb.fill(0.0);
        for_nodes(slab, K::WIDTH, &st, |k, w| {
            for (comp, x) in vb.iter_mut().enumerate() {
                *x += local[comp * ln + k] * w;
            }
        });
    }
    Ok(())
}
