#!/usr/bin/env python3
"""Dense-kernel surface matching through currents in 3D, the meshless peer of
`vpm match` with `kind = "surfaces"` (issue #26).

The template's vertices q_i in 3D carry momenta p_i and move by the geodesic equations of the
Gaussian kernel K_ij = exp(-|q_i - q_j|^2 / (2 lam^2)) (as `dense_landmarks.py`, here in 3D),
shot by forward Euler over [0, 1] in `steps` steps, with the discrete adjoint of that map.
A face f = (a, b, c) is one Dirac at its centre m_f = (x_a + x_b + x_c)/3 with its area normal
n_f = (x_b - x_a) x (x_c - x_a) / 2; the data term compares the currents with a Gaussian of
width lam_w:

    D = 1/(2 sigma^2) [sum_fg n_f.n_g k(m_f - m_g) - 2 sum_fg n_f.n'_g k(m_f - m'_g)
                       + sum_fg n'_f.n'_g k(m'_f - m'_g)],

and J(p0) = H(q0, p0) + D(q(1)). Every pairwise sum runs in blocks of rows (`--block`), so the
memory is O(block * N), not O(N^2). `--selftest` checks the gradient against central differences
on a coarse mesh with small blocks; the default run times one objective-plus-gradient
evaluation against the number of vertices on the icospheres of the Rust example
`cargo run --release -p vpm-matching --example surface_cost` (a sphere of radius 0.2 at the
box's centre against a lobed sphere; NumPy, one thread unless its BLAS has more).

    OPENBLAS_NUM_THREADS=1 python benches/peers/dense_surfaces.py [--selftest] [--steps 5] [--levels 1 2 3 4 5]

(one BLAS thread: on a shared 2-core host a threaded BLAS ran the 642-vertex case 6x slower).
"""
import argparse
import sys
import time

import numpy as np

BLOCK = 512


def blocks(n, block):
    for s in range(0, n, block):
        yield slice(s, min(n, s + block))


def gauss(a, b, lam):
    """K_ij = exp(-|a_i - b_j|^2 / (2 lam^2)) from matrix products (no (n, m, 3) tensor)."""
    d2 = np.sum(a * a, 1)[:, None] + np.sum(b * b, 1)[None, :] - 2.0 * (a @ b.T)
    return np.exp(-np.maximum(d2, 0.0) / (2 * lam * lam))


def wsum(w, a, b):
    """sum_j w_ij (a_i - b_j)."""
    return w.sum(1)[:, None] * a - w @ b


def rhs(q, p, lam, block):
    dq, dp = np.empty_like(q), np.empty_like(p)
    for i in blocks(len(q), block):
        k = gauss(q[i], q, lam)
        dq[i] = k @ p
        dp[i] = wsum((p[i] @ p.T) * k, q[i], q) / lam**2
    return dq, dp


def rhs_vjp(q, p, a, b, lam, block):
    """(dq/dt, dp/dt) cotangents (a, b) -> (q, p) cotangents (`dense_landmarks.rhs_vjp` by rows,
    each sum over j of a pair's difference vector written as matrix products)."""
    l2 = lam * lam
    gq, gp = np.empty_like(q), np.empty_like(p)
    bq = np.sum(b * q, 1)
    for i in blocks(len(q), block):
        k = gauss(q[i], q, lam)
        s = (a[i] @ p.T + p[i] @ a.T) * k                  # (a_i.p_j + a_j.p_i) K_ij
        # (b_i - b_j).(q_i - q_j)
        dbr = bq[i][:, None] - b[i] @ q.T - q[i] @ b.T + bq[None, :]
        w = (p[i] @ p.T) * k / l2
        gp[i] = k @ a + (k * dbr) @ p / l2
        gq[i] = -wsum(s, q[i], q) / l2 + wsum(w, b[i], b) - wsum(w * dbr / l2, q[i], q)
    return gq, gp


def energy(q, p, lam, block):
    e, ge = 0.0, np.empty_like(p)
    for i in blocks(len(q), block):
        kp = gauss(q[i], q, lam) @ p
        e += 0.5 * np.sum(p[i] * kp)
        ge[i] = kp
    return e, ge


def elements(x, faces):
    xa, xb, xc = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return (xa + xb + xc) / 3.0, 0.5 * np.cross(xb - xa, xc - xa)


def pair_sum(ma, na, mb, nb, lam, block, grad):
    """sum_fg na_f.nb_g k(ma_f - mb_g); with `grad`, also d/dna_f and d/dma_f of it."""
    total, gn, gm = 0.0, np.empty_like(na), np.empty_like(ma)
    for i in blocks(len(ma), block):
        k = gauss(ma[i], mb, lam)
        nk = (na[i] @ nb.T) * k
        total += np.sum(nk)
        if grad:
            gn[i] = k @ nb
            gm[i] = -wsum(nk, ma[i], mb) / lam**2
    return total, gn, gm


def currents(x, faces, target, lam_w, sigma, block):
    """D(x) and dD/dx for template vertices x against the target's (centres, normals, self term)."""
    m, n = elements(x, faces)
    mt, nt, tt = target
    ss, gn1, gm1 = pair_sum(m, n, m, n, lam_w, block, True)
    st, gn2, gm2 = pair_sum(m, n, mt, nt, lam_w, block, True)
    s2 = sigma * sigma
    value = (ss - 2 * st + tt) / (2 * s2)
    gn, gm = (gn1 - gn2) / s2, (gm1 - gm2) / s2          # the self sum is symmetric: 2·½
    g = np.zeros_like(x)
    xa, xb, xc = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    for col, other in ((0, np.cross(xb - xc, gn)), (1, np.cross(xc - xa, gn)), (2, np.cross(xa - xb, gn))):
        np.add.at(g, faces[:, col], 0.5 * other + gm / 3.0)
    return value, g


def target_current(y, faces, lam_w, block):
    mt, nt = elements(y, faces)
    tt, _, _ = pair_sum(mt, nt, mt, nt, lam_w, block, False)
    return mt, nt, tt


def objective(q0, p0, faces, target, lam, lam_w, sigma, steps, block):
    dt = 1.0 / steps
    qs, ps = [q0], [p0]
    q, p = q0, p0
    for _ in range(steps):
        dq, dp = rhs(q, p, lam, block)
        q, p = q + dt * dq, p + dt * dp
        qs.append(q)
        ps.append(p)
    e, ge = energy(q0, p0, lam, block)
    d, a = currents(q, faces, target, lam_w, sigma, block)
    b = np.zeros_like(p)
    for n in range(steps - 1, -1, -1):
        gq, gp = rhs_vjp(qs[n], ps[n], a, b, lam, block)
        a, b = a + dt * gq, b + dt * gp
    return e + d, ge + b


def icosphere(level, radius, centre=(0.5, 0.5, 0.5)):
    """The icosahedron refined `level` times, projected onto r = radius(u); faces outward
    (the same vertices and faces as `TriangleMesh::icosphere`)."""
    t = (1 + 5**0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    v = [list(map(float, x)) for x in v]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    for _ in range(level):
        mid = {}

        def split(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                v.append([0.5 * (v[a][k] + v[b][k]) for k in range(3)])
                mid[key] = len(v) - 1
            return mid[key]

        g = []
        for a, b, c in f:
            ab, bc, ca = split(a, b), split(b, c), split(c, a)
            g += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = g
    v = np.array(v)
    u = v / np.linalg.norm(v, axis=1)[:, None]
    return np.asarray(centre) + radius(u)[:, None] * u, np.array(f)


def lobed(u):
    phi, ct = np.arctan2(u[:, 1], u[:, 0]), u[:, 2]
    return 0.2 * (1 + 0.2 * (1 - ct * ct) * np.cos(3 * phi) - 0.1 * ct**3)


def sphere(u):
    return np.full(len(u), 0.2)


def selftest():
    q0, faces = icosphere(1, lambda u: 0.2 * (1 + 0.1 * u[:, 0] - 0.05 * u[:, 1] * u[:, 2]))
    y, _ = icosphere(1, lobed)
    rng = np.random.default_rng(2)
    p0 = 1e-3 * rng.standard_normal(q0.shape)
    lam, lam_w, sigma, steps, block = 0.15, 0.1, 0.1, 4, 7      # blocks that do not divide 42
    target = target_current(y, faces, lam_w, block)
    f = lambda p: objective(q0, p, faces, target, lam, lam_w, sigma, steps, block)
    _, g = f(p0)
    eps, fd = 1e-7, np.zeros_like(p0)
    for idx in np.ndindex(p0.shape):
        pa, pb = p0.copy(), p0.copy()
        pa[idx] += eps
        pb[idx] -= eps
        fd[idx] = (f(pa)[0] - f(pb)[0]) / (2 * eps)
    err = np.max(np.abs(fd - g)) / np.max(np.abs(g))
    # The data term's vertex gradient alone.
    d, gd = currents(q0, faces, target, lam_w, sigma, block)
    fdd = np.zeros_like(q0)
    for idx in np.ndindex(q0.shape):
        qa, qb = q0.copy(), q0.copy()
        qa[idx] += eps
        qb[idx] -= eps
        fdd[idx] = (currents(qa, faces, target, lam_w, sigma, block)[0]
                    - currents(qb, faces, target, lam_w, sigma, block)[0]) / (2 * eps)
    errd = np.max(np.abs(fdd - gd)) / np.max(np.abs(gd))
    print(f"# selftest: data gradient {errd:.2e}, objective gradient {err:.2e} relative to central differences")
    return err < 1e-6 and errd < 1e-6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selftest", action="store_true")
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--lam", type=float, default=0.1, help="the flow's Gaussian width")
    ap.add_argument("--lam-w", type=float, default=0.1, help="the currents' Gaussian width")
    ap.add_argument("--sigma", type=float, default=0.1)
    ap.add_argument("--block", type=int, default=BLOCK)
    ap.add_argument("--levels", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    args = ap.parse_args()
    if args.selftest:
        sys.exit(0 if selftest() else 1)
    print("vertices,faces,objective_gradient_ms")
    for level in args.levels:
        q0, faces = icosphere(level, sphere)
        y, _ = icosphere(level, lobed)
        target = target_current(y, faces, args.lam_w, args.block)
        n = len(q0)
        p0 = 1e-3 * (q0 - 0.5) / n
        reps = 3 if n <= 2562 else 1
        t = time.perf_counter()
        for _ in range(reps):
            value, _ = objective(q0, p0, faces, target, args.lam, args.lam_w, args.sigma, args.steps, args.block)
        ms = (time.perf_counter() - t) / reps * 1e3
        assert np.isfinite(value)
        print(f"{n},{len(faces)},{ms:.1f}", flush=True)


if __name__ == "__main__":
    main()
