#!/usr/bin/env python3
"""Write the template, masses and target of scenes/match_swe_2d.toml (no NumPy needed).

The template: 64 fluid particles, one per cell of the scene's 8² grid at a quarter of a cell
from its lower-left node, jittered by a tenth of a cell. Masses: a depth
1 − 0.2 sin²(πx) sin²(πy) times the cell area. The target: the template shot with the known
momenta P0 = m (−(y − ½), x − ½) sin²(πx) sin²(πy) by `vpm run` on the scene's model, grid and
scheme, unwrapped with the shot's images, then displaced by 0.002 (sin 6πy, cos 4πx). NPY
float64 beside this script: match_swe_2d_template.npy (64, 2), match_swe_2d_m.npy (64,) and
match_swe_2d_target.npy (64, 2). The vpm binary: $VPM, default target/release/vpm.
"""

import math
import os
import pathlib
import struct
import subprocess
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
N = 8


def write_npy(path, rows, cols):
    shape = "(%d, %d)" % (len(rows), cols) if cols else "(%d,)" % len(rows)
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': %s, }" % shape
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        for r in rows:
            f.write(struct.pack("<%dd" % cols, *r) if cols else struct.pack("<d", r))


def read_npy(path, code):
    """The rows of a little-endian (n, 2) NPY file of float64 ('d') or int64 ('q')."""
    b = pathlib.Path(path).read_bytes()
    data = b[10 + struct.unpack("<H", b[8:10])[0]:]
    v = struct.unpack("<%d%s" % (len(data) // 8, code), data)
    return [(v[2 * i], v[2 * i + 1]) for i in range(len(v) // 2)]


def bump(x, y):
    return (math.sin(math.pi * x) * math.sin(math.pi * y)) ** 2


def main():
    template = [
        ((i + 0.25 + 0.1 * math.sin(1.7 * i + 0.3 * j)) / N, (j + 0.25 + 0.1 * math.sin(1.3 * j + 0.5 * i)) / N)
        for j in range(N)
        for i in range(N)
    ]
    masses = [(1.0 - 0.2 * bump(x, y)) / (N * N) for x, y in template]
    p_true = [(m * bump(x, y) * (0.5 - y), m * bump(x, y) * (x - 0.5)) for (x, y), m in zip(template, masses)]
    write_npy(HERE / "match_swe_2d_template.npy", template, 2)
    write_npy(HERE / "match_swe_2d_m.npy", masses, 0)
    scene = (HERE / "match_swe_2d.toml").read_text().split("[matching]")[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        write_npy(tmp / "p.npy", p_true, 2)
        scene += '[initial]\nq_file = "%s"\np_file = "%s"\nm_file = "%s"\n[output]\nevery = 8\nfields = ["q"]\n' % (
            HERE / "match_swe_2d_template.npy",
            tmp / "p.npy",
            HERE / "match_swe_2d_m.npy",
        )
        (tmp / "shot.toml").write_text(scene)
        vpm = os.environ.get("VPM", str(HERE.parent / "target/release/vpm"))
        subprocess.run([vpm, "run", str(tmp / "shot.toml"), "--out", str(tmp / "shot"), "--quiet"], check=True)
        shot = read_npy(tmp / "shot/final/q.npy", "d")
        images = read_npy(tmp / "shot/final/images.npy", "q")
    target = [
        (x + ix + 0.002 * math.sin(6.0 * math.pi * y0), y + iy + 0.002 * math.cos(4.0 * math.pi * x0))
        for (x, y), (ix, iy), (x0, y0) in zip(shot, images, template)
    ]
    lo = min(min(p) for p in target)
    hi = max(max(p) for p in target)
    if not (0.01 <= lo and hi <= 0.99):
        raise SystemExit("the target left the box's interior: [%g, %g]" % (lo, hi))
    write_npy(HERE / "match_swe_2d_target.npy", target, 2)


if __name__ == "__main__":
    main()
