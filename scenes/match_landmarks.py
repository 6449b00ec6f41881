#!/usr/bin/env python3
"""Write the template and target of scenes/match_landmarks.toml (no NumPy needed).

The template: 24 landmarks on a circle of radius 0.15 about (0.5, 0.5). The target: the
template shot with the known momenta P0 = 4e-4 (cos θ (1 + sin(2θ)/2), sin θ) by `vpm run`
on the scene's model, grid and scheme, then displaced by 0.01 (sin 5θ, cos 4θ) (issue #26's
problem). NPY float64 (24, 2) beside this script: match_landmarks_template.npy and
match_landmarks_target.npy. The vpm binary: $VPM, default target/release/vpm.
"""

import math
import os
import pathlib
import struct
import subprocess
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
N = 24


def write_npy(path, points):
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, 2), }" % len(points)
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        for x, y in points:
            f.write(struct.pack("<2d", x, y))


def read_npy(path):
    b = pathlib.Path(path).read_bytes()
    data = b[10 + struct.unpack("<H", b[8:10])[0]:]
    v = struct.unpack("<%dd" % (len(data) // 8), data)
    return [(v[2 * i], v[2 * i + 1]) for i in range(len(v) // 2)]


def main():
    th = [2.0 * math.pi * i / N for i in range(N)]
    template = [(0.5 + 0.15 * math.cos(t), 0.5 + 0.15 * math.sin(t)) for t in th]
    p_true = [(4e-4 * math.cos(t) * (1.0 + 0.5 * math.sin(2.0 * t)), 4e-4 * math.sin(t)) for t in th]
    write_npy(HERE / "match_landmarks_template.npy", template)
    scene = (HERE / "match_landmarks.toml").read_text().split("[matching]")[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        write_npy(tmp / "p.npy", p_true)
        scene += '[initial]\nq_file = "%s"\np_file = "%s"\n[output]\nevery = 50\nfields = ["q"]\n' % (
            HERE / "match_landmarks_template.npy",
            tmp / "p.npy",
        )
        (tmp / "shot.toml").write_text(scene)
        vpm = os.environ.get("VPM", str(HERE.parent / "target/release/vpm"))
        subprocess.run([vpm, "run", str(tmp / "shot.toml"), "--out", str(tmp / "shot"), "--quiet"], check=True)
        shot = read_npy(tmp / "shot/final/q.npy")
    target = [(x + 0.01 * math.sin(5.0 * t), y + 0.01 * math.cos(4.0 * t)) for (x, y), t in zip(shot, th)]
    write_npy(HERE / "match_landmarks_target.npy", target)


if __name__ == "__main__":
    main()
