//! The fused particle passes of a distributed Euler-A step on a rank's local fields.
//!
//! The positions are fixed during a step, so each particle's [`Stencil`] (local node
//! indices, weights and weight derivatives) is computed once ([`locate`]); every fixed-point
//! map then makes one sweep that, per particle, gathers $[u]^P_\beta$ and
//! $A_\beta = \sum_k u_k \otimes \nabla\psi_k(Q_\beta)$ from the halo-filled velocity, solves
//! $G_\beta (I + \tau A_\beta) = P_\beta$ for the new momentum, measures the weighted residual
//! $w\,|G_\beta - x_\beta|$, and spreads $G_\beta$ into the next grid momentum
//! ([`map_sweep`]). The node order of a stencil is axis 0 fastest, as in
//! [`crate::spread`].

use vpm::basis::{Basis1d, MAX_WIDTH};
use vpm::linalg::small::{mat, row_solve_shifted, Mat};

use crate::slab::Slab;
use crate::spread::{stencil, OutsideHalo, Stencil};

/// Most nodes of one stencil (width 5, three dimensions).
const MAX_NODES: usize = MAX_WIDTH * MAX_WIDTH * MAX_WIDTH;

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

/// The stencils of the particles at `q` (`n D`) into `out`; the first particle whose
/// stencil leaves the local field is the error.
pub(crate) fn locate<const D: usize, K: Basis1d>(
    slab: &Slab<D>,
    q: &[f64],
    out: &mut Vec<Stencil<D>>,
) -> Result<(), OutsideHalo> {
    out.clear();
    for (beta, qb) in q.chunks_exact(D).enumerate() {
        out.push(stencil::<D, K>(slab, beta, qb)?);
    }
    Ok(())
}

/// Flat local indices, weights and (with `grad`) weight gradients of every node of `st`
/// into `ks`, `ws`, `gs` (`gs[n D + j]` = $\partial_j \psi$ of node `n`); returns the node count.
fn nodes<const D: usize>(
    st: &Stencil<D>,
    width: usize,
    stride: &[usize; D],
    grad: bool,
    (ks, ws, gs): (&mut [usize; MAX_NODES], &mut [f64; MAX_NODES], &mut [f64]),
) -> usize {
    let mut off = [0usize; D];
    let mut n = 0;
    loop {
        let (mut k, mut w) = (0, 1.0);
        let mut g = [1.0; 3];
        for a in 0..D {
            let (wa, da) = (st.w[a][off[a]], st.dw[a][off[a]]);
            k += st.idx[a][off[a]] * stride[a];
            w *= wa;
            if grad {
                for (j, gj) in g.iter_mut().enumerate().take(D) {
                    *gj *= if j == a { da } else { wa };
                }
            }
        }
        ks[n] = k;
        ws[n] = w;
        if grad {
            gs[n * D..n * D + D].copy_from_slice(&g[..D]);
        }
        n += 1;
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
            return n;
        }
    }
}

/// Add $c \psi_k$ for the `comps` values `c` of every particle into `local`
/// ([`Slab::local_nodes`] per component).
pub(crate) fn spread_rows<const D: usize>(
    sts: &[Stencil<D>],
    width: usize,
    stride: &[usize; D],
    c: &[f64],
    comps: usize,
    local: &mut [f64],
) {
    let ln = local.len() / comps.max(1);
    let (mut ks, mut ws) = ([0usize; MAX_NODES], [0.0; MAX_NODES]);
    for (st, cb) in sts.iter().zip(c.chunks_exact(comps)) {
        if cb.iter().all(|&x| x == 0.0) {
            continue;
        }
        let n = nodes(st, width, stride, false, (&mut ks, &mut ws, &mut []));
        for (comp, &x) in cb.iter().enumerate() {
            let field = &mut local[comp * ln..(comp + 1) * ln];
            for (&k, &w) in ks[..n].iter().zip(&ws[..n]) {
                field[k] += x * w;
            }
        }
    }
}

/// $[u]^P$ (into `v`) and $A$ (row-major $A_{ij} = \partial_j u_i$, into `a`) of one particle
/// from the `D`-component local velocity `u` (halos filled).
fn gather_one<const D: usize>(
    u: &[f64],
    ln: usize,
    n: usize,
    (ks, ws, gs): (&[usize; MAX_NODES], &[f64; MAX_NODES], &[f64]),
    v: &mut [f64],
    a: &mut [f64],
) {
    v.fill(0.0);
    a.fill(0.0);
    for i in 0..D {
        let ui = &u[i * ln..(i + 1) * ln];
        for node in 0..n {
            let x = ui[ks[node]];
            v[i] += x * ws[node];
            for j in 0..D {
                a[i * D + j] += x * gs[node * D + j];
            }
        }
    }
}

/// $A_\beta$ of every particle (`n D²`) from the local velocity `u`.
pub(crate) fn gradients<const D: usize>(
    sts: &[Stencil<D>],
    width: usize,
    stride: &[usize; D],
    u: &[f64],
    out: &mut [f64],
) {
    let ln = u.len() / D;
    let (mut ks, mut ws, mut gs) = ([0usize; MAX_NODES], [0.0; MAX_NODES], [0.0; 3 * MAX_NODES]);
    let mut v = [0.0; 3];
    for (st, ab) in sts.iter().zip(out.chunks_exact_mut(D * D)) {
        let n = nodes(st, width, stride, true, (&mut ks, &mut ws, &mut gs));
        gather_one::<D>(u, ln, n, (&ks, &ws, &gs), &mut v[..D], ab);
    }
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
    pub width: usize,
    pub stride: [usize; D],
    pub p0: &'a [f64],
    pub tau: f64,
    pub weight: f64,
}

/// One fused sweep of the map $x \mapsto G(x)$ (see the module doc): reads the local
/// velocity `u` (halos filled) and the iterate `x`, writes $G(x)$ into `gx`, $[u]^P$ into
/// `v`, and adds $[G(x)]^G$ into `b_next` (zeroed by the caller).
pub(crate) fn map_sweep<const D: usize>(
    inp: &SweepInput<'_, D>,
    u: &[f64],
    x: &[f64],
    (gx, v, b_next): (&mut [f64], &mut [f64], &mut [f64]),
) -> Sweep {
    let ln = u.len() / D;
    let (mut ks, mut ws, mut gs) = ([0usize; MAX_NODES], [0.0; MAX_NODES], [0.0; 3 * MAX_NODES]);
    let mut out = Sweep { residual: 0.0, worst: 0, scale: 0.0, singular: None };
    let mut a = [0.0; 9];
    for (beta, st) in inp.sts.iter().enumerate() {
        let n = nodes(st, inp.width, &inp.stride, true, (&mut ks, &mut ws, &mut gs));
        let r = beta * D..beta * D + D;
        gather_one::<D>(u, ln, n, (&ks, &ws, &gs), &mut v[r.clone()], &mut a[..D * D]);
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
        if g.iter().all(|&c| c == 0.0) {
            continue;
        }
        for (comp, &c) in g.iter().enumerate() {
            let field = &mut b_next[comp * ln..(comp + 1) * ln];
            for (&k, &w) in ks[..n].iter().zip(&ws[..n]) {
                field[k] += c * w;
            }
        }
    }
    out
}

/// $J \leftarrow (I + \tau A) J$ per particle (`a`: `n D²`).
pub(crate) fn update_j<const D: usize>(j: &mut [f64], a: &[f64], tau: f64) {
    for (jb, ab) in j.chunks_exact_mut(D * D).zip(a.chunks_exact(D * D)) {
        let m = Mat::<D>::identity() + mat::<D>(ab) * tau;
        let jm = m * mat::<D>(jb);
        vpm::linalg::small::store_mat(&jm, jb);
    }
}
