#!/usr/bin/env python3
"""Cost per particle against the particle count through `vpm run`: the Fig 8 scene on a 512²
grid with every particle moved (`output.tracers = true`), n_p = 2^16 … 2^20 (a lattice of
256² … 1024²). The time per step is the difference of a 24-step and a 4-step run divided
by 20 (start-up and output cancel), the median of REPEATS pairs; the fixed-point
iterations per step are read from diagnostics.csv. Prints one row per size and binary and
writes them as CSV. Usage:

    python3 benches/tools/np_sweep.py OUT.csv BIN [BIN ...] [--repeats 3]
"""
import argparse
import csv
import os
import shutil
import statistics
import subprocess
import tempfile
import time

SCENE = os.path.join(os.path.dirname(__file__), "..", "..", "scenes", "fig08-tophat-2d.toml")
SIDES = [256, 362, 512, 724, 1024]


def run(binary, side, t_end, out):
    shutil.rmtree(out, ignore_errors=True)
    cmd = [binary, "run", SCENE, "--out", out, "--quiet", "--set", "domain.cells=[512,512]",
           "--set", f"particles.per_axis=[{side},{side}]", "--set", 'output.fields=["q"]',
           "--set", "output.tracers=true", "--set", f"time.t_end={t_end}", "--set", "output.plots=[]",
           "--set", 'output.diagnostics=["energy"]', "--set", "output.every=24"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - t0
    with open(os.path.join(out, "diagnostics.csv")) as f:
        rows = list(csv.DictReader(f))
    iters = [float(r["iterations"]) for r in rows[1:] if float(r["iterations"]) > 0]
    return wall, statistics.mean(iters)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("bins", nargs="+")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp()
    rows = []
    for side in SIDES:
        for b in args.bins:
            per_step, its = [], 0.0
            for _ in range(args.repeats):
                short, _ = run(b, side, 0.004, os.path.join(tmp, "s"))
                long, its = run(b, side, 0.024, os.path.join(tmp, "l"))
                per_step.append((long - short) / 20)
            ms = statistics.median(per_step) * 1e3
            n = side * side
            ns = ms * 1e6 / (n * its)
            rows.append({"binary": b, "particles": n, "ms_per_step": f"{ms:.3f}", "iterations": f"{its:.2f}",
                         "ns_per_particle_iteration": f"{ns:.2f}"})
            print(f"{b}: n_p = {n:8d}: {ms:8.3f} ms/step, {its:.2f} iterations, {ns:6.2f} ns/particle/iteration")
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
