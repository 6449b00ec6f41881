"""vpm.match with kind = "surfaces": a 3D triangle mesh matched through its currents, equal to
`vpm match` bit for bit, and bad meshes refused naming the file's key and the face."""
import subprocess
import sys

import numpy as np
import pytest

import vpm
from conftest import ROOT, vpm_binary

sys.path.insert(0, str(ROOT / "benches" / "peers"))
from dense_surfaces import icosphere, lobed, sphere  # noqa: E402  (the peer's meshes)


def surface_scene(tmp_path, template_faces=None, **matching):
    q, faces = icosphere(1, sphere)
    y, _ = icosphere(1, lobed)
    np.save(tmp_path / "template.npy", q)
    np.save(tmp_path / "target.npy", y)
    np.save(tmp_path / "faces.npy", faces.astype(np.int64))
    np.save(tmp_path / "template_faces.npy", (faces if template_faces is None else template_faces).astype(np.int64))
    m = {"template_file": str(tmp_path / "template.npy"), "target_file": str(tmp_path / "target.npy"),
         "template_faces_file": str(tmp_path / "template_faces.npy"),
         "target_faces_file": str(tmp_path / "faces.npy"),
         "kind": "surfaces", "sigma": 0.5, "gtol": 0.5, "max_iter": 100}
    m.update(matching)
    return {
        "model": {"name": "epdiff-h1", "alpha": 0.15},
        "domain": {"length": [1.0, 1.0, 1.0], "cells": [12, 12, 12]},
        "time": {"scheme": "stormer-verlet", "dt": 0.25, "t_end": 1.0},
        "solver": {"kind": "newton", "tol": 1e-12},
        "matching": m,
    }


def test_a_sphere_is_matched_to_a_lobed_sphere_as_the_program_matches_it(tmp_path):
    scene = surface_scene(tmp_path)
    r = vpm.match(scene)
    assert r.p0.shape == (42, 3) and r.q.shape == (42, 3) and r.gradient.shape == (42, 3)
    # It reaches gtol 0.5 (|∇J| 58 at P0 = 0; measured: 25 iterations, |∇J| 0.45, the data term
    # 0.047 -> 2.6e-4). A tighter gtol is not reached here: at 1e-3 L-BFGS is still at
    # |∇J| 0.62 after 60 iterations (issue #26: surface convergence).
    assert r.converged is True and r.grad_norm <= 0.5, (r.reason, r.grad_norm)
    assert r.rows["data"][-1] < 0.01 * r.rows["data"][0], r.rows["data"]
    assert r.rows["objective"][-1] < r.rows["objective"][0]
    # The matched vertices moved towards the target (measured: 0.040 -> 0.015 at most).
    target = np.load(tmp_path / "target.npy")
    before = np.abs(np.load(tmp_path / "template.npy") - target).max()
    assert np.abs(r.q - target).max() < 0.6 * before
    binary = vpm_binary()
    if binary is None:
        pytest.skip("no vpm binary")
    lines = ['[model]\nname = "epdiff-h1"\nalpha = 0.15', "[domain]\nlength = [1.0, 1.0, 1.0]\ncells = [12, 12, 12]",
             '[time]\nscheme = "stormer-verlet"\ndt = 0.25\nt_end = 1.0', '[solver]\nkind = "newton"\ntol = 1e-12',
             '[matching]\ntemplate_file = "template.npy"\ntarget_file = "target.npy"\n'
             'template_faces_file = "template_faces.npy"\ntarget_faces_file = "faces.npy"\n'
             'kind = "surfaces"\nsigma = 0.5\ngtol = 0.5\nmax_iter = 100']
    path = tmp_path / "match.toml"
    path.write_text("\n".join(lines) + "\n")
    subprocess.run([binary, "match", str(path), "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    assert np.array_equal(np.load(tmp_path / "cli" / "final" / "p0.npy"), r.p0)


def test_bad_meshes_raise_scene_error_naming_the_key_and_the_face(tmp_path):
    _, faces = icosphere(1, sphere)
    out_of_range = faces.copy()
    out_of_range[7, 2] = 42
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(surface_scene(tmp_path, template_faces=out_of_range))
    assert e.value.key == "matching.template_faces_file", str(e.value)
    assert "face 7" in str(e.value), str(e.value)
    turned = faces.copy()
    turned[30, [0, 1]] = turned[30, [1, 0]]
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(surface_scene(tmp_path, template_faces=turned))
    assert "not consistently oriented" in str(e.value), str(e.value)
    with pytest.raises(vpm.SceneError) as e:
        vpm.match(surface_scene(tmp_path, template_faces=faces[:, :2]))
    assert e.value.key == "matching.template_faces_file", str(e.value)
