#!/usr/bin/env python3
"""Dense-kernel landmark shooting, the meshless peer of `vpm-matching` (issue #13).

Landmarks q_i in 2D with momenta p_i, Gaussian kernel K_ij = exp(-|q_i - q_j|^2 / (2 lam^2)),
Hamiltonian H = 1/2 sum_ij (p_i . p_j) K_ij, geodesic equations

    dq_i/dt =  sum_j K_ij p_j
    dp_i/dt =  sum_j (p_i . p_j) K_ij (q_i - q_j) / lam^2

shot by forward Euler over [0, 1] in `steps` steps, and the discrete adjoint of that map
(hand-derived vector-Jacobian products, O(N^2) per step like the forward). The objective is
J(p0) = H(q0, p0) + |q(1) - y|^2 / (2 sigma^2). `--selftest` checks the gradient against
central differences; the default run times one objective-plus-gradient evaluation against N
(the same circle of landmarks and step count as the Rust example
`cargo run --release -p vpm-matching --example landmark_cost`). With SciPy installed,
`--lbfgs N` also runs SciPy's L-BFGS-B on a matching problem of N landmarks.

    python benches/peers/dense_landmarks.py [--selftest] [--steps 10] [--sizes 16 64 256 1024 4096]
"""
import argparse
import sys
import time

import numpy as np


def fields(q, p, lam):
    r = q[:, None, :] - q[None, :, :]                      # r_ij = q_i - q_j
    k = np.exp(-np.einsum("ijd,ijd->ij", r, r) / (2 * lam * lam))
    pp = p @ p.T                                            # p_i . p_j
    return r, k, pp


def rhs(q, p, lam):
    r, k, pp = fields(q, p, lam)
    dq = k @ p
    dp = np.einsum("ij,ijd->id", pp * k, r) / lam**2
    return dq, dp


def rhs_vjp(q, p, a, b, lam):
    """(dq/dt, dp/dt) cotangents (a, b) -> (q, p) cotangents."""
    l2 = lam * lam
    r, k, pp = fields(q, p, lam)
    # dq/dt_i = sum_j K_ij p_j
    gp = k @ a
    c = a @ p.T                                             # c_ij = a_i . p_j
    s = (c + c.T) * k
    gq = -np.einsum("ij,ijd->id", s, r) / l2
    # dp/dt_i = sum_j P_ij K_ij r_ij / lam^2, P_ij = p_i . p_j
    db = b[:, None, :] - b[None, :, :]                      # b_i - b_j
    dbr = np.einsum("ijd,ijd->ij", db, r)
    gp += (k * dbr) @ p / l2
    w = pp * k / l2
    gq += np.einsum("ij,ijd->id", w, db) - np.einsum("ij,ijd->id", w * dbr / l2, r)
    return gq, gp


def energy(q, p, lam):
    _, k, pp = fields(q, p, lam)
    return 0.5 * np.sum(pp * k), k @ p


def objective(q0, p0, y, lam, sigma, steps):
    dt = 1.0 / steps
    qs, ps = [q0], [p0]
    q, p = q0, p0
    for _ in range(steps):
        dq, dp = rhs(q, p, lam)
        q, p = q + dt * dq, p + dt * dp
        qs.append(q)
        ps.append(p)
    e, ge = energy(q0, p0, lam)
    data = np.sum((q - y) ** 2) / (2 * sigma**2)
    a, b = (q - y) / sigma**2, np.zeros_like(p)             # cotangent of (q_N, p_N)
    for n in range(steps - 1, -1, -1):
        gq, gp = rhs_vjp(qs[n], ps[n], a, b, lam)
        a, b = a + dt * gq, b + dt * gp
    return e + data, ge + b


def circle(n, amp=0.02):
    th = 2 * np.pi * np.arange(n) / n
    q = np.stack([0.5 + 0.25 * np.cos(th), 0.5 + 0.25 * np.sin(th)], axis=1)
    a = amp / n * (1 + 0.5 * np.cos(3 * th))
    p = np.stack([a * np.cos(th), a * np.sin(th)], axis=1)
    return q, p


def shoot(q, p, lam, steps):
    dt = 1.0 / steps
    for _ in range(steps):
        dq, dp = rhs(q, p, lam)
        q, p = q + dt * dq, p + dt * dp
    return q


def selftest():
    rng = np.random.default_rng(1)
    q0 = rng.random((7, 2))
    p0 = 0.05 * (rng.random((7, 2)) - 0.5)
    y = q0 + 0.03 * (rng.random((7, 2)) - 0.5)
    lam, sigma, steps = 0.2, 0.1, 10
    _, g = objective(q0, p0, y, lam, sigma, steps)
    fd = np.zeros_like(p0)
    eps = 1e-6
    for idx in np.ndindex(p0.shape):
        pa, pb = p0.copy(), p0.copy()
        pa[idx] += eps
        pb[idx] -= eps
        fd[idx] = (objective(q0, pa, y, lam, sigma, steps)[0] - objective(q0, pb, y, lam, sigma, steps)[0]) / (2 * eps)
    err = np.max(np.abs(fd - g)) / np.max(np.abs(g))
    print(f"# selftest: adjoint gradient against central differences, relative error {err:.2e}")
    return err < 1e-6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selftest", action="store_true")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--lam", type=float, default=0.1)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256, 1024, 4096])
    ap.add_argument("--lbfgs", type=int, default=0)
    ap.add_argument("--gtol", type=float, default=1e-6, help="L-BFGS-B: stop at max |grad_i| <= gtol")
    args = ap.parse_args()
    if args.selftest:
        sys.exit(0 if selftest() else 1)
    print("N,shoot_ms,objective_gradient_ms")
    for n in args.sizes:
        q0, p = circle(n)
        y = shoot(q0, p, args.lam, args.steps)
        reps = 5 if n <= 256 else 2
        t = time.perf_counter()
        for _ in range(reps):
            shoot(q0, 0.5 * p, args.lam, args.steps)
        ts = (time.perf_counter() - t) / reps * 1e3
        t = time.perf_counter()
        for _ in range(reps):
            objective(q0, 0.5 * p, y, args.lam, 0.05, args.steps)
        te = (time.perf_counter() - t) / reps * 1e3
        print(f"{n},{ts:.2f},{te:.2f}", flush=True)
    if args.lbfgs:
        from scipy.optimize import minimize  # optional

        q0, p = circle(args.lbfgs)
        y = shoot(q0, p, args.lam, args.steps)
        f = lambda x: objective(q0, x.reshape(-1, 2), y, args.lam, 0.05, args.steps)
        t = time.perf_counter()
        res = minimize(lambda x: (lambda v: (v[0], v[1].ravel()))(f(x)), np.zeros(p.size), jac=True, method="L-BFGS-B",
                       options={"gtol": args.gtol, "ftol": 0.0, "maxiter": 5000})
        print(f"# L-BFGS-B N = {args.lbfgs}: {res.nit} iterations, {res.nfev} evaluations, "
              f"{time.perf_counter() - t:.2f} s, |grad| = {np.linalg.norm(res.jac):.2e} ({res.message})")


if __name__ == "__main__":
    main()
