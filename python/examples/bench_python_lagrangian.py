"""Overhead of a Lagrangian written in Python against the same Lagrangian in Rust.

The H^1 Lagrangian (vpm.lagrangians.H1, NumPy FFTs) against the Rust model epdiff-h1 on a
64^2 grid (unit box, alpha = 0.2, a 128^2 lattice whose 0.2 x 0.4 top hat carries
momentum: 1280 particles integrated), symplectic Euler A, fixed point, dt = 1e-3:

    python python/examples/bench_python_lagrangian.py [--steps 200] [--cells 64]

Prints ms per step for both, the Python callbacks per step and their cost, and checks the
two trajectories agree.
"""

import argparse
import time

import numpy as np

import vpm
from vpm.lagrangians import H1

ap = argparse.ArgumentParser()
ap.add_argument("--steps", type=int, default=200)
ap.add_argument("--cells", type=int, default=64)
ap.add_argument("--repeats", type=int, default=3)
args = ap.parse_args()

n, per = args.cells, 2 * args.cells
x = (np.arange(per) + 0.5) / per
q = np.stack(np.meshgrid(x, x, indexing="ij"), axis=-1).reshape(-1, 2)
hat = (q[:, 0] > 0.3) & (q[:, 0] < 0.5) & (q[:, 1] > 0.3) & (q[:, 1] < 0.7)
q = q[hat]
p = np.zeros_like(q)
p[:, 0] = 1.0 / per**2
grid = vpm.Grid([n, n], [1.0, 1.0])


class Counted(H1):
    calls = 0
    seconds = 0.0

    def apply_h(self, u):
        t = time.perf_counter()
        r = super().apply_h(u)
        Counted.calls += 1
        Counted.seconds += time.perf_counter() - t
        return r

    def solve_h(self, b):
        t = time.perf_counter()
        r = super().solve_h(b)
        Counted.calls += 1
        Counted.seconds += time.perf_counter() - t
        return r


def timed(lag):
    best, integ = float("inf"), None
    for _ in range(args.repeats):
        integ = vpm.Integrator(grid, lag, q, p)
        integ.step(1e-3)  # warm-up (pool, FFT plans)
        Counted.calls, Counted.seconds = 0, 0.0
        t = time.perf_counter()
        for _ in range(args.steps):
            integ.step(1e-3)
        best = min(best, (time.perf_counter() - t) / args.steps)
    return best, integ


rust_s, rust = timed(vpm.Model("epdiff-h1", alpha=0.2))
py_s, py = timed(Counted(grid, 0.2))
calls = Counted.calls / args.steps
numpy_s = Counted.seconds / args.steps
print(f"{len(q)} particles, {n}x{n} grid, {args.steps} steps (best of {args.repeats})")
print(f"Rust epdiff-h1:         {rust_s * 1e3:8.3f} ms/step")
print(f"Python H1 (NumPy FFT):  {py_s * 1e3:8.3f} ms/step  ({py_s / rust_s:.2f}x)")
cross = py_s - numpy_s - rust_s  # a lower bound: the Rust FFTs are not done either
print(f"  {calls:.1f} Python calls/step, {numpy_s * 1e3:.3f} ms/step inside them (NumPy FFTs); "
      f"crossing (GIL, copies, layout) >= {cross * 1e3:.3f} ms/step = {cross / max(calls, 1) * 1e6:.0f} us/call")
print(f"  max |q_rust - q_python| = {np.abs(rust.q - py.q).max():.2e}")
