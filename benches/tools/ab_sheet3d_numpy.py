#!/usr/bin/env python3
"""The 3D sheet step, vpm against the NumPy peer, alternating in one run (issue #23).

Each round runs `benches/peers/numpy_vpm.py --sheet3d --cells N` (fixed point on every
particle, 1 warm-up step, median of --np-steps) and then the Rust bench
`target/release/deps/sheet3d_step-*` with `-- --cells N --steps S` (its first line: every
particle moved, median of S steps after 3 warm-up steps), and reports each run, the median
of each side over the rounds and their ratio.

    cargo bench -p vpm --bench sheet3d_step --no-run
    python benches/tools/ab_sheet3d_numpy.py [--cells 32] [--rounds 3] [--steps 7] [--np-steps 3]
        [--with-split] [--with-sparse]

RAYON_NUM_THREADS is passed through unchanged (unset: rayon's default, one thread per core).
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))


def newest_bench():
    cands = [f for f in glob.glob(os.path.join(ROOT, "target", "release", "deps", "sheet3d_step-*"))
             if os.access(f, os.X_OK) and not f.endswith(".d")]
    if not cands:
        raise SystemExit("no sheet3d_step binary: cargo bench -p vpm --bench sheet3d_step --no-run")
    return max(cands, key=os.path.getmtime)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=32)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=7, help="Rust bench steps (after 3 warm-up)")
    ap.add_argument("--np-steps", type=int, default=3, help="NumPy steps (after 1 warm-up)")
    ap.add_argument("--with-split", action="store_true",
                    help="also run the peer's --split step (fixed point on the carriers only)")
    ap.add_argument("--with-sparse", action="store_true",
                    help="also run the peer's --sparse step (scipy.sparse particle-grid matrices)")
    ap.add_argument("--bench", default=None, help="the Rust bench binary (default: newest)")
    ap.add_argument("--python", default=sys.executable)
    args = ap.parse_args()
    bench = args.bench or newest_bench()
    peer = os.path.join(ROOT, "benches", "peers", "numpy_vpm.py")
    print(f"# bench {bench}\n# python {args.python}")
    np_ms, sp_ms, sm_ms, rs_ms = [], [], [], []
    modes = [[]] + ([["--split"]] if args.with_split else []) + ([["--sparse"]] if args.with_sparse else [])
    for r in range(args.rounds):
        for mode in modes:
            out = subprocess.run([args.python, peer, "--sheet3d", "--cells", str(args.cells),
                                  "--steps", str(args.np_steps)] + mode,
                                 check=True, capture_output=True, text=True).stdout
            row = out.splitlines()[1].split(",")
            {(): np_ms, ("--split",): sp_ms, ("--sparse",): sm_ms}[tuple(mode)].append(float(row[5]))
            print(f"round {r + 1} numpy{' ' + mode[0] if mode else ''}: {row[5]} ms/step, "
                  f"iterations {row[6]}, peak {row[8]} MiB")
            for line in out.splitlines()[2:]:
                print("   " + line)
        out = subprocess.run([bench, "--cells", str(args.cells), "--steps", str(args.steps)],
                             check=True, capture_output=True, text=True).stdout
        first = out.splitlines()[0]
        m = re.search(r"median ([0-9.]+) ms/step", first)
        rs_ms.append(float(m.group(1)))
        print(f"round {r + 1} vpm:   {first}")
        for line in out.splitlines()[1:]:
            print("   " + line)
        sys.stdout.flush()
    a, b = statistics.median(np_ms), statistics.median(rs_ms)
    print(f"# numpy ms/step: {', '.join(f'{x:.0f}' for x in np_ms)} (median {a:.0f})")
    print(f"# vpm   ms/step: {', '.join(f'{x:.1f}' for x in rs_ms)} (median {b:.1f})")
    print(f"# ratio of medians numpy / vpm = {a / b:.0f}x; per round: "
          + ", ".join(f"{x / y:.0f}" for x, y in zip(np_ms, rs_ms)))
    if sp_ms:
        c = statistics.median(sp_ms)
        print(f"# numpy --split ms/step: {', '.join(f'{x:.0f}' for x in sp_ms)} (median {c:.0f}); "
              f"ratio of medians {c / b:.0f}x; per round: "
              + ", ".join(f"{x / y:.0f}" for x, y in zip(sp_ms, rs_ms)))
    if sm_ms:
        c = statistics.median(sm_ms)
        print(f"# numpy --sparse ms/step: {', '.join(f'{x:.0f}' for x in sm_ms)} (median {c:.0f}); "
              f"ratio of medians {c / b:.0f}x; per round: "
              + ", ".join(f"{x / y:.0f}" for x, y in zip(sm_ms, rs_ms)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
