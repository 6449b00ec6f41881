"""Shared helpers: small particle states, the CLI binary, the repository's scenes."""

import os
import pathlib
import shutil

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"


def tophat_state(per_axis=32, lower=(0.3, 0.3), upper=(0.5, 0.7), amp=(1.0, 0.0), length=1.0, carriers_only=True):
    """A 2D lattice (offset 1/2) with the top-hat momentum density of Fig 8: P = m(Q) * volume."""
    h = length / per_axis
    x = (np.arange(per_axis) + 0.5) * h
    qx, qy = np.meshgrid(x, x, indexing="ij")
    q = np.stack([qx.ravel(), qy.ravel()], axis=1)
    inside = np.all((q > np.array(lower)) & (q < np.array(upper)), axis=1)
    p = np.zeros_like(q)
    p[inside] = np.array(amp) * h * h
    if carriers_only:
        return q[inside].copy(), p[inside].copy()
    return q, p


class CountingBar:
    """A progress object: counts what ``update`` is given, remembers ``close``."""

    def __init__(self):
        self.n, self.closed = 0, False

    def update(self, k):
        self.n += k

    def close(self):
        self.closed = True


def vpm_binary():
    """The `vpm` program built by cargo: $VPM_BIN, else target/release/vpm under
    $CARGO_TARGET_DIR or the workspace."""
    cands = [os.environ.get("VPM_BIN")]
    for t in (os.environ.get("CARGO_TARGET_DIR"), str(ROOT / "target")):
        if t:
            cands.append(os.path.join(t, "release", "vpm"))
    cands.append(shutil.which("vpm"))
    for c in cands:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    return None


@pytest.fixture(scope="session")
def vpm_bin():
    b = vpm_binary()
    if b is None:
        pytest.skip("the vpm binary is not built (cargo build --release; or set VPM_BIN)")
    return b
