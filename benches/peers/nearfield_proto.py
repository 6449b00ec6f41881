#!/usr/bin/env python3
r"""Issue #28 prototype: the near-field correction of 1D EPDiff-H¹ VPM with the mesh part of
the correction moved onto the grid.

Formulations of the particle kernel K_tot (velocity u_tot(x) = Σ_b K_tot(x, Q_b) P_b):
  plain : K_h                     (K_h(x,y) = ψ(x)ᵀ H⁻¹ ψ(y), H = M + α²K, P1, periodic)
  old   : K_h + S (G − K_h)        (today's Rust correction; per-pair K_h from the table g)
  new   : K_h − K_h^S + S G        (K_h^S = ψ(x)ᵀ C_S ψ(y), C_S circulant of g(k) S_n(k));
          mesh part = one FFT solve with symbol 1/σ − Ĉ_S, per pair only S·G.
          variant 'sn'  : S_n(k) = S(|k| h)
          variant 'pre' : S_n(k) = S − (h²/3)(S'' − 2 S'/α)  at r = |k| h

Scheme: symplectic Euler A, fixed point on P' (tol 1e-12 · max|P|, as the Rust `fig5_speed`),
Q' = Q + Δt u_tot(Q) with the last evaluation's velocity. Fig 5: L = 50, α = 1,
cells = 50·n, 2 particles/cell, P = sech²(x − 10)·h/2, Δt = h/5, t_end = 50, samples every
0.1, tallest peak of the mesh velocity H⁻¹b (exponential refinement) fitted over [30, 50].

  python3 nearfield_proto.py validate         # plain/old at 4, 8 (16) per α vs the Rust numbers
  python3 nearfield_proto.py fig5 [--n 4 8 16] [--forms ...]
  python3 nearfield_proto.py kernel           # max |K_tot − G|/G in the switch region
  python3 nearfield_proto.py pj               # P·J, energy, A = ∂x u_tot checks
  python3 nearfield_proto.py cost             # NumPy timings of the pieces
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

L_BOX, ALPHA = 50.0, 1.0


# ------------------------------------------------------------------ switch and exact kernel
def switch(r, r1, rc):
    """(S, S', S'') of the quintic C² switch at r ≥ 0 (arrays)."""
    r = np.asarray(r, float)
    w = rc - r1
    s = (r <= r1).astype(float)
    ds = np.zeros_like(r)
    d2s = np.zeros_like(r)
    inside = np.nonzero((r > r1) & (r < rc))
    t = (r[inside] - r1) / w
    t2 = t * t
    t3 = t2 * t
    s[inside] = 1 - 10 * t3 + 15 * t3 * t - 6 * t3 * t2
    ds[inside] = (-30 * t2 + 60 * t3 - 30 * t2 * t2) / w
    d2s[inside] = (-60 * t + 180 * t2 - 120 * t3) / (w * w)
    return s, ds, d2s


def exact_g(d, alpha=ALPHA, L=L_BOX):
    """Periodic H¹ Green's function G(d) and G'(d) (G'(0) := 0), |d| ≤ L/2."""
    d = np.asarray(d, float)
    r = np.abs(d)
    scale = 1.0 / (2 * alpha * -math.expm1(-L / alpha))
    near = np.exp(-r / alpha)
    far = math.exp(-L / alpha) / near          # e^{-(L - r)/α}, one exponential (as Rust)
    g = (near + far) * scale
    dg = np.sign(d) * (far - near) * scale / alpha
    return g, dg


# ------------------------------------------------------------------------------ the mesh
def cubic_weights(x, n, h):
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


class Model:
    """One resolution and one formulation."""

    def __init__(self, per_alpha, form="plain", variant="sn", rc=None, r1=None,
                 alpha=ALPHA, L=L_BOX):
        self.alpha, self.L = alpha, L
        self.n = per_alpha
        self.N = int(round(L / alpha * per_alpha))
        self.h = L / self.N
        self.form, self.variant = form, variant
        self.rc, self.r1 = rc, r1
        j = np.arange(self.N // 2 + 1)
        c = np.cos(2 * np.pi * j / self.N)
        self.sigma = self.h * (4 + 2 * c) / 6 + alpha**2 * (2 - 2 * c) / self.h
        self.g = np.fft.irfft(1.0 / self.sigma, n=self.N)          # g_k = (H⁻¹)_{k0}
        self.inv = 1.0 / self.sigma
        self.cs = np.zeros(self.N)
        if form == "new":
            k = np.arange(self.N)
            r = np.minimum(k, self.N - k) * self.h
            self.cs = self.g * self.node_switch(r)                 # table of C_S
            self.inv = 1.0 / self.sigma - np.fft.rfft(self.cs).real
        self.ktab = self.g - self.cs if form == "new" else self.g  # table of the mesh kernel

    def node_switch(self, r):
        s, ds, d2s = switch(r, self.r1, self.rc)
        if self.variant == "pre":
            s = s - (self.h**2 / 3) * (d2s - 2 * ds / self.alpha)
        return s

    # ---- grid pieces
    def solve(self, b, inv=None):
        inv = self.inv if inv is None else inv
        return np.fft.irfft(np.fft.rfft(b) * inv, n=self.N)

    def locate(self, q):
        return cubic_weights(q, self.N, self.h)

    def spread(self, p, loc):
        nodes, w, _ = loc
        return np.bincount(nodes.ravel(), weights=(w * p[:, None]).ravel(), minlength=self.N)

    @staticmethod
    def gather(u, loc):
        nodes, w, dw = loc
        ug = u[nodes]
        return np.einsum("ps,ps->p", ug, w), np.einsum("ps,ps->p", ug, dw)

    # ---- pairs within the cutoff (sorted positions, periodic)
    def pairs(self, q):
        """(ia, ib, d) for every ordered pair with |d| ≤ rc (self pairs included), d = Q_a − Q_b
        minimum image."""
        L, rc = self.L, self.rc
        qw = np.mod(q, L)
        perm = np.argsort(qw, kind="stable")
        xs = qw[perm]
        ext = np.concatenate([xs - L, xs, xs + L])
        eidx = np.concatenate([perm, perm, perm])
        lo = np.searchsorted(ext, xs - rc, "left")
        hi = np.searchsorted(ext, xs + rc, "right")
        cnt = hi - lo
        tot = int(cnt.sum())
        start = np.repeat(lo - (np.cumsum(cnt) - cnt), cnt)
        jj = start + np.arange(tot)
        ia = np.repeat(perm, cnt)
        ib = eidx[jj]
        d = np.repeat(xs, cnt) - ext[jj]
        self._seg = (perm, np.cumsum(cnt) - cnt)   # contiguous rows (every row has its self pair)
        return ia, ib, d

    def mesh_pair(self, loc_a, loc_b, tab):
        """Σ_rs w_a(r) w_b(s) tab[n_a(r) − n_b(s)] and its ∂_x (x the first argument)."""
        na, wa, dwa = loc_a
        nb, wb, _ = loc_b
        # node differences n_a(r) − n_b(s) = Δ + r − s (mod N) with Δ the base nodes' difference
        delta = np.mod(na[:, 0] - nb[:, 0], self.N)
        ext = np.concatenate([tab[-3:], tab, tab[:3]])
        off = (np.arange(4)[:, None] - np.arange(4)[None, :]) + 3
        t = ext[delta[:, None, None] + off[None, :, :]]            # (M, 4, 4)
        tw = np.einsum("mrs,ms->mr", t, wb)
        return np.einsum("mr,mr->m", tw, wa), np.einsum("mr,mr->m", tw, dwa)

    def prepare(self, q, loc):
        """Pair entries δK(Q_a, Q_b) and ∂_1 δK for the formulation (none for plain)."""
        if self.form == "plain":
            return None
        ia, ib, d = self.pairs(q)
        r = np.abs(d)
        s, ds, _ = switch(r, self.r1, self.rc)
        G, dG = exact_g(d, self.alpha, self.L)
        sg = np.sign(d)
        if self.form == "old":
            la = tuple(a[ia] for a in loc)
            lb = tuple(a[ib] for a in loc)
            kh, dkh = self.mesh_pair(la, lb, self.g)
            diffk = G - kh
            val = s * diffk
            der = ds * sg * diffk + s * (dG - dkh)
        else:  # new: the per-particle part is S·G alone
            val = s * G
            der = ds * sg * G + s * dG
        return ia, ib, np.stack([val, der]), self._seg

    def near(self, pr, p):
        ia, ib, vd, (perm, starts) = pr
        sums = np.add.reduceat(vd * p[ib], starts, axis=1)
        v = np.empty(p.size)
        a = np.empty(p.size)
        v[perm] = sums[0]
        a[perm] = sums[1]
        return v, a

    def velocity(self, loc, pr, p):
        """u_tot and ∂x u_tot at the particles, and the grid b."""
        b = self.spread(p, loc)
        u = self.solve(b)
        up, a = self.gather(u, loc)
        if pr is not None:
            v, da = self.near(pr, p)
            up = up + v
            a = a + da
        return up, a, b, u

    def energy(self, q, p):
        loc = self.locate(q)
        pr = self.prepare(q, loc)
        b = self.spread(p, loc)
        e = 0.5 * float(b @ self.solve(b))
        if pr is not None:
            v, _ = self.near(pr, p)
            e += 0.5 * float(p @ v)
        return e

    def step(self, q, p, dt, tol=1e-12, max_iter=200, j=None):
        loc = self.locate(q)
        pr = self.prepare(q, loc)
        thresh = tol * float(np.max(np.abs(p)))
        pk = p
        for it in range(1, max_iter + 1):
            up, a, _, _ = self.velocity(loc, pr, pk)
            pn = p / (1.0 + dt * a)
            if float(np.max(np.abs(pn - pk))) <= thresh:
                break
            pk = pn
        else:
            raise RuntimeError("fixed point not converged")
        jn = None
        if j is not None:
            jn = (1.0 + dt * a) * j
        return q + dt * up, pn, it, jn, (loc, pr)

    def kernel(self, x, y):
        """K_tot(x, y) for arrays of points (the formulation's kernel)."""
        lx, ly = self.locate(x), self.locate(y)
        kh, _ = self.mesh_pair(lx, ly, self.ktab)
        if self.form == "plain":
            return kh
        d = x - y
        d = d - self.L * np.round(d / self.L)
        s, _, _ = switch(np.abs(d), self.r1, self.rc)
        G, _ = exact_g(d, self.alpha, self.L)
        if self.form == "old":
            return kh + s * (G - kh)
        return kh + s * G


# --------------------------------------------------------------------------- Fig 5 scene
def peak_exponential(u, h, alpha):
    """Tallest local maximum of a periodic grid array, exponential refinement (as
    peakons::find_peaks with Refine::Exponential)."""
    n = u.size
    um, up = np.roll(u, 1), np.roll(u, -1)
    cand = np.nonzero((u > um) & (u >= up))[0]
    xi = cand * h
    u0, a, b = u[cand], um[cand], up[cand]
    ok = (a > 0) & (b > 0)
    x0 = xi + 0.5 * alpha * np.log(np.where(ok, b / np.where(ok, a, 1), 1.0))
    x0 = np.clip(x0, xi - h, xi + h)
    hgt = b * np.exp((xi + h - x0) / alpha)
    den = a - 2 * u0 + b
    sp = np.where(den < 0, 0.5 * (a - b) / np.where(den < 0, den, 1), 0.0)
    xp, hp = xi + sp * h, u0 - 0.25 * (a - b) * sp
    x = np.where(ok, x0, xp)
    hg = np.where(ok, hgt, hp)
    k = int(np.argmax(hg))           # first of the tallest (stable sort in Rust)
    return float(np.mod(x[k], n * h)), float(hg[k])


def fig5(per_alpha, form="plain", variant="sn", rc=None, r1=None, t_end=50.0,
         window=(30.0, 50.0), track_j=False, verbose=False, dump=None):
    m = Model(per_alpha, form, variant, rc, r1)
    h = m.h
    npart = 2 * m.N
    q = (np.arange(npart) + 0.5) * (h / 2)
    dx = q - 10.0
    dx = dx - L_BOX * np.round(dx / L_BOX)
    p = (1.0 / np.cosh(dx) ** 2) * (h / 2)
    dt = 0.2 * h
    steps = int(round(t_end / dt))
    every = max(1, int(round(0.1 / dt)))
    ts, xs, hs = [], [], []
    prev = None
    t = 0.0
    e0 = m.energy(q, p)
    emax = 0.0
    its = 0
    j = np.ones_like(p) if track_j else None
    pj0 = p.copy()
    pjerr = 0.0

    def sample(t, q, p):
        nonlocal prev
        u = m.solve(m.spread(p, m.locate(q)), 1.0 / m.sigma)     # mesh velocity H⁻¹ b
        x, hg = peak_exponential(u, h, ALPHA)
        hs.append(hg)
        if prev is not None:
            x = x + L_BOX * round((prev - x) / L_BOX)
        prev = x
        ts.append(t)
        xs.append(x)

    sample(t, q, p)
    t0 = time.time()
    for s in range(1, steps + 1):
        q, p, it, j, _ = m.step(q, p, dt, j=j)
        q = np.mod(q, L_BOX)
        its += it
        t += dt
        if track_j:
            pjerr = max(pjerr, float(np.max(np.abs(p * j - pj0)) / np.max(np.abs(pj0))))
        if s % every == 0:
            sample(t, q, p)
            if s % (every * 10) == 0:
                e = m.energy(q, p)
                emax = max(emax, abs(e - e0) / e0)
    ts, xs = np.array(ts), np.array(xs)
    if dump:
        np.savez(dump, t=ts, x=xs, hgt=np.array(hs), q=q, p=p)
    sel = (ts >= window[0]) & (ts <= window[1])
    slope = float(np.polyfit(ts[sel], xs[sel], 1)[0])
    out = dict(n=per_alpha, form=form, variant=variant, rc=rc, r1=r1, speed=slope,
               err=slope - 2.0 / 3.0, steps=steps, iters=its, energy_drift=emax,
               wall=time.time() - t0)
    if track_j:
        out["pj_err"] = pjerr
    if verbose:
        print(json.dumps(out), flush=True)
    return out


def configs(n, which):
    """Switch radii (physical) of the two configurations."""
    h = ALPHA / n
    if which == "cells":
        return 4 * h, 2 * h
    return ALPHA, ALPHA / 2


# ---------------------------------------------------------------------------- commands
DUMP = True
REF = {  # Rust (speed error) at 4, 8, 16 per α
    ("plain", None): [-4.17e-2, -2.17e-2, -1.11e-2],
    ("old", "cells"): [2.30e-3, 1.01e-3, 3.26e-4],
    ("old", "alpha"): [2.30e-3, 5.74e-4, 1.37e-4],
}


def cmd_fig5(ns, forms):
    res = []
    for f in forms:
        form, variant, cfg = f.split(":") if f.count(":") == 2 else (f, "sn", "alpha")
        for n in ns:
            rc, r1 = configs(n, cfg) if form != "plain" else (None, None)
            o = fig5(n, form, variant, rc, r1, dump=DUMP and f"track_{form}_{variant}_{cfg}_{n}.npz")
            o["cfg"] = cfg if form != "plain" else None
            ref = REF.get((form, o["cfg"]))
            if ref and n in (4, 8, 16):
                o["rust_err"] = ref[[4, 8, 16].index(n)]
            print(json.dumps(o), flush=True)
            res.append(o)
    return res


def cmd_kernel(ns=(4, 8, 16), samples=4000, seed=1):
    rng = np.random.default_rng(seed)
    rows = []
    for cfg in ("alpha", "cells"):
        for n in ns:
            rc, r1 = configs(n, cfg)
            x = rng.uniform(0, L_BOX, samples)
            d = rng.uniform(0.0, rc, samples) * rng.choice([-1, 1], samples)
            y = np.mod(x - d, L_BOX)
            G, _ = exact_g(d)
            zones = {"d<r1": np.abs(d) < r1, "switch": (np.abs(d) >= r1) & (np.abs(d) < rc)}
            dfar = rng.uniform(rc, rc + 2 * ALPHA, samples) * rng.choice([-1, 1], samples)
            yf = np.mod(x - dfar, L_BOX)
            Gf, _ = exact_g(dfar)
            for form, variant in (("plain", "sn"), ("old", "sn"), ("new", "sn"), ("new", "pre")):
                m = Model(n, form, variant, rc, r1)
                rel = np.abs(m.kernel(x, y) - G) / G
                relf = np.abs(m.kernel(x, yf) - Gf) / Gf
                row = dict(cfg=cfg, n=n, form=form, variant=variant,
                           **{z: float(rel[mask].max()) for z, mask in zones.items()},
                           beyond_rc=float(relf.max()))
                # the node-switch residual alone: K_h^S − S K_h relative to G in the switch zone
                if form == "new":
                    mz = zones["switch"]
                    lx, ly = m.locate(x[mz]), m.locate(y[mz])
                    khs, _ = m.mesh_pair(lx, ly, m.cs)
                    kh, _ = m.mesh_pair(lx, ly, m.g)
                    s, _, _ = switch(np.abs(d[mz]), r1, rc)
                    row["KhS_minus_SKh"] = float((np.abs(khs - s * kh) / G[mz]).max())
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def cmd_pj(n=8, steps=300):
    """P·J over `steps` Fig 5 steps (from t = 0 and from the peakon state at t = 20) for the
    new formulation; energy; A = ∂x u_tot by central differences at off-particle points."""
    out = []
    for cfg in ("alpha", "cells"):
        for variant in ("sn", "pre"):
            rc, r1 = configs(n, cfg)
            m = Model(n, "new", variant, rc, r1)
            h = m.h
            npart = 2 * m.N
            q = (np.arange(npart) + 0.5) * (h / 2)
            dx = q - 10.0
            p = (1.0 / np.cosh(dx) ** 2) * (h / 2)
            dt = 0.2 * h
            # advance to t = 20 (peakons formed), then check over `steps` steps
            for _ in range(int(round(20 / dt))):
                q, p, *_ = m.step(q, p, dt)
                q = np.mod(q, L_BOX)
            j = np.ones_like(p)
            pj0 = p * j
            e0 = m.energy(q, p)
            pjerr = 0.0
            pjerr_re = 0.0
            emax = 0.0
            for _ in range(steps):
                qn, pn, it, jn, (loc, pr) = m.step(q, p, dt, j=j)
                # J with ∂x u_tot recomputed from the converged P' (not the last iterate)
                _, a_re, _, _ = m.velocity(loc, pr, pn)
                jre = (1 + dt * a_re) * j
                pjerr = max(pjerr, float(np.max(np.abs(pn * jn - pj0) / np.abs(pj0))))
                pjerr_re = max(pjerr_re, float(np.max(np.abs(pn * jre - pj0) / np.abs(pj0))))
                q, p, j = np.mod(qn, L_BOX), pn, jn
                emax = max(emax, abs(m.energy(q, p) - e0) / e0)
            # A vs ∂x u_tot by differences at points x = Q_a + δ (fixed Q, P)
            loc = m.locate(q)
            pr = m.prepare(q, loc)
            b = m.spread(p, loc)
            u = m.solve(b)
            xs = np.mod(q + 0.3 * h, L_BOX)
            eps = 1e-6 * h

            def utot(x):
                lx = m.locate(x)
                um, am = m.gather(u, lx)
                d = x[:, None] - q[None, :]
                d = d - L_BOX * np.round(d / L_BOX)
                s, ds, _ = switch(np.abs(d), r1, rc)
                G, dG = exact_g(d)
                return um + (s * G) @ p, am + (ds * np.sign(d) * G + s * dG) @ p

            sel = np.argsort(-np.abs(p))[:200]
            xs = xs[sel]
            u0, a0 = utot(xs)
            fd = (utot(xs + eps)[0] - utot(xs - eps)[0]) / (2 * eps)
            aerr = float(np.max(np.abs(fd - a0)) / np.max(np.abs(a0)))
            row = dict(cfg=cfg, variant=variant, n=n, steps=steps, pj_rel_max=pjerr,
                       pj_rel_max_recomputed_A=pjerr_re, energy_rel_drift=emax,
                       A_vs_fd_rel=aerr, max_abs_P=float(np.max(np.abs(p))))
            print(json.dumps(row), flush=True)
            out.append(row)
    return out


def cmd_cost(n=16):
    """NumPy timings per application at the Fig 5 peakon state (t = 40)."""
    rows = []
    for cfg in ("alpha", "cells"):
        rc, r1 = configs(n, cfg)
        mp = Model(n, "plain")
        h = mp.h
        q = (np.arange(2 * mp.N) + 0.5) * (h / 2)
        p = (1.0 / np.cosh(q - 10.0) ** 2) * (h / 2)
        dt = 0.2 * h
        for _ in range(int(round(40 / dt))):        # peakon state from the plain scheme
            q, p, *_ = mp.step(q, p, dt)
            q = np.mod(q, L_BOX)
        for form in ("plain", "old", "new"):
            m = Model(n, form, "pre", rc, r1)
            loc = m.locate(q)
            reps = 20
            t0 = time.perf_counter()
            for _ in range(reps):
                pr = m.prepare(q, loc)
            tprep = (time.perf_counter() - t0) / reps
            t0 = time.perf_counter()
            for _ in range(reps):
                m.velocity(loc, pr, p)
            tapp = (time.perf_counter() - t0) / reps
            npairs = 0 if pr is None else int(pr[0].size)
            row = dict(cfg=cfg, n=n, form=form, pairs=npairs,
                       pairs_per_particle=npairs / q.size, prepare_us=tprep * 1e6,
                       apply_us=tapp * 1e6)
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


def flop_model(n, cfg, m_terms=2, width=4, pow_=6):
    """Flops per particle per application (one u_tot, ∂u_tot) of the 1D line sums, counted
    from src/nearfield/line (runs.rs `particle`, mod.rs `prefix`), for today's δK = S(G − K_h)
    and for the new per-particle part S·G alone (same per-cell buckets, or coarse buckets of
    length ≥ w), and of the plain mesh application."""
    rc, r1 = configs(n, cfg)
    h = ALPHA / n
    wc, r1c = (rc - r1) / h, r1 / h
    n_switch = 2 * (math.ceil(wc) + 1)           # buckets overlapping the switch band, 2 sides
    n_flat = 2 * (math.ceil(r1c) + 1)
    n_mesh = 2 * math.ceil(r1c) + 3
    exact_switch = m_terms * pow_ * 6 + m_terms * 6
    mesh_switch = width * pow_ * 5 + width * 6
    flat = m_terms * 8
    mesh_run = 5 * width
    row_old = 1 + 2 * m_terms * pow_ + pow_ * width
    row_new = 1 + 2 * m_terms * pow_
    old = 2 * row_old + n_switch * (exact_switch + mesh_switch) + n_flat * flat + n_mesh * mesh_run
    new_cells = 2 * row_new + n_switch * exact_switch + n_flat * flat + 1
    new_coarse = 2 * row_new + 4 * exact_switch + 4 * flat + 1
    cells = 50 * n
    plain = 2 * width + 4 * width + 3 + 2 * 2.5 * cells * math.log2(cells) / (2 * cells) + 1
    return dict(n=n, cfg=cfg, plain=round(plain), old=old, new_cell_buckets=new_cells,
                new_coarse_buckets=new_coarse, old_over_plain=old / plain,
                new_cells_over_plain=new_cells / plain, new_coarse_over_plain=new_coarse / plain)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cmd", choices=["validate", "fig5", "kernel", "pj", "cost"])
    ap.add_argument("--n", type=int, nargs="+", default=[4, 8, 16])
    ap.add_argument("--forms", nargs="+",
                    default=["new:sn:alpha", "new:pre:alpha", "new:sn:cells", "new:pre:cells"])
    a = ap.parse_args()
    if a.cmd == "validate":
        cmd_fig5(a.n, ["plain:sn:alpha", "old:sn:cells", "old:sn:alpha"])
    elif a.cmd == "fig5":
        cmd_fig5(a.n, a.forms)
    elif a.cmd == "kernel":
        cmd_kernel(tuple(a.n))
    elif a.cmd == "pj":
        cmd_pj()
    else:
        for cfg in ("alpha", "cells"):
            for n in a.n:
                print(json.dumps(flop_model(n, cfg)))
        cmd_cost()


if __name__ == "__main__":
    main()
