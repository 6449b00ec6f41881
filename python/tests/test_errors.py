"""Errors raise the documented exception types, with the key or the failure's numbers."""

import numpy as np
import pytest

import vpm
from vpm.lagrangians import H1
from conftest import SCENES, tophat_state


def test_invalid_scene_names_the_key(tmp_path):
    bad = tmp_path / "output" / "model.toml"
    bad.parent.mkdir()
    bad.write_text((SCENES / "demo.toml").read_text().replace("dt = 0.1", "dt = -0.1"))
    with pytest.raises(vpm.SceneError) as e:
        vpm.run_scene(bad)
    assert e.value.key == "time.dt", str(e.value)
    with pytest.raises(vpm.SceneError) as e:
        vpm.run_scene(SCENES / "demo.toml", set={"time.dtt": 0.1})
    assert "time.dtt" in str(e.value) and isinstance(e.value, ValueError)
    with pytest.raises(vpm.SceneError) as e:
        vpm.run_scene(SCENES / "demo.toml", set={"time.dt": -1.0})
    assert e.value.key == "time.dt"


def test_invalid_dict_scene_and_missing_file(tmp_path):
    with pytest.raises(vpm.SceneError) as e:
        vpm.run_scene({"domain": {"length": [1.0]}})
    assert "cells" in str(e.value) or "time" in str(e.value)
    with pytest.raises(vpm.SceneError):
        vpm.run_scene(tmp_path / "nope.toml")
    with pytest.raises(TypeError):
        vpm.run_scene(42)


def test_model_keys_are_validated():
    with pytest.raises(vpm.SceneError) as e:
        vpm.Model("epdiff-h1", alfa=0.2)
    assert "alpha" in str(e.value)
    with pytest.raises(vpm.SceneError) as e:
        vpm.Model("epdiff-h1", alpha=-1.0)
    assert e.value.key == "model.alpha"
    with pytest.raises(vpm.SceneError) as e:
        vpm.Model("shallow-waters")
    assert "shallow-water" in str(e.value)
    assert vpm.Model("epdiff-h1").keys == {"alpha": 1.0, "peakons_max": 4}


def test_bad_names_and_parameters():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    for kw in ({"scheme": "leapfrog"}, {"solver": "newtn"}, {"basis": "bspline5"},
               {"predictor": "cubic"}, {"tol": -1.0}, {"max_iter": 0}):
        with pytest.raises(vpm.SceneError):
            vpm.Integrator(grid, "epdiff-h1", q, p, **kw)
    with pytest.raises(vpm.SceneError):
        vpm.Integrator(grid, "shallow-water", q, p)  # needs masses (and model.g)
    with pytest.raises(vpm.SceneError):
        vpm.Grid([0, 4])
    with pytest.raises(vpm.SceneError):
        vpm.Grid([4, 4], [1.0, -1.0])
    with pytest.raises(TypeError):
        vpm.Integrator(grid, object(), q, p)
    integ = vpm.Integrator(grid, "epdiff-h1", q, p)
    with pytest.raises(vpm.SceneError):
        integ.step(0.0)
    with pytest.raises(vpm.SceneError):
        integ.step(float("nan"))


def test_solver_failure_carries_where_and_why():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32, amp=(50.0, 0.0))
    integ = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=0.05), q, p)
    q0 = integ.q
    integ.step(1e-4)
    integ.set_solver(max_iter=2, predictor="none")
    with pytest.raises(vpm.SolverError) as e:
        integ.step(0.5)
    err = e.value
    assert isinstance(err, vpm.RunError)
    assert err.step == 1 and err.t == pytest.approx(1e-4) and err.dt == 0.5
    assert err.stage == 0 and err.solver == "fixed-point" and err.iterations >= 2
    assert err.residual > 0
    assert integ.step_count == 1 and not np.array_equal(integ.q, q0)  # left at step 1


def test_scene_solver_failure_is_a_solver_error(tmp_path):
    with pytest.raises(vpm.SolverError) as e:
        vpm.run_scene(SCENES / "demo.toml", out=tmp_path / "run",
                      set={"time.dt": 5.0, "time.t_end": 20.0, "solver.max_iter": 2, "solver.predictor": "none",
                           "output.plots": [], "output.plot_times": [0.0]})
    assert e.value.step == 0 and e.value.stage == 0 and e.value.iterations >= 2
    assert (tmp_path / "run" / "checkpoints").is_dir()


class Boom:
    def __init__(self, grid, after):
        self.h, self.calls, self.after = H1(grid, 0.2), 0, after

    def apply_h(self, u):
        return self.h.apply_h(u)

    def solve_h(self, b):
        self.calls += 1
        if self.calls > self.after:
            raise ZeroDivisionError("boom from Python")
        return self.h.solve_h(b)


class WrongShape(Boom):
    def solve_h(self, b):
        return np.zeros(3)


def test_python_lagrangian_errors_propagate():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    integ = vpm.Integrator(grid, Boom(grid, after=5), q, p)
    with pytest.raises(ZeroDivisionError, match="boom"):
        for _ in range(10):
            integ.step(1e-3)
    integ = vpm.Integrator(grid, WrongShape(grid, 0), q, p)
    with pytest.raises(ValueError, match=r"solve_h returned an array of shape \[3\]; expected \[16, 16, 2\]"):
        integ.step(1e-3)
    with pytest.raises(ValueError, match="solve_h"):
        integ.u
