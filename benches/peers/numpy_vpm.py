#!/usr/bin/env python3
r"""Plain vectorised NumPy implementation of the Variational Particle-Mesh (VPM) scheme of
Cotter & Holm for EPDiff-H¹ — symplectic Euler A, the paper's eqs 12–14 — in 1D, 2D and 3D.

Discrete objects (DESIGN.md §1)
-------------------------------
* Periodic box [0, L_1) × … × [0, L_d), n_a nodes per axis, h_a = L_a / n_a, node k at k·h.
* Basis ψ_k(x) = Π_a B₃((x_a − k_a h_a)/h_a), the cubic B-spline centred on node k. A particle
  at x_a = (i + s) h_a (cell i = ⌊x_a/h_a⌋, s ∈ [0,1)) touches nodes i−1 … i+2 (mod n_a) with
  weights  (1−s)³/6, (4−6s²+3s³)/6, (1+3s+3s²−3s³)/6, s³/6,
  and derivatives (d/ds of those) / h_a  =  −(1−s)²/2, −2s + 3s²/2, ½ + s − 3s²/2, s²/2  (/h_a).
* Left momentum map (eq 9):      b_k = Σ_β P_β ψ_k(Q_β)           (spread, np.bincount).
* Inverse Legendre map:          u = H⁻¹ b, with the P1 (1D) / Q1 (2D, 3D) Helmholtz matrix
  H = M + α² K, circulant on the periodic grid, applied through its real-FFT symbol
      1D  σ(θ) = m(θ) + α² k(θ),  m(θ) = h (4 + 2 cos θ)/6,  k(θ) = (2 − 2 cos θ)/h,
      2D  σ(θ₁, θ₂) = m₁ m₂ + α² (k₁ m₂ + m₁ k₂),   θ = 2π j / n,
      3D  σ(θ₁, θ₂, θ₃) = m₁ m₂ m₃ + α² (k₁ m₂ m₃ + m₁ k₂ m₃ + m₁ m₂ k₃)
  (Q1 trilinear elements; the last axis is the half axis of np.fft.rfftn).
  Grid arrays are indexed [ix, iy(, iz)] (x first; the flat node index is x-major, z fastest).
* Gathers: [u]^P_β = Σ_k u_k ψ_k(Q_β) (eq 3) and A_β = Σ_k u_k ⊗ ∇ψ_k(Q_β), A_ij = ∂u_i/∂x_j.
* Energy (the discrete Hamiltonian, eq 11): E = ½ bᵀ H⁻¹ b = ½ b·u.

Scheme (symplectic Euler A, eqs 12–14), P a row vector:
    H u = Σ_β P'_β ψ(Q_β),   P' = P (I + Δt A(Q, u))⁻¹   (1D: P' = P / (1 + Δt A); 2D, 3D: the
                                                          closed-form 2×2 / 3×3 inverse),
    Q'  = Q + Δt [u]^P(Q).
The implicit P' is found by fixed-point iteration from P⁽⁰⁾ = P:
    u⁽ᵏ⁾ = H⁻¹ b(Q, P⁽ᵏ⁾),   P⁽ᵏ⁺¹⁾ = P (I + Δt A(Q, u⁽ᵏ⁾))⁻¹,
stopped when max|P⁽ᵏ⁺¹⁾ − P⁽ᵏ⁾| ≤ tol · max|P| (tol = 1e−12 by default); then P' = P⁽ᵏ⁺¹⁾
and Q' = Q + Δt [u⁽ᵏ⁾]^P(Q) (the velocity of the last map evaluation — the same convention
as the Rust `Left` stage). Positions are not wrapped into the box (the basis wraps them).
The stencil weights depend on Q only, so they are computed once per step.

Commands
--------
  python numpy_vpm.py                       # = --fig8: time the Fig 8 scene (ms per step)
  python numpy_vpm.py --selftest            # consistency and periodic-peakon checks (1D–3D)
  python numpy_vpm.py --sheet3d --cells 32  # time the 3D sheet case of benches/sheet3d_step.rs
  python numpy_vpm.py --sheet3d --sparse    # the same with scipy.sparse particle-grid matrices
  python numpy_vpm.py --q q.npy --p p.npy --cells 64 --length 1.0 --alpha 0.1 \
      --dt 1e-3 --steps 100 --out-q qf.npy --out-p pf.npy       # 1D (2D: --cells 128 128 --length 1 1;
                                                                # 3D: --cells 8 8 8 --length 1 1 1)
  python numpy_vpm.py --init fig8 --out-q q.npy --out-p p.npy   # write an initial state
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np


# --------------------------------------------------------------------------- B-splines
def cubic_weights(x, n, h):
    """Cubic B-spline stencil along one axis.

    Returns (nodes, w, dw): nodes (n_p, 4) int node indices (mod n) i−1 … i+2, weights w and
    derivatives dw = dψ/dx (already divided by h), for particle coordinates x (n_p,)."""
    y = x / h
    i = np.floor(y)
    s = y - i
    s2, s3 = s * s, s * s * s
    t = 1.0 - s
    w = np.stack([t * t * t / 6, (4 - 6 * s2 + 3 * s3) / 6,
                  (1 + 3 * s + 3 * s2 - 3 * s3) / 6, s3 / 6], axis=1)
    dw = np.stack([-0.5 * t * t, -2 * s + 1.5 * s2, 0.5 + s - 1.5 * s2, 0.5 * s2], axis=1) / h
    nodes = np.mod(i.astype(np.int64)[:, None] + np.arange(-1, 3)[None, :], n)
    return nodes, w, dw


# ------------------------------------------------------------------------------- VPM
class VPM:
    """Periodic VPM discretisation of EPDiff-H¹ on a uniform grid (d = 1, 2 or 3)."""

    def __init__(self, cells, length, alpha):
        self.cells = tuple(int(c) for c in cells)
        self.length = tuple(float(x) for x in length)
        if len(self.cells) != len(self.length) or len(self.cells) not in (1, 2, 3):
            raise ValueError("cells and length must both have 1, 2 or 3 entries")
        self.d = len(self.cells)
        self.h = tuple(L / n for L, n in zip(self.length, self.cells))
        self.alpha = float(alpha)
        self.ng = int(np.prod(self.cells))
        self.symbol = self._symbol()

    # ---- Helmholtz operator H = M + α²K (P1 / Q1 finite elements)
    def _axis_symbols(self, a, real_half):
        n, h = self.cells[a], self.h[a]
        j = np.arange(n // 2 + 1) if real_half else np.arange(n)
        c = np.cos(2 * np.pi * j / n)
        return h * (4 + 2 * c) / 6, (2 - 2 * c) / h

    def _symbol(self):
        a2 = self.alpha**2
        if self.d == 1:
            m, k = self._axis_symbols(0, True)
            return m + a2 * k
        if self.d == 2:
            m1, k1 = self._axis_symbols(0, False)      # full axis 0, half (rfft) axis 1
            m2, k2 = self._axis_symbols(1, True)
            m1, k1 = m1[:, None], k1[:, None]
            return m1 * m2 + a2 * (k1 * m2 + m1 * k2)
        m1, k1 = self._axis_symbols(0, False)          # full axes 0, 1, half (rfft) axis 2
        m2, k2 = self._axis_symbols(1, False)
        m3, k3 = self._axis_symbols(2, True)
        m1, k1 = m1[:, None, None], k1[:, None, None]
        m2, k2 = m2[None, :, None], k2[None, :, None]
        return m1 * m2 * m3 + a2 * (k1 * m2 * m3 + m1 * k2 * m3 + m1 * m2 * k3)

    def solve(self, b):
        """u = H⁻¹ b for b of shape (d, *cells), by real FFT and division by the symbol."""
        axes = tuple(range(1, self.d + 1))
        return np.fft.irfftn(np.fft.rfftn(b, axes=axes) / self.symbol, s=self.cells, axes=axes)

    def apply_h(self, u):
        """H u by the explicit stencils (used only by the self-test)."""
        def m_ax(v, a):
            h = self.h[a]
            return h * (np.roll(v, 1, a) + 4 * v + np.roll(v, -1, a)) / 6

        def k_ax(v, a):
            h = self.h[a]
            return (2 * v - np.roll(v, 1, a) - np.roll(v, -1, a)) / h

        a2 = self.alpha**2
        out = np.empty_like(u)
        for c in range(u.shape[0]):
            v = u[c]
            if self.d == 1:
                out[c] = m_ax(v, 0) + a2 * k_ax(v, 0)
            elif self.d == 2:
                out[c] = m_ax(m_ax(v, 0), 1) + a2 * (k_ax(m_ax(v, 1), 0) + m_ax(k_ax(v, 1), 0))
            else:
                out[c] = (m_ax(m_ax(m_ax(v, 0), 1), 2)
                          + a2 * (k_ax(m_ax(m_ax(v, 1), 2), 0) + m_ax(k_ax(m_ax(v, 2), 1), 0)
                                  + m_ax(m_ax(k_ax(v, 2), 0), 1)))
        return out

    # ---- particle ↔ grid
    def locate(self, q, grads=True):
        """Stencil of each particle: flat node indices (n_p, 4^d), weights and gradients
        (3D with grads=False: no gradients, for gathers of u alone)."""
        q = np.asarray(q, dtype=float).reshape(-1, self.d)
        if self.d == 1:
            nodes, w, dw = cubic_weights(q[:, 0], self.cells[0], self.h[0])
            return nodes, w, (dw,)
        nx, wx, dwx = cubic_weights(q[:, 0], self.cells[0], self.h[0])
        ny, wy, dwy = cubic_weights(q[:, 1], self.cells[1], self.h[1])
        n_p = q.shape[0]
        if self.d == 3:
            return self._locate3(q, (nx, wx, dwx), (ny, wy, dwy), grads)
        idx = (nx[:, :, None] * self.cells[1] + ny[:, None, :]).reshape(n_p, 16)
        w = (wx[:, :, None] * wy[:, None, :]).reshape(n_p, 16)
        gx = (dwx[:, :, None] * wy[:, None, :]).reshape(n_p, 16)
        gy = (wx[:, :, None] * dwy[:, None, :]).reshape(n_p, 16)
        return idx, w, (gx, gy)

    def _locate3(self, q, sx, sy, grads=True):
        """3D stencil: the 4×4×4 = 64 nodes (x-major, z fastest), tensor-product weights
        ψ = wx wy wz and gradients (dwx wy wz, wx dwy wz, wx wy dwz), each (n_p, 64)."""
        (nx, wx, dwx), (ny, wy, dwy) = sx, sy
        nz, wz, dwz = cubic_weights(q[:, 2], self.cells[2], self.h[2])
        n_p = q.shape[0]
        n1, n2 = self.cells[1], self.cells[2]
        idx = ((nx[:, :, None, None] * n1 + ny[:, None, :, None]) * n2
               + nz[:, None, None, :]).reshape(n_p, 64)
        wxy = wx[:, :, None] * wy[:, None, :]                            # (n_p, 4, 4)
        w = (wxy[:, :, :, None] * wz[:, None, None, :]).reshape(n_p, 64)
        if not grads:
            return idx, w, None
        gx = ((dwx[:, :, None] * wy[:, None, :])[:, :, :, None]
              * wz[:, None, None, :]).reshape(n_p, 64)
        gy = ((wx[:, :, None] * dwy[:, None, :])[:, :, :, None]
              * wz[:, None, None, :]).reshape(n_p, 64)
        gz = (wxy[:, :, :, None] * dwz[:, None, None, :]).reshape(n_p, 64)
        return idx, w, (gx, gy, gz)

    def spread(self, p, loc):
        """b_k = Σ_β P_β ψ_k(Q_β); returns (d, *cells)."""
        idx, w, _ = loc
        flat = idx.ravel()
        b = np.empty((self.d, self.ng))
        for c in range(self.d):
            b[c] = np.bincount(flat, weights=(w * p[:, c:c + 1]).ravel(), minlength=self.ng)
        return b.reshape((self.d,) + self.cells)

    def gather(self, u, loc, want_a=True):
        """[u]^P (n_p, d) and A (n_p, d, d) with A[β, i, j] = Σ_k u_{k,i} ∂_j ψ_k(Q_β)."""
        idx, w, grads = loc
        n_p = idx.shape[0]
        up = np.empty((n_p, self.d))
        a = np.empty((n_p, self.d, self.d)) if want_a else None
        for i in range(self.d):
            ug = np.take(u[i].ravel(), idx)                  # (n_p, 4^d)
            up[:, i] = np.einsum("ps,ps->p", ug, w)
            if want_a:
                for j in range(self.d):
                    a[:, i, j] = np.einsum("ps,ps->p", ug, grads[j])
        return up, a

    def velocity(self, q, p, loc=None):
        loc = self.locate(q) if loc is None else loc
        return self.solve(self.spread(p, loc))

    def energy(self, q, p):
        """E = ½ b·u (the discrete Hamiltonian ½ bᵀH⁻¹b)."""
        p = np.asarray(p, float).reshape(-1, self.d)
        b = self.spread(p, self.locate(q, grads=False))
        return 0.5 * float(np.sum(b * self.solve(b)))

    # ---- the scheme
    @staticmethod
    def _update(p0, a, dt):
        """P' = P (I + Δt A)⁻¹ row-wise (closed form for d = 1, 2, 3)."""
        if a.shape[1] == 1:
            return p0 / (1.0 + dt * a[:, 0, :])
        if a.shape[1] == 3:
            m = dt * a
            m[:, 0, 0] += 1.0
            m[:, 1, 1] += 1.0
            m[:, 2, 2] += 1.0
            # cofactors c[i][j] of M; M⁻¹ = cᵀ / det, so (P M⁻¹)_j = Σ_i P_i c[j][i] / det
            c = np.empty_like(m)
            for i in range(3):
                i1, i2 = (i + 1) % 3, (i + 2) % 3
                for j in range(3):
                    j1, j2 = (j + 1) % 3, (j + 2) % 3
                    c[:, i, j] = m[:, i1, j1] * m[:, i2, j2] - m[:, i1, j2] * m[:, i2, j1]
            det = m[:, 0, 0] * c[:, 0, 0] + m[:, 0, 1] * c[:, 0, 1] + m[:, 0, 2] * c[:, 0, 2]
            out = np.empty_like(p0)
            for j in range(3):
                out[:, j] = (p0[:, 0] * c[:, j, 0] + p0[:, 1] * c[:, j, 1]
                             + p0[:, 2] * c[:, j, 2]) / det
            return out
        m00, m01 = 1 + dt * a[:, 0, 0], dt * a[:, 0, 1]
        m10, m11 = dt * a[:, 1, 0], 1 + dt * a[:, 1, 1]
        det = m00 * m11 - m01 * m10
        out = np.empty_like(p0)
        out[:, 0] = (p0[:, 0] * m11 - p0[:, 1] * m10) / det
        out[:, 1] = (p0[:, 1] * m00 - p0[:, 0] * m01) / det
        return out

    def step(self, q, p, dt, tol=1e-12, max_iter=100):
        """One symplectic-Euler-A step. Returns (q', p', iterations).

        Raises RuntimeError (with iteration count and residual) when the fixed point does
        not converge within max_iter or diverges."""
        q1, p1, it, _ = self._step(q, p, dt, tol, max_iter)
        return q1, p1, it

    def step_split(self, q, p, dt, tol=1e-12, max_iter=100):
        """The same step with the fixed point solved on the momentum carriers only; the
        zero-momentum particles (P = 0 stays 0 exactly) are then moved with the converged
        velocity u⁽ᵏ⁾, as the Rust integrator moves its passive tracers. Zero momenta add
        exact zeros to the spread, so this is the trajectory of step() (to the sign of zero
        in P). Returns (q', p', iterations)."""
        q = np.asarray(q, float).reshape(-1, self.d)
        p = np.asarray(p, float).reshape(-1, self.d)
        carrier = np.any(p != 0, axis=1)
        qc, pc, it, u = self._step(q[carrier], p[carrier], dt, tol, max_iter)
        q1, p1 = q.copy(), p.copy()
        q1[carrier], p1[carrier] = qc, pc
        tracer = ~carrier
        if np.any(tracer):
            ut, _ = self.gather(u, self.locate(q[tracer], grads=False), want_a=False)
            q1[tracer] = q[tracer] + dt * ut
        return q1, p1, it

    def _step(self, q, p, dt, tol, max_iter):
        q = np.asarray(q, float).reshape(-1, self.d)
        p0 = np.asarray(p, float).reshape(-1, self.d)
        loc = self.locate(q)
        scale = float(np.max(np.abs(p0))) if p0.size else 0.0
        thresh = tol * (scale if scale > 0 else 1.0)
        pk = p0
        first = None
        for it in range(1, max_iter + 1):
            u = self.solve(self.spread(pk, loc))
            up, a = self.gather(u, loc)
            pn = self._update(p0, a, dt)
            r = float(np.max(np.abs(pn - pk)))
            if r <= thresh:
                return q + dt * up, pn, it, u
            first = r if first is None else first
            if not np.isfinite(r) or r > 1e6 * max(first, thresh):
                raise RuntimeError(f"fixed point diverged: iteration {it}, residual {r:.3e}")
            pk = pn
        raise RuntimeError(f"fixed point not converged: {max_iter} iterations, "
                           f"residual {r:.3e} > {thresh:.3e}")

    def run(self, q, p, dt, steps, tol=1e-12, max_iter=100, observer=None):
        q = np.asarray(q, float).reshape(-1, self.d).copy()
        p = np.asarray(p, float).reshape(-1, self.d).copy()
        iters = []
        for n in range(steps):
            try:
                q, p, it = self.step(q, p, dt, tol, max_iter)
            except RuntimeError as e:
                raise RuntimeError(f"step {n + 1} (t = {(n + 1) * dt:g}): {e}") from None
            iters.append(it)
            if observer:
                observer(n + 1, q, p)
        return q, p, iters


class SparseVPM(VPM):
    """The same scheme with the particle–grid maps as scipy.sparse matrices: per step (Q is
    fixed within the fixed point) the interpolation matrix W (n_p × n_g, 4^d entries a row,
    W_βk = ψ_k(Q_β)) and the gradient matrices G_j (∂_j ψ_k(Q_β)) are assembled in CSR form;
    then b = Wᵀ P, [u]^P = W u and A_ij = G_j u_i are sparse products. This is the
    "sparse-matrix NumPy step" issue #23 names as its reference (≈ 8.6 s per step at 32³);
    the plain class above gathers with np.take and spreads with np.bincount instead."""

    def locate(self, q, grads=True):
        from scipy import sparse

        idx, w, g = super().locate(q, grads)
        n_p, width = idx.shape
        indptr = np.arange(0, n_p * width + 1, width)
        cols = idx.ravel()

        def csr(vals):
            return sparse.csr_matrix((vals.ravel(), cols, indptr), shape=(n_p, self.ng))

        wm = csr(w)
        return wm, wm.T.tocsr(), None if g is None else tuple(csr(gj) for gj in g)

    def spread(self, p, loc):
        _, wt, _ = loc
        return np.stack([wt @ p[:, c] for c in range(self.d)]).reshape((self.d,) + self.cells)

    def gather(self, u, loc, want_a=True):
        wm, _, grads = loc
        n_p = wm.shape[0]
        up = np.empty((n_p, self.d))
        a = np.empty((n_p, self.d, self.d)) if want_a else None
        for i in range(self.d):
            ui = u[i].ravel()
            up[:, i] = wm @ ui
            if want_a:
                for j in range(self.d):
                    a[:, i, j] = grads[j] @ ui
        return up, a


# ------------------------------------------------------------------------------ scenes
def fig8_scene(n=128, box=(0.25, 0.5, 0.25, 0.75)):
    """[0,1)², n² grid, 2×2 particles per cell at offsets (j + ½)/2 · h, top-hat momentum
    m = (1, 0) on a < x < b, c < y < d; P_β = m(Q_β) · h²/4 (momentum × particle area)."""
    h = 1.0 / n
    g = (np.arange(2 * n) + 0.5) * h / 2
    x, y = np.meshgrid(g, g, indexing="ij")
    q = np.stack([x.ravel(), y.ravel()], axis=1)
    a, b, c, d = box
    inside = (q[:, 0] > a) & (q[:, 0] < b) & (q[:, 1] > c) & (q[:, 1] < d)
    p = np.zeros_like(q)
    p[inside, 0] = h * h / 4
    return q, p


def sheet3d_scene(n=32):
    """The case of benches/sheet3d_step.rs: [0,1)³, n³ grid, (2n)³ lattice particles at
    ((i, j, k) + ½)/(2n), in the Rust bench's order (x fastest, z slowest); momentum
    (vol, 0, 0), vol = (1/2n)³, on 0.25 < x < 0.5, 0.25 < y, z < 0.75, zero elsewhere."""
    per = 2 * n
    d = 1.0 / per
    g = (np.arange(per) + 0.5) * d
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    q = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    inside = ((q[:, 0] > 0.25) & (q[:, 0] < 0.5) & (q[:, 1] >= 0.25) & (q[:, 1] < 0.75)
              & (q[:, 2] >= 0.25) & (q[:, 2] < 0.75))
    p = np.zeros_like(q)
    p[inside, 0] = d * d * d
    return q, p


def peak_rss_mib():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0    # KiB on Linux


def time_sheet3d(n=32, steps=3, alpha=0.2, dt=1e-3, tol=1e-12, split=False, breakdown=True,
                 sparse=False):
    """Median wall time per step of the 3D sheet case (after one warm-up step), every
    particle moved: by the fixed point on all particles (default, the plain baseline) or,
    split=True, on the carriers with the others moved afterwards (step_split)."""
    vpm = (SparseVPM if sparse else VPM)((n, n, n), (1.0, 1.0, 1.0), alpha)
    q, p = sheet3d_scene(n)
    step = vpm.step_split if split else vpm.step
    e0 = vpm.energy(q, p)
    q, p, it0 = step(q, p, dt, tol)                    # warm-up
    times, cpu, iters = [], [], []
    for _ in range(steps):
        t0, c0 = time.perf_counter(), time.process_time()
        q, p, it = step(q, p, dt, tol)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        iters.append(it)
    e1 = vpm.energy(q, p)
    peak = peak_rss_mib()                              # of the steps (before the breakdown)
    parts = {}
    if breakdown:                                      # one iteration's passes, all particles
        rs = []
        for _ in range(3):
            t0 = time.perf_counter()
            loc = vpm.locate(q)
            rs.append(time.perf_counter() - t0)
        parts["locate"] = 1e3 * float(np.median(rs))
        parts.update(pass_times(vpm, p, loc, dt, 3))
        del loc
    return dict(ms_per_step=1e3 * float(np.median(times)), times_ms=[1e3 * t for t in times],
                cpu_over_wall=sum(cpu) / sum(times), iters=iters, warmup_iters=it0,
                parts=parts, n_p=len(q), active=int(np.count_nonzero(np.any(p != 0, axis=1))),
                e0=e0, e1=e1, peak_rss_mib=peak)


def pass_times(vpm, p, loc, dt, reps):
    """Median ms of each pass of one fixed-point iteration (spread, FFT solve, gather of u
    and A, the P update), each timed `reps` times on the previous pass's output."""
    parts, b, u, a = {}, None, None, None
    for name in ["spread", "fft solve", "gather u, A", "P update"]:
        fn = {"spread": lambda: vpm.spread(p, loc), "fft solve": lambda: vpm.solve(b),
              "gather u, A": lambda: vpm.gather(u, loc), "P update": lambda: vpm._update(p, a, dt)}[name]
        rs = []
        for _ in range(reps):
            t0 = time.perf_counter()
            out = fn()
            rs.append(time.perf_counter() - t0)
        parts[name] = 1e3 * float(np.median(rs))
        if name == "spread":
            b = out
        elif name == "fft solve":
            u = out
        elif name == "gather u, A":
            _, a = out
    return parts


def peakon_1d(length=1.0, alpha=0.25, c=1.0, x0=0.3):
    """One particle whose exact periodic-peakon speed is c: P = 2αc tanh(L/2α)."""
    return np.array([[x0]]), np.array([[2 * alpha * c * math.tanh(length / (2 * alpha))]])


def time_fig8(steps=7, n=128, alpha=0.2, dt=1e-3, tol=1e-12):
    vpm = VPM((n, n), (1.0, 1.0), alpha)
    q, p = fig8_scene(n)
    e0 = vpm.energy(q, p)
    times, iters = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        q, p, it = vpm.step(q, p, dt, tol)
        times.append(time.perf_counter() - t0)
        iters.append(it)
    # breakdown of one fixed-point iteration
    loc_t = time.perf_counter()
    loc = vpm.locate(q)
    loc_t = time.perf_counter() - loc_t
    parts = pass_times(vpm, p, loc, dt, 5)
    e1 = vpm.energy(q, p)
    return dict(ms_per_step=1e3 * float(np.median(times)), times_ms=[1e3 * t for t in times],
                iters=iters, locate_ms=1e3 * loc_t, parts=parts, n_p=len(q),
                active=int(np.count_nonzero(np.any(p != 0, axis=1))), e0=e0, e1=e1)


# ---------------------------------------------------------------------------- self-test
def selftest():
    ok = True
    rng = np.random.default_rng(1)

    def check(name, cond, detail):
        nonlocal ok
        ok &= bool(cond)
        print(f"{'PASS' if cond else 'FAIL'}  {name}: {detail}")

    # 1. partition of unity and Σ∇ψ = 0
    x = rng.uniform(-3, 5, 1000)
    _, w, dw = cubic_weights(x, 16, 1 / 16)
    e = max(np.max(np.abs(w.sum(1) - 1)), np.max(np.abs(dw.sum(1))) / 16)
    check("partition of unity", e < 1e-14, f"max |Σψ−1|, |Σψ'|h = {e:.1e}")
    # derivative = finite difference of the weights (same cell)
    xs = (np.arange(1000) + rng.uniform(0.1, 0.9, 1000)) / 16
    _, w1, dw1 = cubic_weights(xs, 16, 1 / 16)
    _, w2, _ = cubic_weights(xs + 1e-7, 16, 1 / 16)
    e = np.max(np.abs((w2 - w1) / 1e-7 - dw1)) / np.max(np.abs(dw1))
    check("B-spline derivative", e < 1e-5, f"rel. FD mismatch {e:.1e}")

    # 2. FFT Helmholtz inverse = inverse of the FE stencils (1D and 2D, non-square)
    for cells, length in [((24,), (1.3,)), ((12, 20), (1.0, 0.7)),
                          ((6, 8, 10), (1.0, 0.7, 1.3))]:
        vpm = VPM(cells, length, 0.17)
        b = rng.standard_normal((len(cells),) + cells)
        r = np.max(np.abs(vpm.apply_h(vpm.solve(b)) - b))
        check(f"H⁻¹ by FFT, cells {cells}", r < 1e-12, f"max |H H⁻¹b − b| = {r:.1e}")

    # 3. one periodic peakon: speed → (P/2α) coth(L/2α) as h → 0, first order;
    #    L = 1, α = 0.25 (coth 2 = 1.037: the periodic correction is 3.7%, 10× the error
    #    at the finest grid), c = 1, T = 1 (the particle crosses every cell offset), Δt = h/4.
    length, alpha, c = 1.0, 0.25, 1.0
    errs, hs = [], []
    for n in [32, 64, 128, 256]:
        vpm = VPM((n,), (length,), alpha)
        q0, p0 = peakon_1d(length, alpha, c)
        exact = p0[0, 0] / (2 * alpha) / math.tanh(length / (2 * alpha))
        h = length / n
        dt = h / 4
        steps = int(round(1.0 / dt))
        es = []
        qT, pT, iters = vpm.run(q0, p0, dt, steps,
                                observer=lambda k, q, p: es.append(vpm.energy(q, p)))
        speed = (qT[0, 0] - q0[0, 0]) / (steps * dt)
        e0 = vpm.energy(q0, p0)
        es = np.array(es)
        dev = np.max(np.abs(es - e0)) / e0
        half = len(es) // 2
        drift = abs(np.mean(es[half:]) - np.mean(es[:half])) / e0
        errs.append(abs(speed - exact))
        hs.append(h)
        print(f"      n = {n:4d}  α/h = {alpha / h:5.1f}  speed = {speed:.8f}  exact = "
              f"{exact:.8f}  |err| = {errs[-1]:.3e}  max|ΔE|/E = {dev:.2e}  "
              f"drift(halves) = {drift:.1e}  iters/step ≤ {max(iters)}")
        check(f"energy bounded (n = {n})", dev < 0.05 and drift < 0.1 * dev + 1e-12,
              f"max|ΔE|/E {dev:.2e}, mean drift between halves {drift:.1e}")
    orders = [math.log(errs[i] / errs[i + 1]) / math.log(hs[i] / hs[i + 1])
              for i in range(len(errs) - 1)]
    # Richardson (first order) from the two finest grids must match the periodic speed far
    # better than the periodic correction (P/2α)(coth(L/2α) − 1) it is meant to resolve.
    corr = exact * (1 - math.tanh(length / (2 * alpha)))
    extrap = exact - (2 * errs[-1] - errs[-2])          # speeds are below the exact one
    check("peakon speed → (P/2α)coth(L/2α)",
          all(e2 < e1 for e1, e2 in zip(errs, errs[1:])) and min(orders) > 0.8
          and abs(extrap - exact) < 0.05 * corr,
          f"errors {', '.join(f'{e:.2e}' for e in errs)}; orders "
          f"{', '.join(f'{o:.2f}' for o in orders)}; Richardson {extrap:.6f} "
          f"(line speed P/2α = {exact - corr:.6f})")

    # 4. 2D reproduces 1D: a y-uniform sheet of particles (one per node row, P·h_y each)
    n, ny = 32, 8
    vpm1 = VPM((n,), (1.0,), 0.25)
    vpm2 = VPM((n, ny), (1.0, 0.5), 0.25)
    hy = 0.5 / ny
    q1 = np.array([[0.3], [0.55]])
    p1 = np.array([[0.4], [0.15]])
    q2 = np.array([[qx, j * hy] for qx in q1[:, 0] for j in range(ny)])
    p2 = np.array([[px * hy, 0.0] for px in p1[:, 0] for _ in range(ny)])
    a1, b1, _ = vpm1.run(q1, p1, 2e-3, 200)
    a2, b2, _ = vpm2.run(q2, p2, 2e-3, 200)
    e = max(np.max(np.abs(a2[:, 0].reshape(2, ny) - a1)),
            np.max(np.abs(b2[:, 0].reshape(2, ny) / hy - b1)),
            np.max(np.abs(a2[:, 1] - q2[:, 1])), np.max(np.abs(b2[:, 1])))
    check("2D y-uniform sheet = 1D", e < 1e-12, f"max deviation {e:.1e}")

    # 5. the 2D update solves P'(I + ΔtA) = P (residual of the fixed point at convergence)
    vpm = VPM((16, 16), (1.0, 1.0), 0.2)
    q = rng.uniform(0, 1, (50, 2))
    p = rng.standard_normal((50, 2)) * 0.01
    dt = 1e-2
    q1_, p1_, it = vpm.step(q, p, dt, tol=1e-14)
    loc = vpm.locate(q)
    _, a = vpm.gather(vpm.solve(vpm.spread(p1_, loc)), loc)
    res = np.max(np.abs(p1_ + dt * np.einsum("pi,pij->pj", p1_, a) - p))
    check("2D implicit P equation", res < 1e-13 * np.max(np.abs(p)) * 10,
          f"max |P' + Δt P'A(P') − P| = {res:.1e} after {it} iterations")

    # 6. 3D stencil: Σψ = 1, Σ∇ψ = 0, and A = ∇ of the interpolant [u]^P (central
    #    differences, particles kept inside their cell), non-cubic grid and box
    vpm = VPM((6, 8, 10), (1.0, 0.7, 1.3), 0.2)
    cell = rng.integers(0, 40, (200, 3))
    q = (cell + rng.uniform(0.2, 0.8, (200, 3))) * np.array(vpm.h)
    loc = vpm.locate(q)
    e = max(np.max(np.abs(loc[1].sum(1) - 1)),
            max(np.max(np.abs(g.sum(1))) * h for g, h in zip(loc[2], vpm.h)))
    u = rng.standard_normal((3,) + vpm.cells)
    _, a = vpm.gather(u, loc)
    eps = 1e-6
    fd = np.empty_like(a)
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = eps * vpm.h[j]
        up_, _ = vpm.gather(u, vpm.locate(q + dq), want_a=False)
        um_, _ = vpm.gather(u, vpm.locate(q - dq), want_a=False)
        fd[:, :, j] = (up_ - um_) / (2 * dq[j])
    e2 = np.max(np.abs(fd - a)) / np.max(np.abs(a))
    check("3D stencil", e < 1e-14 and e2 < 1e-7,
          f"max |Σψ−1|, |Σ∇ψ|h = {e:.1e}; rel. |A − FD ∇[u]^P| = {e2:.1e}")

    # 7. 3D reproduces 2D: a z-uniform slab of particles (one per node layer, P·h_z each)
    nz = 4
    hz = 0.4 / nz
    vpm2 = VPM((16, 12), (1.0, 0.8), 0.2)
    vpm3 = VPM((16, 12, nz), (1.0, 0.8, 0.4), 0.2)
    q2 = np.array([[0.31, 0.42], [0.52, 0.37], [0.44, 0.55]])
    p2 = np.array([[0.3, 0.1], [-0.05, 0.2], [0.1, -0.15]])
    q3 = np.array([[x, y, k * hz] for x, y in q2 for k in range(nz)])
    p3 = np.array([[px * hz, py * hz, 0.0] for px, py in p2 for _ in range(nz)])
    a2, b2, _ = vpm2.run(q2, p2, 2e-3, 100)
    a3, b3, _ = vpm3.run(q3, p3, 2e-3, 100)
    e = max(np.max(np.abs(a3[:, :2].reshape(3, nz, 2) - a2[:, None, :])),
            np.max(np.abs(b3[:, :2].reshape(3, nz, 2) / hz - b2[:, None, :])),
            np.max(np.abs(a3[:, 2] - q3[:, 2])), np.max(np.abs(b3[:, 2])))
    check("3D z-uniform slab = 2D", e < 1e-12, f"max deviation {e:.1e}")

    # 8. the 3D update solves P'(I + ΔtA) = P
    vpm = VPM((8, 10, 12), (1.0, 1.2, 0.9), 0.2)
    q = rng.uniform(0, 1, (80, 3))
    p = rng.standard_normal((80, 3)) * 0.01
    dt = 1e-2
    q1_, p1_, it = vpm.step(q, p, dt, tol=1e-14)
    loc = vpm.locate(q)
    _, a = vpm.gather(vpm.solve(vpm.spread(p1_, loc)), loc)
    res = np.max(np.abs(p1_ + dt * np.einsum("pi,pij->pj", p1_, a) - p))
    check("3D implicit P equation", res < 1e-13 * np.max(np.abs(p)) * 10,
          f"max |P' + Δt P'A(P') − P| = {res:.1e} after {it} iterations")

    # 9. the carriers-then-tracers step (step_split) = the all-particle step, sheet at 8³
    vpm = VPM((8, 8, 8), (1.0, 1.0, 1.0), 0.2)
    q, p = sheet3d_scene(8)
    qa, pa, qb, pb = q, p, q, p
    for _ in range(3):
        qa, pa, ia = vpm.step(qa, pa, 1e-3)
        qb, pb, ib = vpm.step_split(qb, pb, 1e-3)
    e = max(np.max(np.abs(qa - qb)), np.max(np.abs(pa - pb)))
    check("3D tracer split = all particles", e <= 1e-17 and ia == ib,
          f"max |Δq|, |Δp| = {e:.1e} after 3 steps ({ia} vs {ib} iterations)")

    # 10. the scipy.sparse maps (SparseVPM) = the np.take / np.bincount ones, sheet at 8³
    try:
        import scipy.sparse  # noqa: F401  (optional: the check is skipped without SciPy)
        sp = SparseVPM((8, 8, 8), (1.0, 1.0, 1.0), 0.2)
    except ImportError:
        sp = None
    if sp is not None:
        qc, pc = q, p
        for _ in range(3):
            qc, pc, ic = sp.step(qc, pc, 1e-3)
        e = max(np.max(np.abs(qa - qc)), np.max(np.abs(pa - pc)) / np.max(np.abs(pa)))
        check("3D sparse-matrix maps = dense stencils", e <= 1e-13 and ia == ic,
              f"max |Δq|, relative |Δp| = {e:.1e} after 3 steps ({ia} vs {ic} iterations)")

    print("ALL PASS" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


# --------------------------------------------------------------------------------- CLI
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("Commands\n--------\n")[1])
    ap.add_argument("--selftest", action="store_true")
    ap.add_argument("--fig8", action="store_true", help="time the Fig 8 scene (default)")
    ap.add_argument("--sheet3d", action="store_true",
                    help="time the 3D sheet case of benches/sheet3d_step.rs (--cells N, default 32)")
    ap.add_argument("--split", action="store_true",
                    help="--sheet3d: fixed point on the carriers, then move the others")
    ap.add_argument("--sparse", action="store_true",
                    help="--sheet3d: the particle-grid maps as scipy.sparse matrices (SparseVPM)")
    ap.add_argument("--init", choices=["fig8", "peakon1d", "sheet3d"], help="write an initial state")
    ap.add_argument("--q", help="positions .npy, shape (n_p, d) float64")
    ap.add_argument("--p", help="momenta .npy, shape (n_p, d) float64")
    ap.add_argument("--cells", type=int, nargs="+", default=None,
                    help="nodes per axis (default 128 128; --sheet3d: N, default 32)")
    ap.add_argument("--length", type=float, nargs="+", default=None,
                    help="box lengths (default 1 per axis)")
    ap.add_argument("--alpha", type=float, default=0.2)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--out-q")
    ap.add_argument("--out-p")
    args = ap.parse_args(argv)

    if args.selftest:
        return selftest()

    if args.sheet3d:
        n = 32 if args.cells is None else args.cells[0]
        r = time_sheet3d(n, steps=3 if args.steps is None else max(args.steps, 1),
                         alpha=args.alpha, dt=args.dt, tol=args.tol, split=args.split,
                         sparse=args.sparse, breakdown=not args.sparse)
        print("scene,n_p,active,grid,mode,ms_per_step_median,iters_per_step,"
              "ns_per_particle_step,peak_rss_MiB,E0,E_end")
        print(f"sheet3d,{r['n_p']},{r['active']},{n}x{n}x{n},"
              f"{'carriers+tracers' if args.split else 'all-particles'}{'-sparse' if args.sparse else ''},"
              f"{r['ms_per_step']:.1f},"
              f"{'/'.join(map(str, r['iters']))},{r['ms_per_step'] * 1e6 / r['n_p']:.0f},"
              f"{r['peak_rss_mib']:.0f},{r['e0']:.12e},{r['e1']:.12e}")
        print("# per-step ms (after 1 warm-up step of " f"{r['warmup_iters']} iterations): "
              + ", ".join(f"{t:.0f}" for t in r["times_ms"])
              + f"; process CPU / wall = {r['cpu_over_wall']:.2f} (threads busy)")
        print("# breakdown (ms, all particles): " + ", ".join(f"{k} {v:.0f}" for k, v in
                                                            r["parts"].items())
              + " (locate once per step; the others once per iteration)")
        print(f"# peak resident of the steps (getrusage ru_maxrss): {r['peak_rss_mib']:.0f} MiB = "
              f"{r['peak_rss_mib'] * 2**20 / r['n_p']:.0f} B/particle; numpy {np.__version__}")
        return 0

    if args.init:
        q, p = {"fig8": fig8_scene, "peakon1d": peakon_1d, "sheet3d": sheet3d_scene}[args.init]()
        np.save(args.out_q or "q.npy", q)
        np.save(args.out_p or "p.npy", p)
        print(f"wrote {q.shape[0]} particles, d = {q.shape[1]}")
        return 0

    if args.q:
        q, p = np.load(args.q), np.load(args.p)
        args.cells = [128, 128] if args.cells is None else args.cells
        d = len(args.cells)
        q = q.reshape(q.shape[0], -1) if q.ndim > 1 else q[:, None]
        p = p.reshape(p.shape[0], -1) if p.ndim > 1 else p[:, None]
        if q.shape[1] != d or p.shape != q.shape:
            raise SystemExit(f"q {q.shape} / p {p.shape} do not match d = {d}")
        vpm = VPM(args.cells, [1.0] * d if args.length is None else args.length, args.alpha)
        steps = 100 if args.steps is None else args.steps
        e0 = vpm.energy(q, p)
        t0 = time.perf_counter()
        qf, pf, iters = vpm.run(q, p, args.dt, steps, args.tol, args.max_iter)
        wall = time.perf_counter() - t0
        e1 = vpm.energy(qf, pf)
        if args.out_q:
            np.save(args.out_q, qf)
        if args.out_p:
            np.save(args.out_p, pf)
        print("n_p,d,steps,dt,wall_s,ms_per_step,iters_total,iters_max,E0,E1")
        print(f"{q.shape[0]},{d},{steps},{args.dt:g},{wall:.4f},{1e3 * wall / max(steps, 1):.3f},"
              f"{sum(iters)},{max(iters, default=0)},{e0:.16e},{e1:.16e}")
        return 0

    # default: Fig 8 timing
    r = time_fig8(steps=7 if args.steps is None else max(args.steps, 5), alpha=args.alpha,
                  dt=args.dt, tol=args.tol)
    print("scene,n_p,active,grid,ms_per_step_median,iters_per_step,ms_per_step_over_iters,E0,E_end")
    it_med = float(np.median(r["iters"]))
    print(f"fig8,{r['n_p']},{r['active']},128x128,{r['ms_per_step']:.1f},"
          f"{'/'.join(map(str, r['iters']))},{r['ms_per_step'] / it_med:.1f},"
          f"{r['e0']:.12e},{r['e1']:.12e}")
    print("# per-step ms: " + ", ".join(f"{t:.1f}" for t in r["times_ms"]))
    print(f"# breakdown (ms): locate {r['locate_ms']:.1f} (once per step); per iteration: "
          + ", ".join(f"{k} {v:.1f}" for k, v in r["parts"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
