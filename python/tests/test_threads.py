"""The GIL is released during steps and runs; Ctrl-C stops a run cleanly between steps."""

import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import vpm
import vpm.lagrangians
from conftest import SCENES, CountingBar, tophat_state


def _sigint_after(seconds):
    t = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


class _CtrlCOnFirstUpdate(CountingBar):
    """A progress object that sends SIGINT to this process the first time steps are reported:
    the interrupt then arrives while the run is in progress, whatever the machine's speed."""

    def update(self, k):
        first = self.n == 0
        super().update(k)
        if first:
            os.kill(os.getpid(), signal.SIGINT)


def test_ctrl_c_stops_run_scene_with_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    bar = _CtrlCOnFirstUpdate()
    # 10^6 steps of 65536 particles: no machine finishes this before the first progress report.
    overrides = {"output.plots": [], "time.t_end": 1000.0, "output.every": 10**6}
    with pytest.raises(KeyboardInterrupt):
        vpm.run_scene(SCENES / "fig08-tophat-2d.toml", out=out, set=overrides, progress=bar)
    assert 0 < bar.n < 10**6
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    assert any((out / "checkpoints").iterdir())


def test_ctrl_c_stops_integrator_run_between_steps():
    grid = vpm.Grid([64, 64])
    q, p = tophat_state(128)
    integ = vpm.Integrator(grid, "epdiff-h1", q, p)
    timer = _sigint_after(0.5)
    try:
        with pytest.raises(KeyboardInterrupt):
            integ.run(1e-3, 10**6, every=1000, record=())
    finally:
        timer.cancel()
    n = integ.step_count
    assert 0 < n < 10**6 and integ.t == pytest.approx(n * 1e-3, rel=1e-12)
    assert np.isfinite(integ.q).all()
    integ.step(1e-3)  # still usable
    assert integ.step_count == n + 1


def test_gil_released_during_steps():
    grid = vpm.Grid([64, 64])
    q, p = tophat_state(128)
    integ = vpm.Integrator(grid, "epdiff-h1", q, p)
    ticks = 0
    th = threading.Thread(target=lambda: integ.run(1e-3, 200, record=()))
    th.start()
    while th.is_alive():
        ticks += 1
        time.sleep(0.001)
    th.join()
    assert integ.step_count == 200
    assert ticks > 20  # the main thread ran Python while the other stepped


def test_busy_integrator_is_an_error_not_a_deadlock():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    holder = {}

    class Reentrant(vpm.lagrangians.H1):
        def solve_h(self, b):
            holder["integ"].q  # the integrator is inside its step
            return super().solve_h(b)

    holder["integ"] = vpm.Integrator(grid, Reentrant(grid, 0.2), q, p)
    with pytest.raises(RuntimeError, match="busy"):
        holder["integ"].step(1e-3)


def test_progress_object_is_updated():
    grid = vpm.Grid([16, 16])
    q, p = tophat_state(32)
    bar = CountingBar()
    vpm.Integrator(grid, "epdiff-h1", q, p).run(1e-3, 7, record=(), progress=bar)
    assert bar.n == 7 and bar.closed
    bar = CountingBar()
    vpm.run_scene(SCENES / "demo.toml", set={"time.t_end": 20.0, "output.plots": [], "output.plot_times": [0.0]},
                  progress=bar)
    assert bar.n == 200 and bar.closed
