"""Invariants seen from Python: P.J per particle and energy."""

import numpy as np
import pytest

import vpm
from vpm.lagrangians import H1
from conftest import tophat_state


@pytest.mark.parametrize("lag", ["rust", "python"])
def test_pj_conserved_to_round_off(lag):
    grid = vpm.Grid([32, 32], [1.0, 1.0])
    q, p = tophat_state(64)
    model = vpm.Model("epdiff-h1", alpha=0.2) if lag == "rust" else H1(grid, 0.2)
    integ = vpm.Integrator(grid, model, q, p, track_j=True, scheme="stormer-verlet")
    pj0 = integ.pj()
    traj = integ.run(1e-3, 200, every=50, record=("pj",))
    drift = np.abs(traj.pj - pj0).max() / np.abs(pj0).max()
    assert traj.pj.shape == (5, len(q), 2)
    assert drift < 1e-13, drift
    e = traj.energy
    assert np.abs(e - e[0]).max() / e[0] < 1e-5


def test_j_starts_at_identity():
    grid = vpm.Grid([16, 16], [1.0, 1.0])
    q, p = tophat_state(32)
    integ = vpm.Integrator(grid, "epdiff-h1", q, p, track_j=True)
    np.testing.assert_array_equal(integ.j, np.broadcast_to(np.eye(2), (len(q), 2, 2)))
