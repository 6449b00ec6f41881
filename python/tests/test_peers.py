"""The dense NumPy peers' own gradient checks (benches/peers): their hand-derived adjoints
against central differences, so that the cost tables in BENCHMARKS §6 compare vpm with a
correct peer."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

PEERS = Path(__file__).resolve().parents[2] / "benches" / "peers"


@pytest.mark.parametrize("peer", ["dense_landmarks.py", "dense_surfaces.py"])
def test_dense_peer_gradient_matches_central_differences(peer):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, str(PEERS / peer), "--selftest"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "selftest" in out.stdout
