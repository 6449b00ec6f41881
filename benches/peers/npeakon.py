#!/usr/bin/env python3
r"""Meshless N-peakon particle method for EPDiff-H¹ (dispersionless Camassa–Holm).

The singular solutions m = Σ_i P_i δ(x − Q_i) of m_t + u m_x + 2 m u_x = 0,
m = u − α² u_xx, obey the canonical Hamiltonian system (reference/peakons.md)

    H(Q, P)   = ½ Σ_ij P_i P_j G(Q_i − Q_j),
    dQ_i/dt   =  Σ_j P_j G(Q_i − Q_j)            (= u(Q_i)),
    dP_i/dt   = −P_i Σ_j P_j G'(Q_i − Q_j),      G'(0) := 0,

with the Green's function of (1 − α²∂²):

    line      G(x)   = exp(−|x|/α) / (2α),
    periodic  G_L(x) = cosh((⟨x⟩ − L/2)/α) / (2α sinh(L/(2α))),  ⟨x⟩ = x mod L.

This program integrates it with scipy's solve_ivp(method="DOP853") and measures three
problems (each with a work-precision sweep, wall time = median of `--repeat` runs):

  1. one periodic peakon: Q(T) vs Q(0) + (P/2α) coth(L/2α) T           (sweep over rtol);
  2. Fig 7 overtaking collision on the line, heights 1.0 and 0.5, α = 1: phase shift of
     the fast peakon vs 2α ln(c₁/(c₁−c₂)) = ln 4                       (sweep over rtol);
  3. Fig 5: m₀ = sech²(x − x₀) sampled into N point peakons P_i = m₀(x_i) Δx; the
     asymptotic speed of the first (front) peakon vs 2/3                (sweep over N).

For positive momenta the particles never cross, so on the line the O(N²) sums are done in
O(N) with sorted cumulative sums: for sorted Q,

    S⁻_i = Σ_{j<i} P_j e^{−(Q_i−Q_j)/α},   S⁺_i = Σ_{j>i} P_j e^{−(Q_j−Q_i)/α},
    u(Q_i) = (P_i + S⁻_i + S⁺_i)/(2α),     Σ_j P_j G'(Q_i−Q_j) = −(S⁻_i − S⁺_i)/(2α²).

(`rhs_dense` is the plain O(N²) form; the self-consistency check compares the two.)

Usage:  python npeakon.py [--quick] [--repeat 3] [--out results.csv]
Output: CSV lines `problem,param,value,wall_s,error,...` on stdout, then a summary.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp


# ----------------------------------------------------------------------------- kernels
def g_line(x, alpha):
    """Line Green's function G(x) = exp(−|x|/α)/(2α)."""
    return np.exp(-np.abs(x) / alpha) / (2 * alpha)


def dg_line(x, alpha):
    """G'(x) = −sign(x) exp(−|x|/α)/(2α²), with G'(0) := 0 (np.sign(0) = 0)."""
    return -np.sign(x) * np.exp(-np.abs(x) / alpha) / (2 * alpha**2)


def g_periodic(x, alpha, length):
    """Periodic Green's function G_L(x) = cosh((⟨x⟩−L/2)/α) / (2α sinh(L/2α))."""
    xm = np.mod(x, length)
    return np.cosh((xm - length / 2) / alpha) / (2 * alpha * np.sinh(length / (2 * alpha)))


def dg_periodic(x, alpha, length):
    """G_L'(x) = sinh((⟨x⟩−L/2)/α) / (2α² sinh(L/2α)) for ⟨x⟩ ≠ 0; G_L'(0) := 0."""
    xm = np.mod(x, length)
    d = np.sinh((xm - length / 2) / alpha) / (2 * alpha**2 * np.sinh(length / (2 * alpha)))
    return np.where(xm == 0.0, 0.0, d)


# -------------------------------------------------------------------------- right-hand sides
def rhs_dense(q, p, alpha, length=None):
    """O(N²) right-hand side (dQ/dt, dP/dt) for the line (length=None) or periodic kernel."""
    dx = q[:, None] - q[None, :]
    if length is None:
        g, dg = g_line(dx, alpha), dg_line(dx, alpha)
    else:
        g, dg = g_periodic(dx, alpha, length), dg_periodic(dx, alpha, length)
    return g @ p, -p * (dg @ p)


def rhs_line_fast(q, p, alpha):
    """O(N) line right-hand side for sorted, non-crossing particles (see module docstring).

    Uses S⁻_i = e^{−(Q_i−c)/α} Σ_{j<i} P_j e^{(Q_j−c)/α} (and the mirror image for S⁺),
    with c the centre of the particle range; valid while the range is < ~1400 α (no
    overflow). For positive P the cumulative sums have no cancellation.
    """
    c = 0.5 * (q[0] + q[-1])
    z = (q - c) / alpha
    ep, em = np.exp(z), np.exp(-z)
    a = p * ep
    s_minus = em * (np.cumsum(a) - a)               # Σ_{j<i}
    b = p * em
    s_plus = ep * (np.cumsum(b[::-1])[::-1] - b)    # Σ_{j>i}
    u = (p + s_minus + s_plus) / (2 * alpha)
    return u, p * (s_minus - s_plus) / (2 * alpha**2)


def make_fun(n, alpha, length=None, fast=False):
    """State y = [Q, P] → dy/dt for solve_ivp."""
    def fun(_t, y):
        q, p = y[:n], y[n:]
        if fast:
            dq, dp = rhs_line_fast(q, p, alpha)
        else:
            dq, dp = rhs_dense(q, p, alpha, length)
        return np.concatenate([dq, dp])
    return fun


def hamiltonian(q, p, alpha, length=None):
    dx = q[:, None] - q[None, :]
    g = g_line(dx, alpha) if length is None else g_periodic(dx, alpha, length)
    return 0.5 * p @ g @ p


def integrate(q0, p0, alpha, t_end, rtol, length=None, fast=False, t_eval=None):
    """DOP853 with atol = rtol·1e-3 (positions O(1–100), momenta O(0.01–1))."""
    n = len(q0)
    return solve_ivp(make_fun(n, alpha, length, fast), (0.0, t_end),
                     np.concatenate([q0, p0]), method="DOP853", rtol=rtol,
                     atol=rtol * 1e-3, t_eval=t_eval, dense_output=False)


def timed(fn, repeat):
    """Run fn() `repeat` times; return (last result, median wall seconds)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


# ------------------------------------------------------------------------------ problems
def problem_periodic_one(rtols, repeat, alpha=0.25, length=1.0, speed=1.0, t_end=10.0):
    """One periodic peakon: P = 2αc·tanh(L/2α) so that its speed is exactly c.

    The ODE has dQ/dt = P G_L(0) = (P/2α) coth(L/2α) constant and dP/dt = 0, so DOP853 is
    exact up to round-off; this row checks the kernel normalisation, not the integrator.
    """
    p = 2 * alpha * speed * math.tanh(length / (2 * alpha))
    exact_speed = p / (2 * alpha) / math.tanh(length / (2 * alpha))
    rows = []
    for rtol in rtols:
        sol, wall = timed(lambda: integrate(np.array([0.1]), np.array([p]), alpha, t_end,
                                            rtol, length=length), repeat)
        qT = sol.y[0, -1]
        err = abs(qT - (0.1 + exact_speed * t_end))
        rows.append(dict(problem="periodic_peakon", param="rtol", value=rtol, wall_s=wall,
                         error=err, measured=(qT - 0.1) / t_end, exact=exact_speed,
                         nfev=sol.nfev))
    return rows


def asymptotic_speeds_two(q, p, alpha):
    """Asymptotic speeds of a 2-peakon line solution from its invariants:
    c₁ + c₂ = (P₁+P₂)/(2α), c₁² + c₂² = H/α (each far-apart peakon has H_i = α c_i²)."""
    s = (p[0] + p[1]) / (2 * alpha)
    e = hamiltonian(q, p, alpha) / alpha
    d = math.sqrt(max(2 * e - s * s, 0.0))
    return (s + d) / 2, (s - d) / 2


def overtaking_measure(alpha=1.0, sep=40.0, rtol=1e-13):
    """Fig 7: fast peakon (height 1.0, P = 2α) at 0, slow (height 0.5) at `sep` ahead.

    Asymptotic trajectories: before, x_fast = Q₁(0) + c₁ t (the rear particle); after the
    particles exchange momenta, so the leading maximum of u is the *front* particle:
    x_fast = Q₂(T) − c₁ T + c₁ t for large T. Δ_fast = Q₂(T) − c₁T − Q₁(0), similarly
    Δ_slow = Q₁(T) − c₂T − Q₂(0). With sep = 40α the exponential tails are ~e^{−40}.
    Returns (Δ_fast, Δ_slow, exact Δ_fast, exact Δ_slow, solution).
    """
    q0 = np.array([0.0, sep])
    p0 = np.array([2 * alpha * 1.0, 2 * alpha * 0.5])
    c1, c2 = asymptotic_speeds_two(q0, p0, alpha)
    t_end = 2 * sep / (c1 - c2)       # collision at ≈ sep/(c1−c2), then separate by sep again
    sol = integrate(q0, p0, alpha, t_end, rtol)
    qT, pT = sol.y[:2, -1], sol.y[2:, -1]
    u_at = np.array([pT @ g_line(qT[i] - qT, alpha) for i in range(2)])   # u at each particle
    assert u_at[1] > u_at[0], "leading maximum should be the front particle after collision"
    d_fast = qT[1] - c1 * t_end - q0[0]
    d_slow = qT[0] - c2 * t_end - q0[1]
    ex_fast = 2 * alpha * math.log(c1 / (c1 - c2))
    ex_slow = 2 * alpha * math.log((c1 - c2) / c2)
    return d_fast, d_slow, ex_fast, ex_slow, sol


def problem_overtaking(rtols, repeat):
    rows = []
    for rtol in rtols:
        (d_fast, d_slow, ex_fast, ex_slow, sol), wall = timed(
            lambda: overtaking_measure(rtol=rtol), repeat)
        rows.append(dict(problem="overtaking_fig7", param="rtol", value=rtol, wall_s=wall,
                         error=abs(d_fast - math.log(4.0)), measured=d_fast, exact=ex_fast,
                         nfev=sol.nfev, slow_shift=d_slow))
    return rows


def sech2_peakons(n, half_width=20.0, x0=0.0):
    """m₀ = sech²(x − x₀) sampled at midpoints of n cells on [x₀−W, x₀+W]: P_i = m₀(x_i)Δx."""
    dx = 2 * half_width / n
    x = x0 - half_width + (np.arange(n) + 0.5) * dx
    return x, dx / np.cosh(x - x0) ** 2


def sech2_measure(n, rtol=1e-10, t_end=60.0, alpha=1.0):
    """Front-peakon speed dQ_N/dt at T (α = 1). By T = 60 the gap to the second peakon
    (speed 2/15) is ≈ 30, so the asymptotic-speed error from the tail is ~e^{−30}."""
    q0, p0 = sech2_peakons(n)
    sol = integrate(q0, p0, alpha, t_end, rtol, fast=True)
    qT, pT = sol.y[:n, -1], sol.y[n:, -1]
    dq, _ = rhs_line_fast(qT, pT, alpha)
    return dq[-1], pT[-1] / (2 * alpha), sol


def problem_sech2(ns, repeat, rtol=1e-10):
    rows = []
    for n in ns:
        (c, c_from_p, sol), wall = timed(lambda: sech2_measure(n, rtol=rtol), repeat)
        rows.append(dict(problem="sech2_fig5", param="N", value=n, wall_s=wall,
                         error=abs(c - 2 / 3), measured=c, exact=2 / 3, nfev=sol.nfev,
                         speed_from_P=c_from_p))
    return rows


def problem_sech2_rtol(rtols, repeat, n=400):
    rows = []
    for rtol in rtols:
        (c, _, sol), wall = timed(lambda: sech2_measure(n, rtol=rtol), repeat)
        rows.append(dict(problem=f"sech2_fig5_N{n}", param="rtol", value=rtol, wall_s=wall,
                         error=abs(c - 2 / 3), measured=c, exact=2 / 3, nfev=sol.nfev))
    return rows


# ------------------------------------------------------------------------------- checks
def self_consistency():
    """Fast O(N) line RHS equals the dense form; H and ΣP are conserved in the Fig 7 run."""
    q, p = sech2_peakons(200)
    a, b = rhs_line_fast(q, p, 1.0), rhs_dense(q, p, 1.0)
    err_rhs = max(np.max(np.abs(a[0] - b[0])), np.max(np.abs(a[1] - b[1])))
    *_, sol = overtaking_measure(rtol=1e-13)
    h = [hamiltonian(sol.y[:2, k], sol.y[2:, k], 1.0) for k in (0, -1)]
    sp = [sol.y[2:, k].sum() for k in (0, -1)]
    return err_rhs, abs(h[1] - h[0]) / abs(h[0]), abs(sp[1] - sp[0])


FIELDS = ["problem", "param", "value", "wall_s", "error", "measured", "exact", "nfev"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timing runs per point (median)")
    ap.add_argument("--quick", action="store_true", help="smaller sweeps")
    ap.add_argument("--out", help="write the rows to this CSV file")
    args = ap.parse_args(argv)

    rtols = [1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13]
    ns = [50, 100, 200, 400, 800, 1600, 3200] if not args.quick else [50, 100, 200]
    rows = []
    rows += problem_periodic_one(rtols, args.repeat)
    rows += problem_overtaking(rtols, args.repeat)
    rows += problem_sech2(ns, args.repeat)
    rows += problem_sech2_rtol([1e-4, 1e-6, 1e-8, 1e-10, 1e-12], args.repeat)

    w = csv.DictWriter(sys.stdout, fieldnames=FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6e}" if isinstance(v, float) else v) for k, v in r.items()})
    if args.out:
        keys = FIELDS + sorted({k for r in rows for k in r} - set(FIELDS))
        with open(args.out, "w", newline="") as f:
            cw = csv.DictWriter(f, fieldnames=keys)
            cw.writeheader()
            cw.writerows(rows)

    err_rhs, dh, dsp = self_consistency()
    sech = [r for r in rows if r["problem"] == "sech2_fig5"]
    print("\n# summary")
    print(f"# fast-vs-dense RHS max diff: {err_rhs:.2e}; Fig 7 run (rtol 1e-13): "
          f"|ΔH|/H = {dh:.2e}, |Δ ΣP| = {dsp:.2e}")
    d = overtaking_measure(rtol=1e-13)
    print(f"# Fig 7: Δ_fast = {d[0]:.12f} (ln 4 = {math.log(4):.12f}), "
          f"Δ_slow = {d[1]:.3e} (exact {d[3]:.3e})")
    for a, b in zip(sech, sech[1:]):
        order = math.log(a["error"] / b["error"]) / math.log(b["value"] / a["value"])
        print(f"# Fig 5: N {a['value']}→{b['value']}: observed order in Δx = {order:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
