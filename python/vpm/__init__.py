"""vpm: variational particle-mesh integrators (Cotter & Holm) from Python.

NumPy arrays in and out; the numerics are the Rust framework's (the ``vpm`` crate and its
plugins), built into the native module ``vpm._vpm``.

- :class:`Grid` -- a periodic grid, ``Grid(cells, length)``;
- :class:`Model` -- a model of the ``vpm`` program by its scene name (``"epdiff-h1"``,
  ``"epdiff-h1-potential"``, ``"shallow-water"``) and its ``[model]`` keys;
- :class:`Integrator` -- a Lagrangian (a model, or a Python object: ``L(u)`` with
  ``apply_h`` and ``solve_h`` or ``value``, ``momentum``, ...; ``L(u, rho)`` with an
  advected density when it has ``density_derivative``), a basis, a scheme and a solver
  stepping particles: ``step(dt)``, ``run(dt, steps, every=..., callback=...)``; state
  ``q``, ``p`` (n, d), ``j`` (n, d, d), ``m`` (n,); grid velocity ``u`` (*cells, d);
- :func:`check_discrete_action` -- the framework's discrete-action check (the first test of
  a Lagrangian) on an integrator's Lagrangian, scheme and solver;
- :func:`run_scene` -- a scene run exactly as ``vpm run`` runs it;
- :func:`match` -- a scene's ``[matching]`` section run exactly as ``vpm match`` runs it;
- :func:`names` -- the scene names of models, bases, schemes, solvers and predictors;
- the exceptions of :mod:`vpm._errors` (``SceneError``, ``SolverError``, ...).
"""

import csv
import json
import os
import shutil
import tempfile

import numpy as np

from . import _vpm
from ._errors import LagrangianError, RunError, SceneError, SolverError, StateError, VpmError

__version__ = _vpm.__version__
Grid = _vpm.Grid
Model = _vpm.Model
names = _vpm.names
ActionCheck = _vpm.ActionCheck

__all__ = [
    "Grid", "Model", "Integrator", "Trajectory", "check_discrete_action", "ActionCheck", "SceneResult", "run_scene", "MatchResult", "match", "names",
    "VpmError", "SceneError", "StateError", "RunError", "SolverError", "LagrangianError",
]


def _progress_bar(progress, total, unit="step"):
    """A tqdm bar when asked for (True) and tqdm is installed, a given object, or None."""
    if progress is None or progress is False:
        return None
    if progress is True:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            return None
        return tqdm(total=total, unit=unit)
    return progress


class Trajectory:
    """What :meth:`Integrator.run` recorded, as arrays with a leading record axis.

    ``step`` (k,), ``t`` (k,), ``energy`` (k,), ``momentum`` (k, d), ``iterations`` (k,),
    ``residual`` (k,) (0 at the initial record), and the fields asked for in ``record``:
    ``q``, ``p`` (k, n, d), ``u`` (k, *cells, d), ``j`` (k, n, d, d), ``pj`` (k, n, d).
    ``diagnostics`` is a dict of the 1-D arrays.
    """

    def __init__(self, columns, fields):
        self.diagnostics = {k: np.asarray(v) for k, v in columns.items()}
        for k, v in self.diagnostics.items():
            setattr(self, k, v)
        for k, v in fields.items():
            setattr(self, k, np.asarray(v))
        self.fields = tuple(fields)

    def __len__(self):
        return len(self.diagnostics["step"])

    def __repr__(self):
        return f"Trajectory({len(self)} records, fields={self.fields})"


class Integrator(_vpm.Integrator):
    """Steps particles with a Lagrangian, a B-spline basis, a scheme and a solver.

    ``Integrator(grid, lagrangian, q, p, *, m=None, track_j=False, basis="bspline3",
    scheme="symplectic-euler-a", solver="fixed-point", tol=1e-12, max_iter=100,
    anderson_depth=0, predictor="quadratic")``

    ``lagrangian`` is a :class:`Model`, a model name, a Python object with ``apply_h(u)``
    and ``solve_h(b)`` on grid arrays of shape (*cells, d) (a quadratic Lagrangian
    ``L = 1/2 u.Hu``), one with ``value(u)``, ``momentum(u)``, ``velocity(b, u_guess)``
    and ``velocity_derivative(u, db)``, or a Lagrangian ``L(u, rho)`` with an advected
    density ``rho = [m]^G / V`` (arrays (*cells,)), told apart by its
    ``density_derivative``: ``value(u, rho)``, ``momentum(u, rho)``, ``velocity(b, rho,
    u_guess)``, ``velocity_derivative(u, rho, db, drho)``, ``density_derivative(u, rho)``
    (dL/drho, (*cells,)) and ``density_derivative_derivative(u, rho, du, drho)`` (its
    derivative); ``drho`` is ``None`` when the density does not change. Such a Lagrangian
    needs masses ``m``. :class:`vpm.lagrangians.ShallowWater` is the template. ``q`` and
    ``p`` have shape (n, d) (or (n,) in 1D); P is momentum x volume. Arrays are converted
    to float64 (copies).
    """

    def run(self, dt, steps, every=1, callback=None, record=("q", "p", "u"), progress=None):
        """Take ``steps`` steps of size ``dt``, recording at step 0, every ``every`` steps
        and at the last step.

        ``record`` names the fields kept per record (``"q"``, ``"p"``, ``"u"``, ``"j"``,
        ``"pj"``); diagnostics (step, t, energy, momentum, iterations, residual) are always
        kept. ``callback(integrator)`` is called at each record after it is taken; returning
        ``False`` stops the run there. ``progress=True`` draws a tqdm bar when tqdm is
        installed (or pass any object with ``update(n)`` and ``close()``). Each step
        releases the GIL; Ctrl-C stops between steps (KeyboardInterrupt, the state at the
        last finished step). Returns a :class:`Trajectory`.
        """
        steps, every = int(steps), int(every)
        if steps < 0 or every < 1:
            raise SceneError(f"steps = {steps}, every = {every}: need steps >= 0 and every >= 1")
        unknown = set(record) - {"q", "p", "u", "j", "pj"}
        if unknown:
            raise SceneError(f"record: unknown fields {sorted(unknown)}; allowed: q, p, u, j, pj")
        cols = {"step": [], "t": [], "energy": [], "momentum": [], "iterations": [], "residual": []}
        fields = {k: [] for k in record}
        bar = _progress_bar(progress, steps)

        def take(info):
            cols["step"].append(self.step_count)
            cols["t"].append(self.t)
            cols["energy"].append(self.energy())
            cols["momentum"].append(self.momentum())
            cols["iterations"].append(info["iterations"])
            cols["residual"].append(info["residual"])
            for k in record:
                fields[k].append(self.pj() if k == "pj" else getattr(self, k))
            return callback is None or callback(self) is not False

        try:
            go = take({"iterations": 0, "residual": 0.0})
            done = 0
            while go and done < steps:
                info = self.step(dt)
                done += 1
                if bar is not None:
                    bar.update(1)
                if done % every == 0 or done == steps:
                    go = take(info)
        finally:
            if bar is not None:
                bar.close()
        return Trajectory(cols, fields)


def check_discrete_action(integrator, dt, steps=3):
    """Take ``steps`` steps of size ``dt`` from ``integrator``'s state (a copy: the state is
    not changed; the predictor restarts) with its Lagrangian, scheme and solver, and measure
    how far the discrete action is from stationary along them.

    Returns an :class:`ActionCheck`: ``positions``, ``multipliers``, ``velocities`` (the
    largest relative directional derivative of the action per kind of variable: 0 is
    stationary, ~1e-8 or less along a trajectory solved to 1e-12, 1e-2..1 for a wrong
    derivative of the Lagrangian), ``stages``, ``worst`` and ``passes(tol=1e-7)``. The check
    uses only the Lagrangian's ``value``, so it tests a Python Lagrangian's derivatives
    (``momentum``, ``density_derivative``, ...) independently of them; write it as the
    first test of a new Lagrangian. An exception raised in a Python Lagrangian comes out as
    itself; a solver failure is a :class:`SolverError`.
    """
    return _vpm.check_discrete_action(integrator, dt, steps)


class SceneResult:
    """A finished scene run: ``q``, ``p`` (n, d), ``u`` (*cells, d) and, when written,
    ``j``, ``m``, ``rho``, ``images``, ``index`` (from ``final/``); ``diagnostics``: the
    columns of ``diagnostics.csv`` as 1-D float arrays keyed by the CSV header; ``out``:
    the output folder (``None`` when it was temporary and has been removed)."""

    def __init__(self, folder, keep):
        final = os.path.join(folder, "final")
        for name in ("q", "p", "u", "j", "m", "rho", "images", "index"):
            path = os.path.join(final, name + ".npy")
            setattr(self, name, np.load(path) if os.path.exists(path) else None)
        self.diagnostics = _read_csv(os.path.join(folder, "diagnostics.csv"))
        self.out = folder if keep else None

    def __repr__(self):
        n = None if self.q is None else self.q.shape[0]
        return f"SceneResult(n={n}, rows={len(self.diagnostics.get('step', []))}, out={self.out!r})"


def _read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    return {h: np.array([float(r[i]) for r in body], dtype=np.float64) for i, h in enumerate(header)}


def run_scene(scene, out=None, set=None, verbose=False, progress=None):
    """Run a scene exactly as ``vpm run SCENE [--out OUT] [--set k=v ...] --quiet`` does.

    ``scene`` is a path to a TOML scene file or a dict of its tables (relative paths in a
    dict resolve against the current folder); ``set`` a dict ``{"time.dt": 0.01, ...}`` of
    overrides by dotted key. With ``out`` the run's folder is written there (the same files
    as ``vpm run``); without it a temporary folder is used and removed. Returns a
    :class:`SceneResult`. Raises :class:`SceneError` for an invalid scene (the message
    names the key), :class:`SolverError` / :class:`RunError` for a run that failed.
    The run releases the GIL; Ctrl-C stops it after the current step (a checkpoint of that
    step is written, ``vpm resume OUT`` continues) and raises KeyboardInterrupt.
    ``progress=True`` draws a tqdm bar when tqdm is installed.
    """
    keep = out is not None
    folder = os.fspath(out) if keep else tempfile.mkdtemp(prefix="vpm-run-")
    bar = _progress_bar(progress, None)
    try:
        _vpm.run_scene_into(scene, folder, set=set, verbose=verbose, progress=bar)
        return SceneResult(folder, keep)
    finally:
        if bar is not None:
            bar.close()
        if not keep:
            shutil.rmtree(folder, ignore_errors=True)


class MatchResult:
    """A finished ``vpm match``: ``p0`` (n, d) the initial momenta found, ``q`` (n, d) the
    template shot with them to T, ``gradient`` (n, d) the gradient of J at ``p0`` (``None``
    for exact shooting), ``grid_lines`` (lines, points, d) the grid lines carried by the flow
    (2D; in 3D lines of the x-y plane through the middle of the shapes' z range; ``None``
    in 1D); ``rows``: the columns of ``matching.csv`` as 1-D float arrays
    (``iteration``, ``objective``, ``energy``, ``data``, ``grad_norm``, ``wall_s``; exact
    shooting: ``iteration``, ``residual``); ``info``: ``run.json`` as a dict, with
    ``reason`` (why the optimiser stopped), ``iterations``, ``converged``, ``objective``,
    ``energy``, ``data``, ``grad_norm`` as attributes; ``out``: the folder (``None`` when
    it was temporary and has been removed)."""

    def __init__(self, folder, keep):
        final = os.path.join(folder, "final")
        for name in ("p0", "q", "gradient", "grid_lines"):
            path = os.path.join(final, name + ".npy")
            setattr(self, name, np.load(path) if os.path.exists(path) else None)
        self.rows = _read_csv(os.path.join(folder, "matching.csv"))
        with open(os.path.join(folder, "run.json")) as f:
            self.info = json.load(f)
        self.reason = self.info.get("termination_reason")
        self.iterations = self.info.get("iterations")
        self.converged = self.info.get("converged")
        for name in ("objective", "energy", "data", "grad_norm"):
            v = self.info.get(name)
            setattr(self, name, float("nan") if v is None else float(v))
        self.out = folder if keep else None

    def __repr__(self):
        return (f"MatchResult(n={self.p0.shape[0]}, iterations={self.iterations}, "
                f"converged={self.converged}, objective={self.objective:.6g}, out={self.out!r})")


def match(scene, out=None, set=None, progress=None):
    """Match a template to a target exactly as ``vpm match SCENE [--out OUT] [--set k=v ...]
    --quiet`` does: the scene's ``[matching]`` section (``template_file``, ``target_file``,
    ``kind``, ``sigma``, ``max_iter``, ``gtol``, ``initial_p_file``).

    ``scene`` is a path to a TOML scene file or a dict of its tables (relative paths in a
    dict resolve against the current folder); ``set`` a dict of overrides by dotted key,
    e.g. ``{"matching.sigma": 0.05}``. With ``out`` the run folder is written there (the
    files of ``vpm match``); without it a temporary folder is used and removed. Returns a
    :class:`MatchResult`. Raises :class:`SceneError` for invalid input (the message names
    the key or file), :class:`SolverError` / :class:`RunError` for a shot or an optimiser
    that failed. The GIL is released while matching. Ctrl-C stops the optimiser after its
    current iteration and raises ``KeyboardInterrupt`` (with ``out``, ``matching.csv`` keeps
    the rows so far and ``run.json`` says ``"interrupted"``). ``progress=True`` draws a tqdm
    bar of L-BFGS iterations when tqdm is installed; any object with ``update(n)`` and
    ``close()`` may be given instead.
    """
    keep = out is not None
    folder = os.fspath(out) if keep else tempfile.mkdtemp(prefix="vpm-match-")
    bar = _progress_bar(progress, None, unit="it")
    try:
        _vpm.match_scene_into(scene, folder, set=set, progress=bar)
        return MatchResult(folder, keep)
    finally:
        if bar is not None:
            bar.close()
        if not keep:
            shutil.rmtree(folder, ignore_errors=True)
