"""vpm.match: a scene's [matching] run as `vpm match` runs it, with typed errors."""

import json
import os
import signal
import subprocess
import threading

import numpy as np
import pytest

import vpm
from conftest import SCENES, CountingBar, vpm_binary


def circle(n, r=0.2, wobble=0.0):
    th = 2 * np.pi * np.arange(n) / n
    rr = r * (1 + wobble * np.cos(2 * th))
    return np.stack([0.5 + rr * np.cos(th), 0.5 + rr * np.sin(th)], axis=1)


def landmark_scene(tmp_path, **matching):
    np.save(tmp_path / "template.npy", circle(6))
    np.save(tmp_path / "target.npy", circle(6, wobble=0.3))
    m = {"template_file": str(tmp_path / "template.npy"), "target_file": str(tmp_path / "target.npy"),
         "kind": "landmarks", "sigma": 0.05, "gtol": 1e-6, "max_iter": 300}
    m.update(matching)
    return {
        "model": {"name": "epdiff-h1", "alpha": 0.15},
        "domain": {"length": [1.0, 1.0], "cells": [16, 16]},
        "time": {"dt": 0.1, "t_end": 0.5},
        "solver": {"kind": "newton", "tol": 1e-13},
        "matching": m,
    }


def test_landmarks_converge_and_match_the_program(tmp_path):
    scene = landmark_scene(tmp_path)
    r = vpm.match(scene)
    assert r.out is None and r.converged is True
    assert r.p0.shape == (6, 2) and r.q.shape == (6, 2) and r.gradient.shape == (6, 2)
    assert r.grid_lines.shape == (30, 120, 2)
    assert r.grad_norm <= 1e-6 and np.linalg.norm(r.gradient) <= 1e-6
    assert isinstance(r.reason, str) and r.iterations + 1 == len(r.rows["iteration"])
    assert set(r.rows) == {"iteration", "objective", "energy", "data", "grad_norm", "wall_s"}
    assert r.rows["grad_norm"][-1] <= 1e-6 and r.rows["objective"][-1] < r.rows["objective"][0]
    assert np.max(np.abs(r.q - np.load(tmp_path / "target.npy"))) < 0.02
    assert "MatchResult(" in repr(r)
    binary = vpm_binary()
    if binary is None:
        pytest.skip("no vpm binary")
    path = tmp_path / "match.toml"
    lines = ['[model]\nname = "epdiff-h1"\nalpha = 0.15', "[domain]\nlength = [1.0, 1.0]\ncells = [16, 16]",
             "[time]\ndt = 0.1\nt_end = 0.5", '[solver]\nkind = "newton"\ntol = 1e-13',
             '[matching]\ntemplate_file = "template.npy"\ntarget_file = "target.npy"\nkind = "landmarks"\n'
             "sigma = 0.05\ngtol = 1e-6\nmax_iter = 300"]
    path.write_text("\n".join(lines) + "\n")
    subprocess.run([binary, "match", str(path), "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    assert np.array_equal(np.load(tmp_path / "cli" / "final" / "p0.npy"), r.p0)
    info = json.loads((tmp_path / "cli" / "run.json").read_text())
    assert info["iterations"] == r.iterations


def test_scene_file_with_overrides_and_a_kept_folder(tmp_path):
    out = tmp_path / "curves"
    r = vpm.match(SCENES / "match_circle.toml", out=out,
                  set={"matching.max_iter": 2, "domain.cells": [24, 24]})
    assert r.out == str(out) and (out / "plots" / "matching.png").exists()
    assert r.p0.shape == (40, 2) and r.iterations == 2 and r.converged is False
    exact = vpm.match(landmark_scene(tmp_path, sigma=0.0, gtol=1e-10))
    assert exact.converged and exact.gradient is None and "residual" in exact.rows
    assert exact.rows["residual"][-1] <= 1e-10


def test_bad_input_raises_scene_error_naming_the_key(tmp_path):
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(landmark_scene(tmp_path, sigma=-1.0))
    assert e.value.key == "matching.sigma", str(e.value)
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(landmark_scene(tmp_path, template_file=str(tmp_path / "missing.npy")))
    assert e.value.key == "matching.template_file", str(e.value)
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(landmark_scene(tmp_path), set={"matching.sigmaa": 1.0})
    assert "matching.sigma" in str(e.value)
    # A model with density matches landmarks that carry masses: without matching.mass_file
    # it is refused naming that key.
    scene = landmark_scene(tmp_path)
    scene["model"] = {"name": "shallow-water", "g": 1.0}
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(scene)
    assert e.value.key == "matching.mass_file", str(e.value)
    del scene["matching"]
    scene["model"] = {"name": "epdiff-h1"}
    scene["initial"] = {"peakons": [{"position": [0.5, 0.5], "momentum": [0.1, 0.0]}]}
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(scene)
    assert "[matching]" in str(e.value)


def test_a_failed_shot_raises_run_error(tmp_path):
    np.save(tmp_path / "big.npy", 5.0 * np.cos(np.arange(12.0)).reshape(6, 2))
    scene = landmark_scene(tmp_path, initial_p_file=str(tmp_path / "big.npy"))
    scene["solver"] = {"kind": "fixed-point", "max_iter": 2}
    with pytest.raises(vpm.RunError) as e:
        vpm.match(scene)
    assert "matching failed" in str(e.value)


def test_progress_counts_iterations_and_ctrl_c_stops_the_optimiser(tmp_path):
    bar = CountingBar()
    r = vpm.match(landmark_scene(tmp_path), progress=bar)
    assert bar.n == r.iterations > 0 and bar.closed
    # The circle-to-lobes curve match takes hundreds of iterations (seconds): stop it.
    out = tmp_path / "curves"
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            vpm.match(SCENES / "match_circle.toml", out=out, set={"matching.max_iter": 100000})
    finally:
        timer.cancel()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    rows = (out / "matching.csv").read_text().splitlines()
    assert rows[0].startswith("iteration,") and len(rows) >= 2
