#!/usr/bin/env python3
"""Read a run folder's VTK output with VTK's own XML readers and check it.

Usage: python3 driver/tests/vtk_read.py RUN_DIR

RUN_DIR is a folder written by `vpm run SCENE --set output.vtk=true --out RUN_DIR`. For every
step in vtk/run.pvd this reads u_STEP.vti with vtkXMLImageDataReader and particles_STEP.vtp
with vtkXMLPolyDataReader and checks: the point counts (grid nodes from the extent, one
vertex per particle), the arrays u (3 components), P (3), index (Int64, distinct), J when
present (D*D components), finite values; and, for the last step, that the grid velocity
equals final/u.npy (VTK's x-fastest order against the snapshot's axis-1-fastest order) and
the positions, momenta, J and input indices equal final/q.npy, p.npy, j.npy and index.npy
where those exist.

Needs the `vtk` and `numpy` packages (`pip install vtk`); exits 0 when every check passes.
Not run by cargo: the Rust unit tests in driver/src/vtk.rs parse the same binary layout.
"""

import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def read(reader_cls, path):
    r = reader_cls()
    r.SetFileName(path)
    r.Update()
    out = r.GetOutput()
    assert out is not None, f"{path}: the reader returned nothing"
    return out


def array(data, name):
    a = data.GetPointData().GetArray(name)
    assert a is not None, f"no point array {name}"
    return vtk_to_numpy(a)


def check_grid(path):
    img = read(vtk.vtkXMLImageDataReader, path)
    ext = img.GetExtent()
    nodes = (ext[1] - ext[0] + 1) * (ext[3] - ext[2] + 1) * (ext[5] - ext[4] + 1)
    assert img.GetNumberOfPoints() == nodes, f"{path}: {img.GetNumberOfPoints()} points, extent {ext}"
    u = array(img, "u")
    assert u.shape == (nodes, 3), f"{path}: u shape {u.shape}"
    assert np.isfinite(u).all(), f"{path}: non-finite u"
    return nodes, u


def check_particles(path):
    pd = read(vtk.vtkXMLPolyDataReader, path)
    n = pd.GetNumberOfPoints()
    assert pd.GetNumberOfVerts() == n, f"{path}: {pd.GetNumberOfVerts()} verts for {n} points"
    q = vtk_to_numpy(pd.GetPoints().GetData()) if n else np.zeros((0, 3))
    p = array(pd, "P")
    assert p.shape == (n, 3) and np.isfinite(p).all() and np.isfinite(q).all(), f"{path}: P/Q"
    idx = array(pd, "index")
    assert pd.GetPointData().GetArray("index").GetDataType() in (vtk.VTK_LONG_LONG, vtk.VTK_LONG, vtk.VTK_ID_TYPE)
    assert len(np.unique(idx)) == n, f"{path}: indices not distinct"
    j = None
    if pd.GetPointData().GetArray("J") is not None:
        j = array(pd, "J").reshape(n, -1)
        assert j.shape[1] in (1, 4, 9), f"{path}: J has {j.shape[1]} components"
    return n, q, p, j, idx


def main(run):
    vdir = os.path.join(run, "vtk")
    coll = ET.parse(os.path.join(vdir, "run.pvd")).getroot()
    files = [(float(d.get("timestep")), d.get("file")) for d in coll.iter("DataSet")]
    assert files, "run.pvd lists no data sets"
    last = last_u = None
    for t, f in files:
        path = os.path.join(vdir, f)
        if f.endswith(".vti"):
            nodes, u = check_grid(path)
            print(f"{f}: t={t:g} {nodes} nodes, max |u| = {np.abs(u).max():.6g}")
            last_u = (path, u)
        else:
            last = (path,) + check_particles(path)
            print(f"{f}: t={t:g} {last[1]} particles" + ("" if last[4] is None else f", J {last[4].shape[1]} comps"))
    f = os.path.join(run, "final", "u.npy")
    if last_u is not None and os.path.exists(f):
        path, u = last_u
        want = np.load(f)
        d = want.shape[-1] if want.ndim > 1 else 1
        # The snapshot is [i0, i1, ..., component]; VTK's points run with axis 0 fastest.
        got = u[:, :d].reshape(want.shape[-2::-1] + (d,)) if want.ndim > 1 else u[:, 0]
        if want.ndim > 1:
            got = got.transpose(tuple(range(want.ndim - 2, -1, -1)) + (want.ndim - 1,))
        assert np.array_equal(got.reshape(want.shape), want), f"{path}: u differs from final/u.npy"
        print(f"final/u.npy equals the last .vti {want.shape}")
    if last is not None:
        path, n, q, p, j, idx = last
        f = os.path.join(run, "final", "index.npy")
        if os.path.exists(f):
            assert np.array_equal(idx, np.load(f)), f"{path}: index differs from final/index.npy"
            print("final/index.npy equals the last .vtp index")
        d = None
        for name, got in (("q", q), ("p", p)):
            f = os.path.join(run, "final", f"{name}.npy")
            if os.path.exists(f):
                want = np.load(f).reshape(n, -1)
                d = want.shape[1]
                assert np.array_equal(got[:, :d], want), f"{path}: {name} differs from final/{name}.npy"
                print(f"final/{name}.npy equals the last .vtp ({n}×{d})")
        f = os.path.join(run, "final", "j.npy")
        if j is not None and os.path.exists(f):
            assert np.array_equal(j.ravel(), np.load(f).ravel()), f"{path}: J differs from final/j.npy"
            print("final/j.npy equals the last .vtp J")
    print("vtk_read: all checks passed")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
