"""A scene run from Python equals `vpm run` of the same scene bit for bit.

Both go through the driver (`vpm_driver::run_resolved`): the CLI binary built by cargo,
and `vpm.run_scene` in this process. Compared: every NPY file of final/ byte for byte,
diagnostics.csv and the other CSV logs byte for byte, and the arrays run_scene returns.
"""

import subprocess

import numpy as np
import pytest

import vpm
from conftest import SCENES

CASES = {
    "demo-1d": ("demo.toml", {"time.t_end": 2.0, "output.plots": [], "output.plot_times": [0.0, 1.0]}),
    "fig10-pj-2d": (
        "fig10-pj.toml",
        {"domain.cells": [32, 32], "particles.per_axis": [64, 64], "time.t_end": 0.05,
         "output.every": 10, "output.plots": []},
    ),
    "swe-dam-break": ("swe-dam-break.toml", {"time.t_end": 0.05, "output.plots": []}),
    "fig05-p3m": (
        "fig05-peakon-speed.toml",
        {"discretization.correction": "p3m", "time.t_end": 2.0, "output.plots": []},
    ),
}


def _set_args(sets):
    args = []
    for k, v in sets.items():
        if isinstance(v, list):
            v = "[" + ", ".join(str(x) for x in v) + "]"
        args += ["--set", f"{k}={v}"]
    return args


@pytest.mark.parametrize("case", sorted(CASES))
def test_python_run_equals_cli(case, vpm_bin, tmp_path):
    scene, sets = CASES[case]
    cli_out, py_out = tmp_path / "cli", tmp_path / "py"
    subprocess.run([vpm_bin, "run", str(SCENES / scene), "--out", str(cli_out), "--quiet"] + _set_args(sets),
                   check=True, capture_output=True)
    res = vpm.run_scene(SCENES / scene, out=py_out, set=sets)
    finals = sorted(p.name for p in (cli_out / "final").iterdir())
    assert finals == sorted(p.name for p in (py_out / "final").iterdir())
    assert {"q.npy", "p.npy", "u.npy"} <= set(finals)
    for name in finals:
        assert (cli_out / "final" / name).read_bytes() == (py_out / "final" / name).read_bytes(), name
    for log in sorted(p.name for p in cli_out.glob("*.csv")):
        assert (cli_out / log).read_bytes() == (py_out / log).read_bytes(), log
    assert (cli_out / "scene.toml").read_bytes() == (py_out / "scene.toml").read_bytes()
    for f in ("q", "p", "u"):
        np.testing.assert_array_equal(getattr(res, f), np.load(cli_out / "final" / f"{f}.npy"))


def test_result_shapes_and_diagnostics():
    res = vpm.run_scene(SCENES / "fig10-pj.toml", set=CASES["fig10-pj-2d"][1])
    n = res.q.shape[0]
    assert res.q.shape == (n, 2) and res.p.shape == (n, 2) and res.u.shape == (32, 32, 2)
    assert res.q.dtype == np.float64 and res.u.dtype == np.float64
    for col in ("step", "t", "energy", "momentum_0", "momentum_1", "iterations", "residual", "pj_drift"):
        assert res.diagnostics[col].ndim == 1 and len(res.diagnostics[col]) == 6, col
    assert res.diagnostics["step"][-1] == 50
    assert res.diagnostics["pj_drift"].max() < 1e-12
    assert res.out is None


def test_dict_scene_equals_file_scene(tmp_path):
    tomllib = pytest.importorskip("tomllib")

    path = SCENES / "demo.toml"
    with open(path, "rb") as f:
        table = tomllib.load(f)
    sets = {"time.t_end": 1.0, "output.plots": [], "output.plot_times": [0.0]}
    a = vpm.run_scene(path, set=sets)
    b = vpm.run_scene(table, set=sets)
    for f in ("q", "p", "u"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_near_field_sums_agree():
    """`discretization.summation`: the O(n) line sums and the pair table give the same run
    to round-off (the near field's velocities differ by ≲ 1e-13 relative per step)."""
    sets = {"discretization.correction": "p3m", "time.t_end": 5.0, "output.plots": []}
    auto = vpm.run_scene(SCENES / "fig05-peakon-speed.toml", set=sets)
    pairs = vpm.run_scene(SCENES / "fig05-peakon-speed.toml", set={**sets, "discretization.summation": "pairs"})
    plain = vpm.run_scene(SCENES / "fig05-peakon-speed.toml", set={"time.t_end": 5.0, "output.plots": []})
    assert np.abs(auto.q - pairs.q).max() < 1e-10
    assert np.abs(auto.p - pairs.p).max() < 1e-10 * np.abs(auto.p).max()
    # ... and the correction does something.
    assert np.abs(auto.q - plain.q).max() > 1e-4
