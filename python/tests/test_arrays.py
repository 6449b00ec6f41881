"""Shapes and dtypes as documented; other inputs converted or rejected, never a crash."""

import numpy as np
import pytest

import vpm
from conftest import tophat_state


@pytest.fixture
def integ():
    grid = vpm.Grid([16, 8], [1.0, 0.5])
    q, p = tophat_state(32)
    q[:, 1] *= 0.5
    return vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.2), q, p, track_j=True)


def test_shapes_and_dtypes(integ):
    n = len(integ)
    for name, shape in (("q", (n, 2)), ("p", (n, 2)), ("j", (n, 2, 2)), ("u", (16, 8, 2)), ("b", (16, 8, 2))):
        a = getattr(integ, name)
        assert a.shape == shape and a.dtype == np.float64 and a.flags.c_contiguous, name
    assert integ.images.dtype == np.int64 and integ.images.shape == (n, 2)
    assert integ.m is None and integ.rho is None
    assert integ.pj().shape == (n, 2) and integ.momentum().shape == (2,)
    assert integ.grid.coordinates().shape == (16, 8, 2)
    np.testing.assert_allclose(integ.grid.coordinates()[3, 5], [3 / 16, 5 * 0.5 / 8])
    traj = integ.run(1e-3, 4, every=2, record=("q", "p", "u", "j"))
    assert len(traj) == 3 and traj.q.shape == (3, n, 2) and traj.u.shape == (3, 16, 8, 2)
    assert traj.j.shape == (3, n, 2, 2) and list(traj.step) == [0, 2, 4]
    assert traj.momentum.shape == (3, 2) and traj.t[-1] == pytest.approx(4e-3)


def test_u_layout_matches_the_grid(integ):
    # u[i0, i1] is the velocity at node (i0 * h0, i1 * h1): one particle, u peaks near it.
    grid = vpm.Grid([16, 16])
    one = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.05), [[0.25, 0.75]], [[1.0, 0.0]])
    u = one.u
    i0, i1 = np.unravel_index(np.argmax(u[..., 0]), u.shape[:2])
    assert (i0, i1) == (4, 12)


def test_writable_state(integ):
    q = integ.q
    q[:, 0] += 0.01
    integ.q = q
    np.testing.assert_array_equal(integ.q, q)
    integ.p = np.zeros_like(q)
    assert np.all(integ.u == 0.0)
    integ.j = None
    assert integ.j is None and integ.pj() is None
    integ.t = 2.5
    assert integ.t == 2.5
    integ.scheme = "stormer-verlet"
    assert integ.scheme == "stormer-verlet"
    integ.set_solver(kind="newton", tol=1e-10)
    assert integ.solver["kind"] == "newton" and integ.solver["tol"] == 1e-10


def test_positions_wrapped_into_the_box():
    grid = vpm.Grid([16])
    integ = vpm.Integrator(grid, "epdiff-h1", [[1.25], [-0.5]], [[0.1], [0.0]])
    np.testing.assert_allclose(integ.q[:, 0], [0.25, 0.5])
    assert list(integ.images[:, 0]) == [1, -1]


def test_conversions():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    ref = vpm.Integrator(grid, "epdiff-h1", q, p)
    big = np.zeros((len(q), 4))
    big[:, ::2] = q  # a non-contiguous view
    variants = [
        (big[:, ::2], p),
        (np.asfortranarray(q), p),
        (q.tolist(), p.tolist()),
        (q.astype(np.float32).astype(np.float64), p),
    ]
    for qq, pp in variants:
        a = vpm.Integrator(grid, "epdiff-h1", qq, pp)
        np.testing.assert_array_equal(a.q, ref.q)
    a = vpm.Integrator(grid, "epdiff-h1", q.astype(np.float32), p.astype(np.float32))
    assert a.q.dtype == np.float64
    a = vpm.Integrator(grid, "epdiff-h1", np.zeros((4, 2), dtype=np.int32), np.ones((4, 2), dtype=np.int64))
    assert a.p.dtype == np.float64 and np.all(a.p == 1.0)
    r = vpm.Integrator(grid, "epdiff-h1", q, p)
    r.p = p[::-1][::-1]  # negative strides
    np.testing.assert_array_equal(r.p, p)


@pytest.mark.parametrize("bad,match", [
    (np.zeros((5, 3)), r"q: shape \[5, 3\]; expected \(n, 2\)"),
    (np.zeros(10), r"q: shape \[10\]; expected \(n, 2\)"),
    (np.array([["a", "b"]]), "q: expected an array of real numbers"),
    ("not an array", "q: expected an array of real numbers"),
    (None, r"q: (shape \[\]|expected an array)"),
])
def test_rejected_positions(bad, match):
    with pytest.raises(vpm.SceneError, match=match):
        vpm.Integrator(vpm.Grid([16, 16]), "epdiff-h1", bad, np.zeros((1, 2)))


def test_rejected_inputs():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    with pytest.raises(vpm.SceneError, match=r"p: shape"):
        vpm.Integrator(grid, "epdiff-h1", q, p[:-1])
    q_nan = q.copy()
    q_nan[3, 0] = np.nan
    with pytest.raises(vpm.StateError):
        vpm.Integrator(grid, "epdiff-h1", q_nan, p)  # noqa
    integ = vpm.Integrator(grid, "epdiff-h1", q, p)
    with pytest.raises(vpm.SceneError, match="shape"):
        integ.q = q[:-1]
    with pytest.raises(vpm.StateError):
        integ.p = np.full_like(p, np.inf)
    np.testing.assert_array_equal(integ.p, p)  # unchanged after a refused write
    with pytest.raises(vpm.SceneError, match="j: shape"):
        integ.j = np.zeros((len(q), 3, 3))
    with pytest.raises(vpm.StateError):
        integ.m = -np.ones(len(q))
    with pytest.raises(vpm.SceneError, match="complex|real"):
        vpm.Integrator(grid, "epdiff-h1", q + 1j, p)


def test_masses_and_density():
    grid = vpm.Grid([32])
    x = (np.arange(64) + 0.5) / 64
    integ = vpm.Integrator(grid, vpm.Model("shallow-water", g=1.0), x[:, None], np.zeros((64, 1)),
                           m=np.full(64, 1 / 64), scheme="stormer-verlet")
    assert integ.m.shape == (64,) and integ.rho.shape == (32,)
    np.testing.assert_allclose(integ.rho, 1.0, rtol=1e-12)
    integ.step(1e-3)
