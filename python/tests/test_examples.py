"""The example scripts stay executable (short runs; fig08.py without matplotlib saves .npz)."""

import subprocess
import sys

from conftest import ROOT

EXAMPLES = ROOT / "python" / "examples"


def test_fig08_short(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLES / "fig08.py"), "--t-end", "0.05", "--out", str(tmp_path / "f.png")],
                       cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "512 particles, 50 steps" in r.stdout
    assert (tmp_path / "f.png").exists() or (tmp_path / "fig08.npz").exists()


def test_bench_short():
    r = subprocess.run([sys.executable, str(EXAMPLES / "bench_python_lagrangian.py"), "--steps", "5", "--repeats", "1",
                        "--cells", "16"], capture_output=True, text=True, check=True)
    assert "Python H1" in r.stdout and "max |q_rust - q_python|" in r.stdout
