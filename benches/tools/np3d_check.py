#!/usr/bin/env python3
"""Cross-check of the 3D symplectic-Euler-A step: `vpm run` against benches/peers/numpy_vpm.py.

For each case a scene TOML is written (lattice particles, top-hat momentum, fixed point at
tol 1e-12, output.tracers = true so every particle is moved, q and p written every step),
run through `vpm run`, and its step-0 snapshot (q, p) is integrated by the NumPy peer for the
same number of steps. Reported per case: max |Δq| (periodic: the program wraps positions into
the box, the peer does not) and max |Δp| / max |p| over all particles and all steps.

    python benches/tools/np3d_check.py [--vpm target/release/vpm] [--steps 10] [--keep DIR]

Exit status 1 when a case exceeds 1e-12 (q) or 1e-10 (relative p).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "peers"))
from numpy_vpm import VPM  # noqa: E402

CASES = [
    # name, cells, length, per_axis, lower, upper, amplitude, alpha
    ("sheet 8³ (the bench's case at --cells 8)", [8, 8, 8], [1.0, 1.0, 1.0], [16, 16, 16],
     [0.25, 0.25, 0.25], [0.5, 0.75, 0.75], [1.0, 0.0, 0.0], 0.2),
    ("non-cubic 8×10×12 box 1×0.8×1.2, oblique momentum", [8, 10, 12], [1.0, 0.8, 1.2],
     [16, 20, 24], [0.3, 0.2, 0.35], [0.6, 0.5, 0.8], [1.0, 0.5, -0.3], 0.15),
]


def scene_toml(cells, length, per_axis, lower, upper, amp, alpha, dt, steps, tol, predictor):
    f = lambda v: "[" + ", ".join(repr(float(x)) if isinstance(x, float) else str(x)
                                  for x in v) + "]"
    return f"""title = "np3d cross-check"
[model]
name = "epdiff-h1"
alpha = {alpha!r}
[domain]
length = {f(length)}
cells = {f(cells)}
[discretization]
basis = "bspline3"
[particles]
layout = "lattice"
per_axis = {f(per_axis)}
offset = 0.5
jitter = 0.0
[[initial.momentum]]
profile = "tophat"
lower = {f(lower)}
upper = {f(upper)}
amplitude = {f(amp)}
[solver]
kind = "fixed-point"
tol = {tol!r}
max_iter = 100
predictor = "{predictor}"
[time]
scheme = "symplectic-euler-a"
dt = {dt!r}
t_end = {dt * steps!r}
[output]
every = 1
fields = ["q", "p"]
tracers = true
diagnostics = ["energy"]
plots = []
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vpm", default=os.path.join(HERE, "..", "..", "target", "release", "vpm"))
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--predictor", default="quadratic",
                    help="the program's solver.predictor (its default: quadratic; none, linear)")
    ap.add_argument("--keep", help="write the scenes and runs here (default: a temporary folder)")
    args = ap.parse_args()
    root = args.keep or tempfile.mkdtemp(prefix="np3d_check_")
    os.makedirs(root, exist_ok=True)
    ok = True
    print("case,n_p,carriers,steps,max_abs_dq,max_abs_dp,max_abs_p,rel_dp,np_iters")
    for c, (name, cells, length, per_axis, lo, hi, amp, alpha) in enumerate(CASES):
        d = os.path.join(root, f"case{c}")
        os.makedirs(d, exist_ok=True)
        scene = os.path.join(d, "scene.toml")
        with open(scene, "w") as fh:
            fh.write(scene_toml(cells, length, per_axis, lo, hi, amp, alpha, args.dt, args.steps,
                               args.tol, args.predictor))
        run = os.path.join(d, "run")
        subprocess.run([args.vpm, "run", scene, "--out", run, "-q"], check=True)
        snap = lambda k, s: np.load(os.path.join(run, "snapshots", f"{k}_{s:06d}.npy"))
        q, p = snap("q", 0), snap("p", 0)
        vol = np.prod(length) / np.prod(per_axis)
        carriers = np.any(p != 0, axis=1)
        # the program's momentum: amplitude × particle volume on the hat
        assert np.allclose(p[carriers], np.array(amp) * vol, rtol=1e-15, atol=0)
        vpm = VPM(cells, length, alpha)
        L = np.array(length)
        dq = dp = 0.0
        pmax = float(np.max(np.abs(p)))
        iters = []
        for s in range(1, args.steps + 1):
            q, p, it = vpm.step(q, p, args.dt, tol=args.tol)
            iters.append(it)
            qr, pr = snap("q", s), snap("p", s)
            diff = q - qr
            diff -= L * np.round(diff / L)
            dq = max(dq, float(np.max(np.abs(diff))))
            dp = max(dp, float(np.max(np.abs(p - pr))))
            pmax = max(pmax, float(np.max(np.abs(pr))))
        rel = dp / pmax
        ok &= dq <= 1e-12 and rel <= 1e-10
        print(f"\"{name}\",{len(q)},{int(carriers.sum())},{args.steps},{dq:.2e},{dp:.2e},"
              f"{pmax:.3e},{rel:.2e},{'/'.join(map(str, iters))}")
    print("# PASS" if ok else "# FAIL", f"(runs under {root})" if args.keep else "")
    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
