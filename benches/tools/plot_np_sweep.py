#!/usr/bin/env python3
"""Plot `np_sweep.py`'s CSV: ns per particle per fixed-point iteration and ms per step
against the particle count, one line per binary. Usage:

    python3 benches/tools/plot_np_sweep.py benches/results/np_sweep.csv benches/results/np_sweep
"""
import csv
import sys
from collections import defaultdict

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src, stem = sys.argv[1], sys.argv[2]
    series = defaultdict(list)
    with open(src) as f:
        for r in csv.DictReader(f):
            series[r["binary"]].append((int(r["particles"]), float(r["ns_per_particle_iteration"]), float(r["ms_per_step"])))
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.6), constrained_layout=True)
    for (name, pts), marker in zip(series.items(), ["o", "s", "^", "d"]):
        pts.sort()
        n = [p[0] for p in pts]
        a.loglog(n, [p[1] for p in pts], marker=marker, label=name)
        b.loglog(n, [p[2] for p in pts], marker=marker, label=name)
    n0 = [p[0] for p in sorted(next(iter(series.values())))]
    ref = sorted(series.values(), key=len)[-1]
    b.loglog(n0, [sorted(ref)[0][2] * x / n0[0] for x in n0], "k:", lw=1, label=r"$\propto n_p$")
    a.set_xlabel("particles $n_p$ (all moved; 512² grid)")
    a.set_ylabel("ns per particle per iteration")
    b.set_xlabel("particles $n_p$ (all moved; 512² grid)")
    b.set_ylabel("ms per step (2 threads)")
    plain = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
    for ax in (a, b):
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(plain)
        ax.tick_params(axis="y", which="minor", labelsize=7)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    a.set_title("cost per particle-iteration", fontsize=10)
    b.set_title("time per step", fontsize=10)
    for ext in ("png", "svg"):
        fig.savefig(f"{stem}.{ext}", dpi=150)


if __name__ == "__main__":
    main()
