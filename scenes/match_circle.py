#!/usr/bin/env python3
"""Write the template and target of scenes/match_circle.toml (no NumPy needed).

A 40-point circle of radius 0.2 about (0.5, 0.5) (the template) and a 61-point three-lobed
shape r = 0.2 (1 + 0.25 cos 3θ) with three concavities (the target), as in Cotter 2008 and
`cargo run --release -p vpm-matching --example curve_match`: NPY float64 arrays of shape
(n, 2), written beside this script as match_circle_template.npy and match_circle_target.npy.
"""

import math
import pathlib
import struct


def write_npy(path, points):
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, 2), }" % len(points)
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        for x, y in points:
            f.write(struct.pack("<2d", x, y))


def shape(n, eps):
    pts = []
    for i in range(n):
        th = 2.0 * math.pi * i / n
        r = 0.2 * (1.0 + eps * math.cos(3.0 * th))
        pts.append((0.5 + r * math.cos(th), 0.5 + r * math.sin(th)))
    return pts


if __name__ == "__main__":
    here = pathlib.Path(__file__).resolve().parent
    write_npy(here / "match_circle_template.npy", shape(40, 0.0))
    write_npy(here / "match_circle_target.npy", shape(61, 0.25))
