#!/usr/bin/env python3
"""Write the template and target meshes of scenes/match_sphere.toml (no NumPy needed).

The template is a sphere of radius 0.2 about (0.5, 0.5, 0.5): the icosahedron refined four
times (2562 vertices, 5120 faces). The target is a lobed sphere at another resolution and
with another triangulation, a latitude-longitude mesh of 48 meridians and 24 bands (1106
vertices, 2208 faces), on the surface

    r(theta, phi) = 0.2 (1 + 0.25 sin^2(theta) cos(3 phi) + 0.15 P2(cos theta)),

three lobes round the z axis and a stretch along it (P2(c) = (3c^2 - 1)/2). Faces of both
turn counter-clockwise seen from outside (outward normals), as currents need. Written beside
this script: match_sphere_template.npy and match_sphere_target.npy (vertices, float64
(n, 3)), match_sphere_template_faces.npy and match_sphere_target_faces.npy (int32 (f, 3)).
"""

import math
import pathlib
import struct

CENTRE = (0.5, 0.5, 0.5)
RADIUS = 0.2


def write_npy(path, rows, descr, fmt):
    header = "{'descr': '%s', 'fortran_order': False, 'shape': (%d, 3), }" % (descr, len(rows))
    header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        for r in rows:
            f.write(struct.pack(fmt, *r))


def icosphere(level):
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(float(c) for c in p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(level):
        mid = {}

        def split(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                v.append(tuple(0.5 * (v[a][k] + v[b][k]) for k in range(3)))
                mid[key] = len(v) - 1
            return mid[key]

        g = []
        for a, b, c in f:
            ab, bc, ca = split(a, b), split(b, c), split(c, a)
            g += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = g
    units = []
    for p in v:
        n = math.sqrt(sum(c * c for c in p))
        units.append(tuple(c / n for c in p))
    return units, f


def latlong(meridians, bands):
    """Unit vectors of a latitude-longitude mesh (poles first and last) and its faces."""
    units = [(0.0, 0.0, 1.0)]
    for i in range(1, bands):
        th = math.pi * i / bands
        for j in range(meridians):
            ph = 2.0 * math.pi * j / meridians
            units.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
    units.append((0.0, 0.0, -1.0))
    south = len(units) - 1

    def ring(i, j):
        return 1 + (i - 1) * meridians + j % meridians

    faces = [(0, ring(1, j), ring(1, j + 1)) for j in range(meridians)]
    for i in range(1, bands - 1):
        for j in range(meridians):
            a, b, c, d = ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)
            faces += [(a, b, c), (a, c, d)]
    faces += [(south, ring(bands - 1, j + 1), ring(bands - 1, j)) for j in range(meridians)]
    return units, faces


def place(units, radius):
    return [tuple(CENTRE[k] + radius(u) * u[k] for k in range(3)) for u in units]


def lobed(u):
    c = u[2]
    phi = math.atan2(u[1], u[0])
    return RADIUS * (1.0 + 0.25 * (1.0 - c * c) * math.cos(3.0 * phi) + 0.15 * (1.5 * c * c - 0.5))


if __name__ == "__main__":
    here = pathlib.Path(__file__).resolve().parent
    units, faces = icosphere(4)
    write_npy(here / "match_sphere_template.npy", place(units, lambda u: RADIUS), "<f8", "<3d")
    write_npy(here / "match_sphere_template_faces.npy", faces, "<i4", "<3i")
    units, faces = latlong(48, 24)
    write_npy(here / "match_sphere_target.npy", place(units, lobed), "<f8", "<3d")
    write_npy(here / "match_sphere_target_faces.npy", faces, "<i4", "<3i")
