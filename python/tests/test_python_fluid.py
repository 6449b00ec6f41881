"""A Lagrangian L(u, rho) with an advected density written in Python: it passes the
discrete-action check, reproduces the Rust model ``shallow-water``, and its errors come out
as themselves."""

import numpy as np
import pytest

import vpm
from vpm.lagrangians import ShallowWater

G = 1.0


def lattice(grid, per_cell=2, amp=0.1):
    """Particles on a lattice (offset 1/2, ``per_cell`` per cell and axis) with masses from
    a depth profile (m = depth(Q) x particle volume) and momenta P = m x velocity."""
    axes = [(np.arange(n * per_cell) + 0.5) * L / (n * per_cell) for n, L in zip(grid.cells, grid.length)]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, grid.dim)
    vol = np.prod([L / (n * per_cell) for n, L in zip(grid.cells, grid.length)])
    r2 = np.sum((q - 0.5 * np.array(grid.length)) ** 2, axis=1)
    m = (1.0 + amp * np.exp(-r2 / 0.02)) * vol
    vel = np.zeros_like(q)
    vel[:, 0] = 0.1 * np.sin(2 * np.pi * q[:, -1] / grid.length[-1])
    if grid.dim == 2:
        vel[:, 1] = 0.05 * np.cos(2 * np.pi * q[:, 0] / grid.length[0])
    return q, m[:, None] * vel, m


def pair(grid, **kw):
    q, p, m = lattice(grid)
    rust = vpm.Integrator(grid, vpm.Model("shallow-water", g=G), q, p, m=m, **kw)
    py = vpm.Integrator(grid, ShallowWater(grid, G), q, p, m=m, **kw)
    return rust, py


def rel_diff(a, b):
    return np.abs(a - b).max() / max(np.abs(a).max(), 1e-300)


def test_python_shallow_water_passes_the_action_check():
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    rust, py = pair(grid, scheme="stormer-verlet")
    q0 = py.q
    rep = vpm.check_discrete_action(py, 1e-3, 3)
    ref = vpm.check_discrete_action(rust, 1e-3, 3)
    assert rep.passes(1e-7) and ref.passes(1e-7), (rep, ref)
    assert rep.stages == ref.stages == 6 and rep.worst == max(rep.positions, rep.multipliers, rep.velocities)
    assert np.array_equal(py.q, q0) and py.step_count == 0  # the state is not changed


class WrongForce(ShallowWater):
    """dL/drho with gravity 10 % too strong: the steps run, the action is not stationary."""

    def density_derivative(self, u, rho):
        return 0.5 * self.vol * np.sum(u * u, axis=-1) - 1.1 * self.g * self.vol * rho


def test_the_action_check_catches_a_wrong_derivative():
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    q, p, m = lattice(grid)
    bad = vpm.Integrator(grid, WrongForce(grid, G), q, p, m=m, scheme="stormer-verlet")
    rep = vpm.check_discrete_action(bad, 1e-3, 3)
    assert not rep.passes(1e-7) and rep.worst > 1e-4, rep


@pytest.mark.parametrize(
    "cells, length, kw",
    [
        ([16, 12], [1.0, 0.75], {"scheme": "stormer-verlet"}),
        ([16, 12], [1.0, 0.75], {"scheme": "symplectic-euler-a"}),
        ([32], [1.0], {"scheme": "implicit-midpoint", "solver": "newton"}),
    ],
)
def test_python_shallow_water_reproduces_rust(cells, length, kw):
    grid = vpm.Grid(cells, length)
    rust, py = pair(grid, **kw)
    np.testing.assert_array_equal(py.rho, rust.rho)
    for _ in range(100):
        rust.step(1e-3)
        py.step(1e-3)
    assert rel_diff(rust.q, py.q) <= 1e-12
    assert rel_diff(rust.p, py.p) <= 1e-12
    assert rel_diff(rust.u, py.u) <= 1e-12
    assert abs(rust.energy() - py.energy()) <= 1e-12 * abs(rust.energy())
    assert np.abs(rust.p).max() > 1e-5  # it moved


class Recording(ShallowWater):
    """Keeps the rho and drho it is given."""

    def __init__(self, grid, g):
        super().__init__(grid, g)
        self.rho, self.drho = [], []

    def value(self, u, rho):
        self.rho.append(rho.copy())
        return super().value(u, rho)

    def velocity_derivative(self, u, rho, db, drho):
        self.drho.append(drho)
        return super().velocity_derivative(u, rho, db, drho)


def test_density_layout_and_every_scheme_and_solver():
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    q, p, m = lattice(grid)
    lag = Recording(grid, G)
    integ = vpm.Integrator(grid, lag, q, p, m=m)
    integ.step(1e-3)
    integ.energy()  # value(u, rho) at the state
    rho = lag.rho[-1]
    assert rho.shape == (16, 12) and rho.flags.c_contiguous
    np.testing.assert_array_equal(integ.rho, rho)
    for scheme in vpm.names()["schemes"]:
        for solver in vpm.names()["solvers"]:
            integ = vpm.Integrator(grid, lag, q, p, m=m, scheme=scheme, solver=solver)
            integ.run(1e-3, 2, record=())
            assert integ.step_count == 2 and np.isfinite(integ.q).all()
    u, db = np.ones((16, 12, 2)), np.full((16, 12, 2), 0.5)
    np.testing.assert_array_equal(lag.velocity_derivative(u, rho, db, None),
                                  lag.velocity_derivative(u, rho, db, np.zeros_like(rho)))
    # drho is None only when the density does not change (not along these steps' Newton
    # directions, where the positions move).
    assert lag.drho and all(d is None or d.shape == (16, 12) for d in lag.drho)


class Boom(ShallowWater):
    def __init__(self, grid, g, after):
        super().__init__(grid, g)
        self.calls, self.after = 0, after

    def density_derivative(self, u, rho):
        self.calls += 1
        if self.calls > self.after:
            raise ZeroDivisionError("boom from density_derivative")
        return super().density_derivative(u, rho)


def test_an_exception_in_a_callback_comes_out_as_itself():
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    q, p, m = lattice(grid)
    integ = vpm.Integrator(grid, Boom(grid, G, after=10), q, p, m=m, scheme="stormer-verlet")
    with pytest.raises(ZeroDivisionError, match="boom"):
        for _ in range(20):
            before = (integ.q, integ.p, integ.t, integ.step_count)
            integ.step(1e-3)
    assert 0 < before[3] < 20
    np.testing.assert_array_equal(integ.q, before[0])
    np.testing.assert_array_equal(integ.p, before[1])
    assert (integ.t, integ.step_count) == before[2:]
    with pytest.raises(ZeroDivisionError, match="boom"):
        vpm.check_discrete_action(integ, 1e-3, 2)
    assert integ.step_count == before[3]


class Shapes(ShallowWater):
    def __init__(self, grid, g, bad):
        super().__init__(grid, g)
        self.bad = bad

    def density_derivative(self, u, rho):
        out = super().density_derivative(u, rho)
        return out[..., None] if self.bad == "density_derivative" else out

    def velocity(self, b, rho, u_guess):
        u = super().velocity(b, rho, u_guess)
        return u[..., 0] if self.bad == "velocity" else u

    def value(self, u, rho):
        return np.zeros(3) if self.bad == "value" else super().value(u, rho)


@pytest.mark.parametrize(
    "bad, match",
    [
        ("density_derivative", r"density_derivative returned an array of shape \[16, 12, 1\]; expected \[16, 12\] \(\*cells,\)"),
        ("velocity", r"velocity returned an array of shape \[16, 12\]; expected \[16, 12, 2\] \(\*cells, d\)"),
        ("value", r"value must return a float"),
    ],
)
def test_wrong_shapes_are_a_clear_error(bad, match):
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    q, p, m = lattice(grid)
    integ = vpm.Integrator(grid, Shapes(grid, G, bad), q, p, m=m, scheme="stormer-verlet")
    q0 = integ.q
    with pytest.raises(ValueError, match=match):
        integ.step(1e-3) if bad != "value" else integ.energy()
    np.testing.assert_array_equal(integ.q, q0)


def test_masses_are_required_and_methods_checked():
    grid = vpm.Grid([16, 12], [1.0, 0.75])
    q, p, m = lattice(grid)
    with pytest.raises(vpm.SceneError, match="m: this Lagrangian needs particle masses"):
        vpm.Integrator(grid, ShallowWater(grid, G), q, p)

    class Partial:
        def density_derivative(self, u, rho):
            return rho

    with pytest.raises(TypeError, match="missing: value, momentum, velocity, velocity_derivative, density_derivative_derivative"):
        vpm.Integrator(grid, Partial(), q, p, m=m)
    integ = vpm.Integrator(grid, ShallowWater(grid, G), q, p, m=m)
    integ.m = None
    with pytest.raises(vpm.StateError, match="need masses"):
        integ.step(1e-3)
    with pytest.raises(vpm.SceneError, match="steps = 0"):
        vpm.check_discrete_action(integ, 1e-3, 0)
