//! The fused particle passes of a distributed Euler-A step on a rank's local fields.
//!
//! The positions are fixed during a step, so each momentum carrier's [`Stencil`] (local node
//! indices, weights and weight derivatives) is computed once ([`locate_carriers`]); every
//! fixed-point map then makes one sweep over the carriers that, per particle, gathers
//! $[u]^P_\beta$ and $A_\beta = \sum_k u_k \otimes \nabla\psi_k(Q_\beta)$ from the
//! halo-filled velocity, solves $G_\beta (I + \tau A_\beta) = P_\beta$ for the new momentum,
//! measures the weighted residual $w\,|G_\beta - x_\beta|$, and spreads $G_\beta$ into the
//! next grid momentum ([`map_sweep`]). Particles with zero momentum (tracers) have
//! $G_\beta = 0$ whatever $A$ is: the sweeps skip them, and [`finish_pass`] gathers their
//! velocity (and every $A$ that the $J$ update needs) once, from the last map's velocity.
//!
//! A stencil is visited row by row: for each node offset along axes `1..D` (a *row*), the
//! `W` nodes along axis 0 are summed first, then scaled by the row's weight product (and,
//! for $\nabla\psi$, the products with one derivative factor).

use vpm::basis::Basis1d;
use vpm::linalg::small::{mat, row_solve_shifted, store_mat, Mat};

use crate::slab::Slab;
use crate::spread::{stencil, OutsideHalo, Stencil};

/// Flat-index strides of a rank's local field (axis 0 fastest; the last axis counts local
/// planes).
pub(crate) fn strides<const D: usize>(slab: &Slab<D>) -> [usize; D] {
    let cells = slab.grid().cells();
    let mut s = [1usize; D];
    for a in 1..D {
        s[a] = s[a - 1] * cells[a - 1];
    }
    s
}

/// Whether a particle's momentum row is zero (a tracer).
pub(crate) fn is_tracer(p: &[f64]) -> bool {
    p.iter().all(|&c| c == 0.0)
}

/// The local places of the carriers (`carriers`) of the particles at `q` with momenta `p`
/// (`n D` each) and their stencils (`out`); the first carrier whose stencil leaves the
/// local field is the error.
pub(crate) fn locate_carriers<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    (q, p): (&[f64], &[f64]),
    carriers: &mut Vec<usize>,
    out: &mut Vec<Stencil<D>>,
) -> Result<(), OutsideHalo> {
    carriers.clear();
    out.clear();
    for (beta, (qb, pb)) in q.chunks_exact(D).zip(p.chunks_exact(D)).enumerate() {
        if !is_tracer(pb) {
            carriers.push(beta);
            out.push(stencil::<D, K>(slab, beta, qb)?);
        }
    }
    Ok(())
}

/// Visit the rows of a stencil: `f(offset, w, g)` with the row's flat index offset, its
/// weight product $\prod_{a \ge 1} w_a$ and, in `g[j]` for `j ≥ 1`, the product with
/// $w'_j$ in place of $w_j$.
#[inline(always)]
fn for_rows<const D: usize, K: Basis1d>(
    st: &Stencil<D>,
    stride: &[usize; D],
    mut f: impl FnMut(usize, f64, &[f64; 3]),
) {
    let mut off = [0usize; D];
    loop {
        let (mut k, mut w) = (0, 1.0);
        let mut g = [1.0; 3];
        for a in 1..D {
            let (wa, da) = (st.w[a][off[a]], st.dw[a][off[a]]);
            k += st.idx[a][off[a]] * stride[a];
            w *= wa;
            for (j, gj) in g.iter_mut().enumerate().take(D).skip(1) {
                *gj *= if j == a { da } else { wa };
            }
        }
        f(k, w, &g);
        let mut a = 1;
        while a < D {
            off[a] += 1;
            if off[a] < K::WIDTH {
                break;
            }
            off[a] = 0;
            a += 1;
        }
        if a >= D {
            return;
        }
    }
}

/// Add $c \psi_k$ for the `D` values `c` of one particle into the `D`-component `local`.
#[inline(always)]
fn spread_one<const D: usize, K: Basis1d>(
    st: &Stencil<D>,
    stride: &[usize; D],
    c: &[f64],
    local: &mut [f64],
) {
    let ln = local.len() / D;
    for_rows::<D, K>(st, stride, |row, wo, _| {
        for (comp, &x) in c.iter().enumerate() {
            let field = &mut local[comp * ln + row..];
            let xw = x * wo;
            for r in 0..K::WIDTH {
                field[st.idx[0][r]] += xw * st.w[0][r];
            }
        }
    });
}

/// Add $[c]^G$ of the carriers (`sts[i]` the stencil of particle `carriers[i]`, `c`: `n D`)
/// into the `D`-component `local`.
pub(crate) fn spread_carriers<const D: usize, K: Basis1d>(
    (sts, carriers): (&[Stencil<D>], &[usize]),
    stride: &[usize; D],
    c: &[f64],
    local: &mut [f64],
) {
    for (st, &beta) in sts.iter().zip(carriers) {
        spread_one::<D, K>(st, stride, &c[beta * D..beta * D + D], local);
    }
}

/// $[u]^P$ (into `v`) of one particle from the `D`-component local velocity `u` (halos
/// filled).
#[inline(always)]
fn gather_v<const D: usize, K: Basis1d>(st: &Stencil<D>, stride: &[usize; D], u: &[f64], v: &mut [f64]) {
    let ln = u.len() / D;
    v.fill(0.0);
    for_rows::<D, K>(st, stride, |row, wo, _| {
        for (i, vi) in v.iter_mut().enumerate() {
            let ui = &u[i * ln + row..];
            let mut sw = 0.0;
            for r in 0..K::WIDTH {
                sw += ui[st.idx[0][r]] * st.w[0][r];
            }
            *vi += wo * sw;
        }
    });
}

/// $[u]^P$ (into `v`) and $A$ (into `a`, row-major $A_{ij} = \partial_j u_i$) of one particle
/// from the `D`-component local velocity `u` (halos filled).
#[inline(always)]
fn gather_va<const D: usize, K: Basis1d>(
    st: &Stencil<D>,
    stride: &[usize; D],
    u: &[f64],
    v: &mut [f64],
    a: &mut [f64],
) {
    let ln = u.len() / D;
    v.fill(0.0);
    a.fill(0.0);
    for_rows::<D, K>(st, stride, |row, wo, g| {
        for i in 0..D {
            let ui = &u[i * ln + row..];
            let (mut sw, mut sd) = (0.0, 0.0);
            for r in 0..K::WIDTH {
                let x = ui[st.idx[0][r]];
                sw += x * st.w[0][r];
                sd += x * st.dw[0][r];
            }
            v[i] += wo * sw;
            a[i * D] += wo * sd;
            for j in 1..D {
                a[i * D + j] += g[j] * sw;
            }
        }
    });
}

/// What one rank's sweep measured: the largest weighted residual $w|G - x|$ and the
/// particle (local place) holding it, the largest $w|G|$ (the round-off floor of the
/// tolerance), and the first particle whose $I + \tau A$ is singular.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sweep {
    pub residual: f64,
    pub worst: usize,
    pub scale: f64,
    pub singular: Option<usize>,
}

/// The inputs of one map sweep that stay fixed during a step.
pub(crate) struct SweepInput<'a, const D: usize> {
    pub sts: &'a [Stencil<D>],
    pub carriers: &'a [usize],
    pub stride: [usize; D],
    pub p0: &'a [f64],
    pub tau: f64,
    pub weight: f64,
}

/// One fused sweep of the map $x \mapsto G(x)$ over the carriers (see the module doc):
/// reads the local velocity `u` (halos filled) and the iterate `x`, writes $G(x)$ into `gx`
/// and $[u]^P$ into `v` (the carriers' rows; the tracers' stay zero), and adds $[G(x)]^G$
/// into `b_next` (zeroed by the caller).
pub(crate) fn map_sweep<const D: usize, K: Basis1d>(
    inp: &SweepInput<'_, D>,
    u: &[f64],
    x: &[f64],
    (gx, v, b_next): (&mut [f64], &mut [f64], &mut [f64]),
) -> Sweep {
    let mut out = Sweep { residual: 0.0, worst: 0, scale: 0.0, singular: None };
    let mut a = [0.0; 9];
    for (st, &beta) in inp.sts.iter().zip(inp.carriers) {
        let r = beta * D..beta * D + D;
        gather_va::<D, K>(st, &inp.stride, u, &mut v[r.clone()], &mut a[..D * D]);
        let g = &mut gx[r.clone()];
        if !row_solve_shifted::<D>(&inp.p0[r.clone()], &a[..D * D], inp.tau, g) {
            out.singular = out.singular.or(Some(beta));
            g.fill(0.0);
        }
        for (gi, xi) in g.iter().zip(&x[r]) {
            let d = (gi - xi).abs() * inp.weight;
            // NaN wins, so that a non-finite map is seen on every rank.
            if !out.residual.is_nan() && (d.is_nan() || d > out.residual) {
                out.residual = d;
                out.worst = beta;
            }
            out.scale = out.scale.max((gi * inp.weight).abs());
        }
        spread_one::<D, K>(st, &inp.stride, g, b_next);
    }
    out
}

/// After the last map: the tracers' $[u]^P$ (into `v`) and, with `j`, every particle's
/// $J \leftarrow (I + \tau A) J$, from the local velocity `u`. Stencils are computed on the
/// fly (the tracers have none stored); `p0` tells the tracers.
pub(crate) fn finish_pass<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    (q, p0): (&[f64], &[f64]),
    u: &[f64],
    tau: f64,
    v: &mut [f64],
    mut j: Option<&mut [f64]>,
) -> Result<(), OutsideHalo> {
    let stride = strides(slab);
    let mut a = [0.0; 9];
    let mut vt = [0.0; 3];
    for (beta, qb) in q.chunks_exact(D).enumerate() {
        let tracer = is_tracer(&p0[beta * D..beta * D + D]);
        if !tracer && j.is_none() {
            continue;
        }
        let st = stencil::<D, K>(slab, beta, qb)?;
        if j.is_some() {
            gather_va::<D, K>(&st, &stride, u, &mut vt[..D], &mut a[..D * D]);
        } else {
            gather_v::<D, K>(&st, &stride, u, &mut vt[..D]);
        }
        if tracer {
            v[beta * D..beta * D + D].copy_from_slice(&vt[..D]);
        }
        if let Some(j) = j.as_deref_mut() {
            let jb = &mut j[beta * D * D..(beta + 1) * D * D];
            let m = Mat::<D>::identity() + mat::<D>(&a) * tau;
            store_mat(&(m * mat::<D>(jb)), jb);
        }
    }
    Ok(())
}
