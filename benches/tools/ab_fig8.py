#!/usr/bin/env python3
"""A against B on the Fig 8 step benchmark, pair by pair on one machine.

Runs two builds of `benches/fig8_step.rs` (for example the commit before a change and the
change) alternately, RUNS times each, at each thread count, and prints per case the median
over runs of each run's median ms/step, with the ratio A/B. Usage:

    cargo bench -p vpm --bench fig8_step --no-run   # in each checkout; copy the binaries
    python3 benches/tools/ab_fig8.py A_BIN B_BIN [--runs 3] [--steps 100] [--threads 2 1]
"""
import argparse
import os
import re
import statistics
import subprocess

LINE = re.compile(
    r"fig8 +(?P<case>.+?) \(predictor +(?P<pred>\w+)\): +(?P<n>\d+) particles, median +(?P<ms>[\d.]+) ms/step"
    r".*?(?P<it>[\d.]+) fixed-point iterations/step.*?(?P<ns>[\d.]+) ns/particle/iteration, threads (?P<t>\d+)"
)


def run(binary, steps, threads):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run([binary, "--steps", str(steps)], env=env, capture_output=True, text=True, check=True)
    return {(m["case"].strip(), m["pred"]): m.groupdict() for m in LINE.finditer(out.stdout)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--threads", type=int, nargs="+", default=[2, 1])
    args = ap.parse_args()
    print(f"host cores: {os.cpu_count()}; {args.runs} alternating runs of {args.steps} steps each")
    for t in args.threads:
        res = {"a": [], "b": []}
        for _ in range(args.runs):
            res["a"].append(run(args.a, args.steps, t))
            res["b"].append(run(args.b, args.steps, t))
        print(f"\nthreads {t}: median of the runs' medians, ms/step (ns/particle/iteration)")
        print(f"{'case':<34} {'A':>16} {'B':>16} {'A/B':>6}")
        for key in res["a"][0]:
            ma = statistics.median(float(r[key]["ms"]) for r in res["a"])
            mb = statistics.median(float(r[key]["ms"]) for r in res["b"])
            na = statistics.median(float(r[key]["ns"]) for r in res["a"])
            nb = statistics.median(float(r[key]["ns"]) for r in res["b"])
            name = f"{key[0]} ({key[1]}, {res['a'][0][key]['n']})"
            print(f"{name:<34} {ma:7.3f} ({na:5.1f})  {mb:7.3f} ({nb:5.1f}) {ma / mb:6.2f}")


if __name__ == "__main__":
    main()
