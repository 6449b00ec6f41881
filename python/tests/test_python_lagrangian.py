"""Lagrangians written in Python get every scheme and solver, and reproduce the Rust model."""

import numpy as np
import pytest

import vpm
from vpm.lagrangians import H1
from conftest import tophat_state


class GeneralH1:
    """The same H^1 Lagrangian through the general interface (value, momentum, velocity,
    velocity_derivative), as a non-quadratic Lagrangian would be written."""

    def __init__(self, grid, alpha):
        self.h = H1(grid, alpha)

    def value(self, u):
        return 0.5 * float(np.sum(u * self.h.apply_h(u)))

    def momentum(self, u):
        return self.h.apply_h(u)

    def velocity(self, b, u_guess):
        return self.h.solve_h(b)

    def velocity_derivative(self, u, db):
        return self.h.solve_h(db)


def _pair(grid, lag, q, p, **kw):
    rust = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.2), q, p, **kw)
    py = vpm.Integrator(grid, lag, q, p, **kw)
    return rust, py


@pytest.mark.parametrize("scheme", ["symplectic-euler-a", "stormer-verlet"])
def test_python_h1_reproduces_rust_2d(scheme):
    grid = vpm.Grid([32, 32], [1.0, 1.0])
    q, p = tophat_state(64)
    rust, py = _pair(grid, H1(grid, 0.2), q, p, scheme=scheme, track_j=True)
    for _ in range(100):
        rust.step(1e-3)
        py.step(1e-3)
    scale = np.abs(rust.p).max()
    assert np.abs(rust.q - py.q).max() <= 1e-12
    assert np.abs(rust.p - py.p).max() <= 1e-12 * max(scale, 1.0)
    assert np.abs(rust.u - py.u).max() <= 1e-12
    assert np.abs(rust.j - py.j).max() <= 1e-12


def test_python_h1_reproduces_rust_1d_newton():
    grid = vpm.Grid([64], [10.0])
    x = (np.arange(128) + 0.5) * 10.0 / 128
    q = x[:, None]
    p = (1.0 / np.cosh(x - 3.0) ** 2 * 10.0 / 128)[:, None]
    rust = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=1.0), q, p, solver="newton", scheme="implicit-midpoint")
    py = vpm.Integrator(grid, H1(grid, 1.0), q, p, solver="newton", scheme="implicit-midpoint")
    for _ in range(100):
        rust.step(0.05)
        py.step(0.05)
    assert np.abs(rust.q - py.q).max() <= 1e-12
    assert np.abs(rust.p - py.p).max() <= 1e-12


def test_general_lagrangian_matches_quadratic():
    grid = vpm.Grid([16, 16], [1.0, 1.0])
    q, p = tophat_state(32)
    a = vpm.Integrator(grid, H1(grid, 0.2), q, p, scheme="implicit-midpoint")
    b = vpm.Integrator(grid, GeneralH1(grid, 0.2), q, p, scheme="implicit-midpoint")
    for _ in range(20):
        a.step(2e-3)
        b.step(2e-3)
    assert np.abs(a.q - b.q).max() <= 1e-13
    assert abs(a.energy() - b.energy()) <= 1e-13 * abs(a.energy())


def test_every_scheme_and_solver_runs_a_python_lagrangian():
    grid = vpm.Grid([16, 16], [1.0, 1.0])
    q, p = tophat_state(32)
    for scheme in vpm.names()["schemes"]:
        for solver in vpm.names()["solvers"]:
            integ = vpm.Integrator(grid, H1(grid, 0.2), q, p, scheme=scheme, solver=solver)
            integ.run(1e-3, 3, record=())
            assert integ.step_count == 3 and np.isfinite(integ.q).all()
