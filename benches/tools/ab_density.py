#!/usr/bin/env python3
"""A against B on the density models through `vpm run`, run by run on one machine.

Runs two builds of the `vpm` program alternately on `scenes/swe-hump-2d.toml` and
`scenes/epdiff-potential-2d.toml` (no plots, no fields), RUNS times each, and prints per scene
the median ms/step over the runs (the program's summary: stepping wall time over steps) and
the ratio A/B. Usage:

    python3 benches/tools/ab_density.py VPM_A VPM_B [--runs 5] [--t-end 0.05] [--threads 2]
"""
import argparse
import os
import re
import statistics
import subprocess
import tempfile

SUMMARY = re.compile(r"(?P<steps>\d+) steps in (?P<s>[\d.]+) s")
SCENES = ["swe-hump-2d", "epdiff-potential-2d"]


def run(binary, scene, t_end, threads, out):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    cmd = [binary, "run", os.path.join(root, "scenes", scene + ".toml"), "--out", out,
           "--set", f"time.t_end={t_end}", "--set", "output.plots=[]", "--set", "output.fields=[]"]
    text = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    m = SUMMARY.search(text)
    return 1e3 * float(m["s"]) / int(m["steps"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=0.05)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    print(f"host cores: {os.cpu_count()}; {args.runs} alternating runs to t = {args.t_end}, threads {args.threads}")
    res = {(s, w): [] for s in SCENES for w in "ab"}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.runs):
            for s in SCENES:
                for w, binary in (("a", args.a), ("b", args.b)):
                    res[(s, w)].append(run(binary, s, args.t_end, args.threads, os.path.join(tmp, w + s)))
    print(f"{'scene':<22} {'A ms/step':>10} {'B ms/step':>10} {'A/B':>6}   (runs A | B)")
    for s in SCENES:
        a, b = statistics.median(res[(s, "a")]), statistics.median(res[(s, "b")])
        runs = " ".join(f"{x:.1f}" for x in res[(s, "a")]) + " | " + " ".join(f"{x:.1f}" for x in res[(s, "b")])
        print(f"{s:<22} {a:10.2f} {b:10.2f} {a / b:6.2f}   ({runs})")


if __name__ == "__main__":
    main()
