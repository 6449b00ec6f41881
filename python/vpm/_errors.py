"""The exceptions of vpm, mirroring the Rust errors.

Every exception is a :class:`VpmError`. Invalid input (a scene key, a model key, an array
of the wrong shape, a non-finite state) is a :class:`SceneError` (also a ``ValueError``);
a failure while running is a :class:`RunError` (also a ``RuntimeError``), and a solver that
did not converge is its subclass :class:`SolverError` with the step, time, stage,
iterations and residual of the failure.
"""

import re

__all__ = ["VpmError", "SceneError", "StateError", "RunError", "SolverError", "LagrangianError"]

_KEY = re.compile(r'(?:key "|\b)((?:title|model|domain|discretization|particles|initial|time|solver|output|sweep|matching)(?:\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])*)')


class VpmError(Exception):
    """Base class of every vpm error."""


class SceneError(VpmError, ValueError):
    """Invalid input: a scene or model key, a file, an argument.

    ``key`` is the dotted scene key the message names (e.g. ``"time.dt"``), or ``None``.
    """

    def __init__(self, msg, key=None):
        super().__init__(msg)
        if key is None:
            # Past the "scene file PATH: " prefix (a path may contain a section's name).
            body = msg.split(": ", 1)[1] if msg.startswith("scene file ") and ": " in msg else msg
            m = _KEY.search(body)
            key = m.group(1) if m else None
        self.key = key


class StateError(SceneError):
    """A state that cannot be integrated (non-finite positions or momenta, bad masses)."""


class RunError(VpmError, RuntimeError):
    """A run or step that failed part-way (the state is left at the last good step)."""


class SolverError(RunError):
    """An implicit stage did not converge.

    Attributes: ``step`` (index of the failed step), ``t`` (time at its start), ``dt``,
    ``stage`` (stage of the scheme), ``solver`` (``"fixed-point"``, ``"newton"``),
    ``iterations`` and ``residual``.
    """

    def __init__(self, msg, step=None, t=None, dt=None, stage=None, solver=None, iterations=None, residual=None):
        super().__init__(msg)
        self.step, self.t, self.dt, self.stage = step, t, dt, stage
        self.solver, self.iterations, self.residual = solver, iterations, residual


class LagrangianError(RunError):
    """The inverse Legendre map of a Lagrangian failed."""


_STEP = re.compile(
    r"step (\d+) \(t = ([^,]+), dt = ([^)]+)\) stage (\d+): (\S+) (?:did not converge in|diverged after|failed at iteration) (\d+)"
    r"(?: iterations)?(?:.*?residual ([-+0-9.eEinfNa]+))?"
)


def _from_run_message(msg):
    """A RunError of the driver as a SolverError when its message is a solver failure."""
    m = _STEP.search(msg)
    if not m:
        return RunError(msg)
    res = float(m.group(7)) if m.group(7) else None
    return SolverError(msg, step=int(m.group(1)), t=float(m.group(2)), dt=float(m.group(3)),
                       stage=int(m.group(4)), solver=m.group(5), iterations=int(m.group(6)), residual=res)
