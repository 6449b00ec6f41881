"""Three dimensions from Python: vpm.Grid with three cells, the Integrator's arrays (n, 3),
(*cells, 3), (n, 3, 3), steps equal to `vpm run` of the same 3D scene bit for bit, a 3D
scene dict through run_scene, P.J per particle at round-off, the NumPy H1 Lagrangian in 3D
against the Rust model, and clear exceptions for arrays of the wrong shape."""

import subprocess

import numpy as np
import pytest

import vpm
from vpm.lagrangians import H1

CELLS = [8, 6, 4]
LENGTH = [1.0, 0.75, 0.5]


def slab_state(per_axis=(16, 12, 8), length=LENGTH, lower=(0.3, 0.2, 0.15), upper=(0.5, 0.55, 0.35),
               amp=(1.0, 0.0, 0.0), carriers_only=True):
    """A 3D lattice (offset 1/2) with a top-hat slab of momentum: P = m(Q) * volume."""
    h = [l / n for l, n in zip(length, per_axis)]
    axes = [(np.arange(n) + 0.5) * hh for n, hh in zip(per_axis, h)]
    q = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    inside = np.all((q > np.array(lower)) & (q < np.array(upper)), axis=1)
    p = np.zeros_like(q)
    p[inside] = np.array(amp) * np.prod(h)
    if carriers_only:
        return q[inside].copy(), p[inside].copy()
    return q, p


def test_grid_3d():
    grid = vpm.Grid(CELLS, LENGTH)
    assert grid.dim == 3 and grid.cells == CELLS and grid.length == LENGTH
    np.testing.assert_allclose(grid.spacing, [1 / 8, 0.125, 0.125])
    x = grid.coordinates()
    assert x.shape == (8, 6, 4, 3) and x.dtype == np.float64
    np.testing.assert_allclose(x[3, 2, 1], [3 / 8, 2 * 0.75 / 6, 1 * 0.5 / 4])
    assert repr(grid) == "Grid(cells=[8, 6, 4], length=[1.0, 0.75, 0.5])"
    assert vpm.Grid([4, 4, 4]).length == [1.0, 1.0, 1.0]


def test_shapes_and_dtypes_3d():
    grid = vpm.Grid(CELLS, LENGTH)
    q, p = slab_state()
    n = len(q)
    integ = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.2), q, p, track_j=True)
    assert integ.dim == 3 and len(integ) == n and n > 50
    for name, shape in (("q", (n, 3)), ("p", (n, 3)), ("j", (n, 3, 3)), ("u", (8, 6, 4, 3)), ("b", (8, 6, 4, 3))):
        a = getattr(integ, name)
        assert a.shape == shape and a.dtype == np.float64 and a.flags.c_contiguous, name
    np.testing.assert_array_equal(integ.j, np.broadcast_to(np.eye(3), (n, 3, 3)))
    assert integ.images.shape == (n, 3) and integ.images.dtype == np.int64
    assert integ.pj().shape == (n, 3) and integ.momentum().shape == (3,)
    np.testing.assert_allclose(integ.momentum(), p.sum(axis=0), rtol=1e-15)
    assert integ.m is None and integ.rho is None
    traj = integ.run(1e-3, 4, every=2, record=("q", "p", "u", "j", "pj"))
    assert len(traj) == 3 and traj.q.shape == (3, n, 3) and traj.p.shape == (3, n, 3)
    assert traj.u.shape == (3, 8, 6, 4, 3) and traj.j.shape == (3, n, 3, 3) and traj.pj.shape == (3, n, 3)
    assert traj.momentum.shape == (3, 3) and list(traj.step) == [0, 2, 4]
    # J moved off the identity: the flow was really stepped, in all three dimensions.
    assert np.abs(integ.j - np.eye(3)).max() > 1e-6


def test_u_layout_matches_the_grid_3d():
    # u[i0, i1, i2] is the velocity at node (i0 h0, i1 h1, i2 h2): one particle, u peaks there.
    grid = vpm.Grid([16, 16, 16])
    one = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.05), [[0.25, 0.75, 0.5]], [[0.0, 0.0, 1.0]])
    u = one.u
    assert u.shape == (16, 16, 16, 3)
    assert np.unravel_index(np.argmax(u[..., 2]), u.shape[:3]) == (4, 12, 8)
    assert np.abs(u[..., :2]).max() <= 1e-12 * np.abs(u[..., 2]).max()
    np.testing.assert_allclose(one.b.sum(axis=(0, 1, 2)), [0.0, 0.0, 1.0], atol=1e-15)


SOLVER = {"kind": "fixed-point", "tol": 1e-12, "max_iter": 100, "anderson_depth": 0, "predictor": "quadratic"}


def _file_scene(tmp_path, q, p, scheme, steps, dt):
    np.save(tmp_path / "q.npy", q)
    np.save(tmp_path / "p.npy", p)
    return {
        "model": {"name": "epdiff-h1", "alpha": 0.2},
        "domain": {"length": LENGTH, "cells": CELLS},
        "discretization": {"basis": "bspline3"},
        "initial": {"q_file": str(tmp_path / "q.npy"), "p_file": str(tmp_path / "p.npy")},
        "solver": dict(SOLVER),
        "time": {"scheme": scheme, "dt": dt, "t_end": dt * steps},
        "output": {"every": steps, "fields": ["q", "p", "u"], "plots": []},
    }


def _toml(table):
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)
    return "".join(f"[{s}]\n" + "".join(f"{k} = {value(v)}\n" for k, v in t.items()) + "\n" for s, t in table.items())


@pytest.mark.parametrize("scheme", ["symplectic-euler-a", "stormer-verlet"])
def test_integrator_steps_equal_vpm_run_3d(scheme, vpm_bin, tmp_path):
    # Every particle of the lattice (zero-momentum ones too), 20 steps: the Integrator and
    # `vpm run` of the same 3D scene from the same NPY files agree bit for bit.
    q, p = slab_state(per_axis=(12, 9, 6), carriers_only=False)
    steps, dt = 20, 2e-3
    scene = _file_scene(tmp_path, q, p, scheme, steps, dt)
    path = tmp_path / "scene3d.toml"
    path.write_text(_toml(scene))
    out = tmp_path / "cli"
    subprocess.run([vpm_bin, "run", str(path), "--out", str(out), "--quiet"], check=True, capture_output=True)
    integ = vpm.Integrator(vpm.Grid(CELLS, LENGTH), vpm.Model("epdiff-h1", alpha=0.2), q, p, scheme=scheme,
                           basis="bspline3", solver=SOLVER["kind"], tol=SOLVER["tol"], max_iter=SOLVER["max_iter"],
                           anderson_depth=0, predictor=SOLVER["predictor"])
    for _ in range(steps):
        integ.step(dt)
    for f in ("q", "p", "u"):
        ref = np.load(out / "final" / f"{f}.npy")
        assert ref.shape == getattr(integ, f).shape, f
        np.testing.assert_array_equal(getattr(integ, f), ref, err_msg=f)
    assert np.abs(integ.q - q).max() > 1e-5  # the particles moved
    # The same scene as a dict through run_scene: the same arrays again.
    res = vpm.run_scene(scene)
    for f in ("q", "p", "u"):
        np.testing.assert_array_equal(getattr(res, f), getattr(integ, f), err_msg=f)


def test_scene_dict_through_run_scene_3d(tmp_path):
    scene = {
        "model": {"name": "epdiff-h1", "alpha": 0.2},
        "domain": {"length": LENGTH, "cells": CELLS},
        "particles": {"layout": "lattice", "per_axis": [16, 12, 8]},
        "initial": {"momentum": [{"profile": "tophat", "lower": [0.3, 0.2, 0.15], "upper": [0.5, 0.55, 0.35],
                                  "amplitude": [1.0, 0.0, 0.0]}]},
        "time": {"scheme": "stormer-verlet", "dt": 1e-3, "t_end": 0.02},
        "output": {"every": 5, "fields": ["q", "p", "u", "j"], "diagnostics": ["energy", "momentum", "pj"],
                   "plots": []},
    }
    res = vpm.run_scene(scene, out=tmp_path / "py")
    n = 16 * 12 * 8
    assert res.q.shape == (n, 3) and res.p.shape == (n, 3) and res.u.shape == (8, 6, 4, 3)
    assert res.j.shape == (n, 3, 3)
    d = res.diagnostics
    for col in ("step", "t", "energy", "momentum_0", "momentum_1", "momentum_2", "pj_drift"):
        assert d[col].shape == (5,), col
    assert d["step"][-1] == 20 and d["pj_drift"].max() < 1e-13
    assert np.abs(d["energy"] - d["energy"][0]).max() < 1e-6 * d["energy"][0]
    # An override by dotted key applies to a 3D dict scene too.
    again = vpm.run_scene(scene, set={"time.t_end": 0.01})
    assert again.diagnostics["step"][-1] == 10
    assert not np.array_equal(again.q, res.q)


@pytest.mark.parametrize("lag", ["rust", "python"])
def test_pj_conserved_to_round_off_3d(lag):
    grid = vpm.Grid(CELLS, LENGTH)
    q, p = slab_state()
    model = vpm.Model("epdiff-h1", alpha=0.2) if lag == "rust" else H1(grid, 0.2)
    integ = vpm.Integrator(grid, model, q, p, track_j=True, scheme="stormer-verlet")
    pj0 = integ.pj()
    traj = integ.run(2e-3, 100, every=25, record=("pj", "j"))
    assert traj.pj.shape == (5, len(q), 3)
    drift = np.abs(traj.pj - pj0).max() / np.abs(pj0).max()
    moved = np.abs(traj.j[-1] - np.eye(3)).max()
    print(f"3D P.J drift ({lag}): {drift:.2e} over 100 steps; max |J - I| {moved:.2e}")
    assert moved > 1e-4 and drift < 1e-13, (drift, moved)


def test_numpy_h1_reproduces_the_rust_model_3d():
    grid = vpm.Grid(CELLS, LENGTH)
    q, p = slab_state()
    rust = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.2), q, p, track_j=True)
    py = vpm.Integrator(grid, H1(grid, 0.2), q, p, track_j=True)
    np.testing.assert_allclose(py.u, rust.u, rtol=0, atol=1e-13 * np.abs(rust.u).max())
    for _ in range(20):
        rust.step(2e-3)
        py.step(2e-3)
    assert np.abs(rust.q - py.q).max() <= 1e-12
    assert np.abs(rust.p - py.p).max() <= 1e-12 * np.abs(rust.p).max()
    assert np.abs(rust.j - py.j).max() <= 1e-12
    assert abs(rust.energy() - py.energy()) <= 1e-12 * rust.energy()


class _FlatH1(H1):
    """Returns 2D-shaped grid arrays on a 3D grid."""

    def solve_h(self, b):
        return super().solve_h(b)[..., :2]


def test_wrong_shapes_are_clear_exceptions_3d():
    grid = vpm.Grid(CELLS, LENGTH)
    q, p = slab_state()
    n = len(q)
    with pytest.raises(vpm.SceneError, match=rf"q: shape \[{n}, 2\]; expected \(n, 3\)"):
        vpm.Integrator(grid, "epdiff-h1", q[:, :2], p)
    with pytest.raises(vpm.SceneError, match=r"q: shape \[7\]; expected \(n, 3\)"):
        vpm.Integrator(grid, "epdiff-h1", np.zeros(7), p)
    with pytest.raises(vpm.SceneError, match=rf"p: shape \[{n}, 4\]; expected \({n}, 3\)"):
        vpm.Integrator(grid, "epdiff-h1", q, np.zeros((n, 4)))
    with pytest.raises(vpm.SceneError, match=rf"p: shape \[{n - 1}, 3\]; expected \({n}, 3\)"):
        vpm.Integrator(grid, "epdiff-h1", q, p[:-1])
    with pytest.raises(vpm.SceneError, match=r"m: shape"):
        vpm.Integrator(grid, "epdiff-h1", q, p, m=np.ones((n, 3)))
    integ = vpm.Integrator(grid, "epdiff-h1", q, p, track_j=True)
    with pytest.raises(vpm.SceneError, match=rf"j: shape \[{n}, 2, 2\]; expected \[{n}, 3, 3\]"):
        integ.j = np.zeros((n, 2, 2))
    with pytest.raises(vpm.SceneError, match=r"expected \(" + str(n) + r", 3\)"):
        integ.q = q[:, :2]
    with pytest.raises(vpm.SceneError, match=r"expected \(" + str(n) + r", 3\)"):
        integ.p = np.zeros((n, 2))
    np.testing.assert_array_equal(integ.p, p)  # unchanged after the refused writes
    flat = vpm.Integrator(grid, _FlatH1(grid, 0.2), q, p)
    with pytest.raises(ValueError, match=r"solve_h returned an array of shape \[8, 6, 4, 2\]; expected \[8, 6, 4, 3\]"):
        flat.step(1e-3)
    with pytest.raises(vpm.SceneError, match="dimension must be 1, 2 or 3"):
        vpm.Grid([4, 4, 4, 4])
    with pytest.raises(vpm.SceneError, match="one entry per axis"):
        vpm.Grid([4, 4, 4], [1.0, 1.0])
    with pytest.raises(vpm.SceneError, match="grid"):
        vpm.Integrator(vpm.Grid([2, 8, 8]), "epdiff-h1", q, p)  # too coarse for cubic B-splines


def _ring(n=8, r=0.2, lift=0.0):
    th = 2 * np.pi * np.arange(n) / n
    return np.stack([0.5 + r * np.cos(th), 0.5 + r * np.sin(th) * np.cos(0.5),
                     0.5 + r * np.sin(th) * np.sin(0.5) + lift * np.cos(th)], axis=1)


def test_exact_shooting_match_3d(tmp_path):
    # A target made by a 3D shot of the template (momenta of 0.004: in 3D the velocity of a
    # point momentum P is about P / h³, so this moves the ring by up to 0.08); vpm.match with
    # sigma = 0 reaches it and recovers the momenta.
    common = {
        "model": {"name": "epdiff-h1", "alpha": 0.15},
        "domain": {"length": [1.0, 1.0, 1.0], "cells": [12, 12, 12]},
        "time": {"dt": 0.1, "t_end": 0.5},
        "solver": {"kind": "newton", "tol": 1e-13},
    }
    template = _ring()
    p_true = 0.004 * np.random.default_rng(3).uniform(-1, 1, template.shape)
    np.save(tmp_path / "template.npy", template)
    np.save(tmp_path / "p_true.npy", p_true)
    shot = dict(common, initial={"q_file": str(tmp_path / "template.npy"), "p_file": str(tmp_path / "p_true.npy")},
                output={"every": 5, "fields": ["q"], "plots": []})
    target = vpm.run_scene(shot).q
    assert target.shape == (8, 3) and np.abs(target - template)[:, 2].max() > 1e-3
    np.save(tmp_path / "target.npy", target)
    scene = dict(common, matching={"template_file": str(tmp_path / "template.npy"),
                                   "target_file": str(tmp_path / "target.npy"),
                                   "kind": "landmarks", "sigma": 0.0, "gtol": 1e-12, "max_iter": 30})
    r = vpm.match(scene)
    assert r.converged is True and r.gradient is None
    assert r.p0.shape == (8, 3) and r.q.shape == (8, 3) and r.grid_lines.shape == (30, 120, 3)
    miss = np.abs(r.q - target).max()
    err = np.linalg.norm(r.p0 - p_true) / np.linalg.norm(p_true)
    print(f"3D exact shooting from Python: {r.iterations} iterations, max |Q(T) - Y| {miss:.2e}, P0 error {err:.2e}")
    assert miss <= 1e-12 and err <= 1e-8
    with pytest.raises(vpm.SceneError, match=r"matching.template_file = .*template2d.npy: shape \[8, 2\]; expected \(n_p, 3\)"):
        np.save(tmp_path / "template2d.npy", template[:, :2])
        vpm.match(scene, set={"matching.template_file": str(tmp_path / "template2d.npy")})
