#!/usr/bin/env python3
r"""Pseudo-spectral solver for dispersionless Camassa–Holm (EPDiff-H¹ in 1D), periodic.

Equation (α the length scale, period L):

    m_t + u m_x + 2 m u_x = 0,    m = u − α² u_xx.

Discretisation. The state is the real-FFT coefficient vector û_j of u on n equispaced points,
wavenumbers k_j = 2π j / L. With the 2/3 rule (modes |j| ≥ n/3 set to zero) the products
below are alias-free, so this is the Fourier–Galerkin truncation of the equation:

    m̂ = (1 + α² k²) û,   u, u_x, m, m_x  ← inverse FFTs of û, ik û, m̂, ik m̂,
    N = u m_x + 2 m u_x,  dû/dt = −P_{2/3}[N̂] / (1 + α² k²).

For u in the truncated space, ⟨u, u m_x + 2 m u_x⟩ = ∫ (u² m)_x = 0 exactly, so the
semi-discrete scheme conserves E = ½∫ u m = ½∫ u² + α² u_x²; classical RK4 in time
(dt = cfl · Δx / max|u|, fixed).

Problems (work-precision sweeps over n, with dt ∝ Δx, plus a dt sweep at fixed n):

  1. periodic peakon of speed c:  u₀ = c cosh((⟨x−x₀⟩ − L/2)/α) / cosh(L/(2α))
     (= P G_L(x − x₀) with P = 2αc tanh(L/2α)); errors at time T: peak position vs
     x₀ + cT and relative L² error of u vs the translated exact profile;
  2. Fig 5: u₀ = (1 − α²∂²)⁻¹ sech²(x − x₀), α = 1; the first emitted peakon's speed
     (slope of the tracked maximum of u over t ∈ [T/2, T]) vs 2/3;
  3. Fig 7: u₀ = 2 G_L(x − x₁) + 1 G_L(x − x₂) (heights ≈ 1.0 and 0.5, α = 1); phase shift
     of the fast peakon = difference of the intercepts of common-slope lines fitted to the
     global maximum of u before and after the collision. The reference is the same
     measurement on the exact periodic 2-peakon ODE (npeakon.py, DOP853 rtol 1e−13), which
     includes the finite-separation effects; ln 4 is the line value.

The peak position is refined off the grid by maximising the trigonometric interpolant.

Usage:  python spectral_ch.py [--quick] [--repeat 3] [--out results.csv]
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time

import numpy as np
from scipy.optimize import minimize_scalar

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import npeakon  # noqa: E402  (exact periodic N-peakon reference)


class CH1D:
    """Fourier–Galerkin (2/3-dealiased) dispersionless CH on a periodic grid of n points."""

    def __init__(self, n, length, alpha):
        self.n, self.length, self.alpha = n, length, alpha
        self.dx = length / n
        self.x = np.arange(n) * self.dx
        j = np.arange(n // 2 + 1)
        self.k = 2 * np.pi * j / length
        self.mask = (j < n / 3).astype(float)          # 2/3 rule
        self.helm = 1.0 + alpha**2 * self.k**2
        self.ik = 1j * self.k

    def to_hat(self, u):
        return np.fft.rfft(u) * self.mask

    def to_phys(self, uh):
        return np.fft.irfft(uh, self.n)

    def rhs(self, uh):
        irfft, n = np.fft.irfft, self.n
        mh = self.helm * uh
        u, ux = irfft(uh, n), irfft(self.ik * uh, n)
        m, mx = irfft(mh, n), irfft(self.ik * mh, n)
        return -self.mask * np.fft.rfft(u * mx + 2 * m * ux) / self.helm

    def rk4(self, uh, dt, steps, callback=None, every=1):
        """Classical RK4; callback(step, uh) every `every` steps (and at step 0)."""
        f = self.rhs
        if callback:
            callback(0, uh)
        for s in range(1, steps + 1):
            k1 = f(uh)
            k2 = f(uh + 0.5 * dt * k1)
            k3 = f(uh + 0.5 * dt * k2)
            k4 = f(uh + dt * k3)
            uh = uh + (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
            if callback and s % every == 0:
                callback(s, uh)
        return uh

    def energy(self, uh):
        """E = ½ ∫ u m dx (Parseval on the rfft coefficients)."""
        w = np.full(len(uh), 2.0)
        w[0] = 1.0
        if self.n % 2 == 0:
            w[-1] = 1.0
        return 0.5 * self.length / self.n**2 * np.sum(w * self.helm * np.abs(uh) ** 2)

    def eval_at(self, uh, x):
        """Trigonometric interpolant at a point x."""
        w = np.full(len(uh), 2.0)
        w[0] = 1.0
        if self.n % 2 == 0:
            w[-1] = 1.0
        return float(np.real(np.sum(w * uh * np.exp(1j * self.k * x))) / self.n)

    def peak(self, uh, u=None, near=None, window=None):
        """Position and value of the maximum of u (optionally within ±window of `near`),
        refined by maximising the interpolant on [x_i − Δx, x_i + Δx]."""
        if u is None:
            u = self.to_phys(uh)
        if near is None:
            i = int(np.argmax(u))
        else:
            d = np.mod(self.x - near + self.length / 2, self.length) - self.length / 2
            idx = np.nonzero(np.abs(d) <= window)[0]
            i = int(idx[np.argmax(u[idx])])
        xi = self.x[i]
        r = minimize_scalar(lambda x: -self.eval_at(uh, x), bounds=(xi - self.dx, xi + self.dx),
                            method="bounded", options={"xatol": 1e-12 * self.length})
        return r.x, -r.fun


def periodic_peakon_profile(x, x0, c, alpha, length):
    xm = np.mod(x - x0, length)
    return c * np.cosh((xm - length / 2) / alpha) / np.cosh(length / (2 * alpha))


def unwrap_track(xs, length):
    """Unwrap a sequence of periodic positions into a continuous trajectory."""
    return np.unwrap(np.asarray(xs) * 2 * np.pi / length) * length / (2 * np.pi)


def timed(fn, repeat, single_above=5.0):
    """Median wall time of `repeat` runs; a run longer than `single_above` s is not repeated
    (keeps the default command short; such rows are marked runs=1 in the CSV)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if times[0] > single_above:
            break
    out["runs"] = len(times)
    return out, float(np.median(times))


# ------------------------------------------------------------------------- 1. one peakon
def run_peakon(n, cfl, alpha=0.25, length=1.0, c=1.0, t_end=1.0, x0=0.5):
    s = CH1D(n, length, alpha)
    steps = max(1, int(math.ceil(t_end / (cfl * s.dx / c))))
    dt = t_end / steps
    uh0 = s.to_hat(periodic_peakon_profile(s.x, x0, c, alpha, length))
    e0 = s.energy(uh0)
    with np.errstate(all="ignore"):
        uh = s.rk4(uh0, dt, steps)
    if not np.all(np.isfinite(uh)):
        return dict(pos_err=float("nan"), l2=float("nan"), dt=dt, steps=steps,
                    energy_drift=float("nan"))
    xp, _ = s.peak(uh)
    x_exact = np.mod(x0 + c * t_end, length)
    pos_err = abs((xp - x_exact + length / 2) % length - length / 2)
    u_ex = periodic_peakon_profile(s.x, x0 + c * t_end, c, alpha, length)
    l2 = np.linalg.norm(s.to_phys(uh) - u_ex) / np.linalg.norm(u_ex)
    return dict(pos_err=pos_err, l2=l2, dt=dt, steps=steps,
                energy_drift=abs(s.energy(uh) - e0) / e0)


# ------------------------------------------------------------------------- 2. Fig 5
def run_sech2(n, cfl, length=80.0, x0=15.0, t_end=60.0, samples=60):
    """α = 1. The first peakon (height → 2/3) is tracked as the global maximum of u."""
    alpha = 1.0
    s = CH1D(n, length, alpha)
    umax = 1.0                                       # max |u| stays ≤ ~0.7; be safe
    steps = int(math.ceil(t_end / (cfl * s.dx / umax)))
    steps = int(math.ceil(steps / samples)) * samples
    dt = t_end / steps
    m0 = 1.0 / np.cosh(s.x - x0) ** 2
    uh0 = np.fft.rfft(m0) * s.mask / s.helm
    ts, xs, hs = [], [], []

    def cb(step, uh):
        t = step * dt
        if t >= t_end / 2 - 1e-12:
            xp, hp = s.peak(uh)
            ts.append(t)
            xs.append(xp)
            hs.append(hp)

    s.rk4(uh0, dt, steps, callback=cb, every=steps // samples)
    xs = unwrap_track(xs, length)
    speed = np.polyfit(ts, xs, 1)[0]
    return dict(speed=speed, height=hs[-1], dt=dt, steps=steps)


# ------------------------------------------------------------------------- 3. Fig 7
FIG7 = dict(alpha=1.0, length=80.0, x1=10.0, x2=30.0, t_end=80.0, window=8.0, samples=80)


def fit_shift(ts, xs, t_end, window):
    """Common-slope least squares: x = c t + a_pre on t ≤ window, x = c t + a_post on
    t ≥ t_end − window. Returns (a_post − a_pre, c)."""
    ts, xs = np.asarray(ts), np.asarray(xs)
    pre, post = ts <= window + 1e-9, ts >= t_end - window - 1e-9
    sel = pre | post
    a = np.column_stack([ts[sel], pre[sel].astype(float), post[sel].astype(float)])
    coef, *_ = np.linalg.lstsq(a, xs[sel], rcond=None)
    return coef[2] - coef[1], coef[0]


def fig7_sample_times():
    p = FIG7
    return np.linspace(0.0, p["t_end"], p["samples"] + 1)


def fig7_reference():
    """Same measurement on the exact periodic 2-peakon ODE (the max of u is at the particle
    with the larger u(Q_i))."""
    p = FIG7
    q0, p0 = np.array([p["x1"], p["x2"]]), np.array([2.0, 1.0])
    ts = fig7_sample_times()
    sol = npeakon.integrate(q0, p0, p["alpha"], p["t_end"], 1e-13, length=p["length"],
                            t_eval=ts)
    xs = []
    for k in range(len(ts)):
        q, pp = sol.y[:2, k], sol.y[2:, k]
        u = [pp @ npeakon.g_periodic(q[i] - q, p["alpha"], p["length"]) for i in range(2)]
        xs.append(q[int(np.argmax(u))])
    return fit_shift(ts, xs, p["t_end"], p["window"])[0]


def run_fig7(n, cfl):
    p = FIG7
    alpha, length = p["alpha"], p["length"]
    s = CH1D(n, length, alpha)
    steps = int(math.ceil(p["t_end"] / (cfl * s.dx / 1.0)))
    steps = int(math.ceil(steps / p["samples"])) * p["samples"]
    dt = p["t_end"] / steps
    u0 = 2.0 * npeakon.g_periodic(s.x - p["x1"], alpha, length) \
        + 1.0 * npeakon.g_periodic(s.x - p["x2"], alpha, length)
    ts, xs = [], []

    def cb(step, uh):
        xp, _ = s.peak(uh)
        ts.append(step * dt)
        xs.append(xp)

    s.rk4(s.to_hat(u0), dt, steps, callback=cb, every=steps // p["samples"])
    # Only the pre/post windows enter the fit; unwrap within each window separately.
    xs = np.asarray(xs)
    ts = np.asarray(ts)
    pre = ts <= p["window"] + 1e-9
    post = ts >= p["t_end"] - p["window"] - 1e-9
    xs_pre = unwrap_track(xs[pre], length)
    xs_post = unwrap_track(xs[post], length)
    # bring the post window onto the branch continuing x1 + c t (c ≈ 1)
    guess = p["x1"] + ts[post][0]
    xs_post += length * np.round((guess - xs_post[0]) / length)
    tt = np.concatenate([ts[pre], ts[post]])
    xx = np.concatenate([xs_pre, xs_post])
    shift, c = fit_shift(tt, xx, p["t_end"], p["window"])
    c_pre = np.polyfit(ts[pre], xs_pre, 1)[0]       # separate slopes: a speed change across
    c_post = np.polyfit(ts[post], xs_post, 1)[0]    # the collision biases the shift
    return dict(shift=shift, speed=c, c_pre=c_pre, c_post=c_post, dt=dt, steps=steps)


FIELDS = ["problem", "n", "cfl", "dt", "runs", "wall_s", "error", "measured", "exact", "extra"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="small sweeps (seconds)")
    ap.add_argument("--full", action="store_true", help="add n = 4096 (≈ +55 s)")
    ap.add_argument("--out")
    ap.add_argument("--cfl", type=float, default=0.25, help="dt = cfl·Δx/max|u| (n sweeps)")
    args = ap.parse_args(argv)
    rep = args.repeat
    rows = []

    # 1. periodic peakon, α = 0.25, L = 1, c = 1, T = 1 (one period)
    cfl = args.cfl
    for n in ([64, 128, 256, 512, 1024, 2048] if not args.quick else [64, 128, 256]):
        r, wall = timed(lambda: run_peakon(n, cfl), rep)
        rows.append(dict(problem="periodic_peakon", n=n, cfl=cfl, runs=r["runs"], dt=r["dt"], wall_s=wall,
                         error=r["pos_err"], measured=r["l2"], exact=0.0,
                         extra=f"L2rel={r['l2']:.3e};Edrift={r['energy_drift']:.1e}"))
    for cf in ([2.0, 1.0, 0.5, 0.25, 0.125] if not args.quick else [1.0, 0.5]):
        r, wall = timed(lambda: run_peakon(512, cf), rep)
        rows.append(dict(problem="periodic_peakon_dt", n=512, cfl=cf, dt=r["dt"], runs=r["runs"],
                         wall_s=wall, error=r["pos_err"], measured=r["l2"], exact=0.0,
                         extra=f"L2rel={r['l2']:.3e};Edrift={r['energy_drift']:.1e}"))

    big = [256, 512, 1024, 2048] + ([4096] if args.full else [])
    # 2. Fig 5 sech², α = 1, L = 80, T = 60
    for n in (big if not args.quick else [256, 512]):
        r, wall = timed(lambda: run_sech2(n, cfl), rep)
        rows.append(dict(problem="sech2_fig5", n=n, cfl=cfl, runs=r["runs"], dt=r["dt"], wall_s=wall,
                         error=abs(r["speed"] - 2 / 3), measured=r["speed"], exact=2 / 3,
                         extra=f"height={r['height']:.6f}"))

    # 3. Fig 7 overtaking, α = 1, L = 80, T = 80
    ref = fig7_reference()
    for n in (big if not args.quick else [256, 512]):
        r, wall = timed(lambda: run_fig7(n, cfl), rep)
        rows.append(dict(problem="overtaking_fig7", n=n, cfl=cfl, runs=r["runs"], dt=r["dt"], wall_s=wall,
                         error=abs(r["shift"] - ref), measured=r["shift"], exact=ref,
                         extra=f"speed={r['speed']:.6f};c_pre={r['c_pre']:.6f};"
                               f"c_post={r['c_post']:.6f}"))

    w = csv.DictWriter(sys.stdout, fieldnames=FIELDS, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6e}" if isinstance(v, float) else v) for k, v in r.items()})
    if args.out:
        with open(args.out, "w", newline="") as f:
            cw = csv.DictWriter(f, fieldnames=FIELDS)
            cw.writeheader()
            cw.writerows(rows)

    print("\n# summary: observed orders (error ∝ n^−p)")
    for prob in ["periodic_peakon", "sech2_fig5", "overtaking_fig7"]:
        rr = [r for r in rows if r["problem"] == prob]
        for a, b in zip(rr, rr[1:]):
            if a["error"] > 0 and b["error"] > 0:
                p = math.log(a["error"] / b["error"]) / math.log(b["n"] / a["n"])
                print(f"# {prob}: n {a['n']}→{b['n']}: p = {p:.2f}")
    print(f"# Fig 7 reference (exact periodic 2-peakon, same fit): {ref:.9f}; "
          f"ln 4 = {math.log(4):.9f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
