"""Type stubs of the vpm package (the native classes of vpm._vpm and the Python layer)."""

import os
from typing import Any, Callable, Mapping, Optional, Protocol, Sequence, Union

import numpy as np
import numpy.typing as npt

from ._errors import (
    LagrangianError as LagrangianError,
    RunError as RunError,
    SceneError as SceneError,
    SolverError as SolverError,
    StateError as StateError,
    VpmError as VpmError,
)

__version__: str

FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike

class Grid:
    """A periodic uniform grid: cells[a] nodes on axis a of a box of side length[a] (1D, 2D, 3D)."""

    def __init__(self, cells: Sequence[int], length: Optional[Sequence[float]] = None) -> None: ...
    @property
    def cells(self) -> list[int]: ...
    @property
    def length(self) -> list[float]: ...
    @property
    def dim(self) -> int: ...
    @property
    def spacing(self) -> list[float]: ...
    def coordinates(self) -> FloatArray:
        """Node coordinates, shape (*cells, d)."""

class Model:
    """A model of the vpm program by scene name ("epdiff-h1", "epdiff-h1-potential",
    "shallow-water") with its [model] keys, e.g. Model("epdiff-h1", alpha=0.2)."""

    def __init__(self, name: str, **keys: Any) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def keys(self) -> dict[str, Any]: ...
    @property
    def needs_mass(self) -> bool: ...

class QuadraticLagrangian(Protocol):
    """L(u) = 1/2 u.Hu: arrays of shape (*cells, d), float64, C order."""

    def apply_h(self, u: FloatArray) -> ArrayLike: ...
    def solve_h(self, b: FloatArray) -> ArrayLike: ...

class GeneralLagrangian(Protocol):
    """A non-quadratic L(u): value, dL/du, its inverse and the inverse's derivative."""

    def value(self, u: FloatArray) -> float: ...
    def momentum(self, u: FloatArray) -> ArrayLike: ...
    def velocity(self, b: FloatArray, u_guess: FloatArray) -> ArrayLike: ...
    def velocity_derivative(self, u: FloatArray, db: FloatArray) -> ArrayLike: ...

class FluidLagrangian(Protocol):
    """L(u, rho) with an advected density rho = [m]^G / V: u, b, du, db (*cells, d), rho,
    drho (*cells,), C order; drho is None when the density does not change. Told apart
    from the other Lagrangians by density_derivative; needs particle masses."""

    def value(self, u: FloatArray, rho: FloatArray) -> float: ...
    def momentum(self, u: FloatArray, rho: FloatArray) -> ArrayLike: ...
    def velocity(self, b: FloatArray, rho: FloatArray, u_guess: FloatArray) -> ArrayLike: ...
    def velocity_derivative(
        self, u: FloatArray, rho: FloatArray, db: FloatArray, drho: Optional[FloatArray]
    ) -> ArrayLike: ...
    def density_derivative(self, u: FloatArray, rho: FloatArray) -> ArrayLike: ...
    def density_derivative_derivative(
        self, u: FloatArray, rho: FloatArray, du: FloatArray, drho: Optional[FloatArray]
    ) -> ArrayLike: ...

class Trajectory:
    """Records of Integrator.run: step, t, energy (k,), momentum (k, d), iterations,
    residual (k,); fields q, p (k, n, d), u (k, *cells, d), j (k, n, d, d), pj (k, n, d)."""

    diagnostics: dict[str, FloatArray]
    fields: tuple[str, ...]
    step: npt.NDArray[Any]
    t: FloatArray
    energy: FloatArray
    momentum: FloatArray
    iterations: npt.NDArray[Any]
    residual: FloatArray
    q: FloatArray
    p: FloatArray
    u: FloatArray
    j: FloatArray
    pj: FloatArray
    def __len__(self) -> int: ...

class Integrator:
    """Steps particles with a Lagrangian, a basis, a scheme and a solver."""

    def __init__(
        self,
        grid: Grid,
        lagrangian: Union[Model, str, QuadraticLagrangian, GeneralLagrangian, FluidLagrangian],
        q: ArrayLike,
        p: ArrayLike,
        *,
        m: Optional[ArrayLike] = None,
        track_j: bool = False,
        basis: str = "bspline3",
        scheme: str = "symplectic-euler-a",
        solver: str = "fixed-point",
        tol: float = 1e-12,
        max_iter: int = 100,
        anderson_depth: int = 0,
        predictor: str = "quadratic",
    ) -> None: ...
    @property
    def grid(self) -> Grid: ...
    @property
    def dim(self) -> int: ...
    @property
    def basis(self) -> str: ...
    def __len__(self) -> int: ...
    q: FloatArray
    """Positions, (n, d), in the box [0, L)."""
    p: FloatArray
    """Momenta P (momentum x volume), (n, d)."""
    j: Optional[FloatArray]
    """Deformation gradients J, (n, d, d), or None."""
    m: Optional[FloatArray]
    """Masses, (n,), or None."""
    t: float
    @property
    def images(self) -> npt.NDArray[np.int64]:
        """Periodic image counts (n, d): q + images * L is the continuous position."""
    @property
    def step_count(self) -> int: ...
    @property
    def u(self) -> FloatArray:
        """Grid velocity, (*cells, d)."""
    @property
    def b(self) -> FloatArray:
        """Grid momentum [P]^G, (*cells, d)."""
    @property
    def rho(self) -> Optional[FloatArray]:
        """Grid density, (*cells,), or None."""
    scheme: str
    @property
    def solver(self) -> dict[str, Any]: ...
    def set_solver(
        self,
        kind: Optional[str] = None,
        tol: Optional[float] = None,
        max_iter: Optional[int] = None,
        anderson_depth: Optional[int] = None,
        predictor: Optional[str] = None,
    ) -> None: ...
    def energy(self) -> float: ...
    def momentum(self) -> FloatArray: ...
    def pj(self) -> Optional[FloatArray]:
        """P.J per particle, (n, d), or None without J."""
    def step(self, dt: float) -> dict[str, Any]:
        """One step; returns {iterations, residual, map_evals}. Raises SolverError."""
    def run(
        self,
        dt: float,
        steps: int,
        every: int = 1,
        callback: Optional[Callable[["Integrator"], Optional[bool]]] = None,
        record: Sequence[str] = ("q", "p", "u"),
        progress: Any = None,
    ) -> Trajectory: ...

class ActionCheck:
    """The discrete action's stationarity: the largest relative directional derivative over
    the positions, the multipliers and the grid velocities (0 = stationary)."""

    @property
    def positions(self) -> float: ...
    @property
    def multipliers(self) -> float: ...
    @property
    def velocities(self) -> float: ...
    @property
    def stages(self) -> int: ...
    @property
    def worst(self) -> float: ...
    def passes(self, tol: float = 1e-7) -> bool: ...

def check_discrete_action(integrator: Integrator, dt: float, steps: int = 3) -> ActionCheck:
    """steps steps of dt from the integrator's state (not changed), then the action check."""

class SceneResult:
    """q, p (n, d), u (*cells, d), optional j, m, rho, images, index; diagnostics: the
    columns of diagnostics.csv; out: the folder or None."""

    q: FloatArray
    p: FloatArray
    u: FloatArray
    j: Optional[FloatArray]
    m: Optional[FloatArray]
    rho: Optional[FloatArray]
    images: Optional[npt.NDArray[np.int64]]
    index: Optional[npt.NDArray[np.int64]]
    diagnostics: dict[str, FloatArray]
    out: Optional[str]

def run_scene(
    scene: Union[str, os.PathLike[str], Mapping[str, Any]],
    out: Optional[Union[str, os.PathLike[str]]] = None,
    set: Optional[Mapping[str, Any]] = None,
    verbose: bool = False,
    progress: Any = None,
) -> SceneResult: ...
class MatchResult:
    """p0, q (n, d); gradient (n, d) or None (exact shooting); grid_lines (lines, points, d)
    or None (1D); rows: the columns of matching.csv; info: run.json; reason, iterations,
    converged, objective, energy, data, grad_norm; out: the folder or None."""

    p0: FloatArray
    q: FloatArray
    gradient: Optional[FloatArray]
    grid_lines: Optional[FloatArray]
    rows: dict[str, FloatArray]
    info: dict[str, Any]
    reason: Optional[str]
    iterations: Optional[int]
    converged: Optional[bool]
    objective: float
    energy: float
    data: float
    grad_norm: float
    out: Optional[str]

def match(
    scene: Union[str, os.PathLike[str], Mapping[str, Any]],
    out: Optional[Union[str, os.PathLike[str]]] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> MatchResult: ...
def names() -> dict[str, list[str]]: ...
