"""Lagrangians written in NumPy: templates for your own, and references for tests.

:class:`H1` is EPDiff's H^1 Lagrangian ``L(u) = 1/2 u.Hu`` with the finite-element
Helmholtz matrix ``H = M + alpha^2 K`` (P1 hats in 1D, Q1 bilinear elements in 2D, Q1
trilinear elements in 3D) on the periodic grid, the same operator as the Rust model
``epdiff-h1``: H is circulant with symbol ``m(th) + alpha^2 k(th)`` in 1D,
``m1 m2 + alpha^2 (k1 m2 + m1 k2)`` in 2D, ``m1 m2 m3 + alpha^2 (k1 m2 m3 + m1 k2 m3 +
m1 m2 k3)`` in 3D (the mass a product over the axes, the stiffness a sum over the axes of
``k`` on that axis times ``m`` on the others), where
``m(th) = h (4 + 2 cos th) / 6`` and ``k(th) = (2 - 2 cos th) / h``; so ``apply_h`` and
``solve_h`` are a real FFT, a multiplication or division by the symbol, and an inverse FFT.

:class:`ShallowWater` is a Lagrangian ``L(u, rho)`` with an advected density, the Rust model
``shallow-water`` without smoothing (``smoothing = 0``): on the grid with cell volume ``V``,
depth ``rho = [m]^G / V`` and grid mass ``[m]^G = V rho``,
``L(u, rho) = 1/2 sum_k V rho_k |u_k|^2 - g/2 V sum_k rho_k^2``, so
``dL/du = V rho u``, ``u = b / (V rho)``, ``dL/drho = 1/2 V |u|^2 - g V rho``.
"""

import numpy as np

__all__ = ["H1", "ShallowWater"]


class H1:
    """``H = M + alpha^2 K`` on ``grid`` (a :class:`vpm.Grid`), by FFT.

    Grid arrays have shape (*cells, d), as :attr:`vpm.Integrator.u`.
    """

    def __init__(self, grid, alpha):
        self.cells = tuple(grid.cells)
        self.axes = tuple(range(len(self.cells)))
        ms, ks = [], []
        for a, (n, h) in enumerate(zip(grid.cells, grid.spacing)):
            # rfftn keeps the last axis halved.
            j = np.arange(n // 2 + 1 if a == len(self.cells) - 1 else n)
            th = 2.0 * np.pi * j / n
            shape = [1] * len(self.cells)
            shape[a] = len(j)
            ms.append((h * (4.0 + 2.0 * np.cos(th)) / 6.0).reshape(shape))
            ks.append(((2.0 - 2.0 * np.cos(th)) / h).reshape(shape))
        mass = np.prod(np.broadcast_arrays(*ms), axis=0)
        stiffness = sum(
            np.prod(np.broadcast_arrays(*(ks[b] if b == a else ms[b] for b in self.axes)), axis=0)
            for a in self.axes
        )
        self.symbol = (mass + alpha**2 * stiffness)[..., None]

    def _apply(self, x, f):
        xh = np.fft.rfftn(x, axes=self.axes)
        return np.fft.irfftn(f(xh), s=self.cells, axes=self.axes)

    def apply_h(self, u):
        """H u."""
        return self._apply(u, lambda x: x * self.symbol)

    def solve_h(self, b):
        """H^-1 b."""
        return self._apply(b, lambda x: x / self.symbol)


class ShallowWater:
    """Shallow water with gravity ``g`` on ``grid`` (a :class:`vpm.Grid`), no smoothing.

    ``L(u, rho) = 1/2 sum_k V rho_k |u_k|^2 - g/2 V sum_k rho_k^2`` (``V`` the cell volume,
    ``rho = [m]^G / V`` the depth): the same arithmetic as the Rust model ``shallow-water``
    with ``smoothing = 0``. Velocities, momenta (*cells, d); densities (*cells,), as
    :attr:`vpm.Integrator.u` and :attr:`vpm.Integrator.rho`. ``drho`` is ``None`` when the
    density does not change. Every node must carry mass (``rho > 0``).
    """

    def __init__(self, grid, g):
        if not (np.isfinite(g) and g > 0):
            raise ValueError(f"g = {g}: gravity must be a positive finite number")
        self.g = float(g)
        self.vol = float(np.prod(grid.spacing))

    def value(self, u, rho):
        """L(u, rho): kinetic minus potential energy."""
        kinetic = 0.5 * self.vol * np.sum(rho * np.sum(u * u, axis=-1))
        return float(kinetic - 0.5 * self.g * self.vol * np.sum(rho * rho))

    def momentum(self, u, rho):
        """dL/du = V rho u."""
        return self.vol * rho[..., None] * u

    def velocity(self, b, rho, u_guess):
        """u = b / (V rho), the inverse Legendre map."""
        dry = np.flatnonzero(~(rho > 0))
        if dry.size:
            from . import LagrangianError
            raise LagrangianError(f"grid node {dry[0]} (C order) carries no mass; every node must be covered")
        return b / (self.vol * rho[..., None])

    def velocity_derivative(self, u, rho, db, drho):
        """du = (db - V drho u) / (V rho)."""
        if drho is None:
            return db / (self.vol * rho[..., None])
        return (db - self.vol * drho[..., None] * u) / (self.vol * rho[..., None])

    def density_derivative(self, u, rho):
        """dL/drho = 1/2 V |u|^2 - g V rho."""
        return 0.5 * self.vol * np.sum(u * u, axis=-1) - rho * (self.g * self.vol)

    def density_derivative_derivative(self, u, rho, du, drho):
        """V u.du - g V drho."""
        out = self.vol * np.sum(u * du, axis=-1)
        if drho is None:
            return out
        return out - drho * (self.g * self.vol)
