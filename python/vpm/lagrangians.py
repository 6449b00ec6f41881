"""Lagrangians written in NumPy: templates for your own, and references for tests.

:class:`H1` is EPDiff's H^1 Lagrangian ``L(u) = 1/2 u.Hu`` with the finite-element
Helmholtz matrix ``H = M + alpha^2 K`` (P1 hats in 1D, Q1 bilinear elements in 2D) on the
periodic grid, the same operator as the Rust model ``epdiff-h1``: H is circulant with
symbol ``m(th) + alpha^2 k(th)`` in 1D, ``m1 m2 + alpha^2 (k1 m2 + m1 k2)`` in 2D, where
``m(th) = h (4 + 2 cos th) / 6`` and ``k(th) = (2 - 2 cos th) / h``; so ``apply_h`` and
``solve_h`` are a real FFT, a multiplication or division by the symbol, and an inverse FFT.
"""

import numpy as np

__all__ = ["H1"]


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
        if len(self.cells) == 1:
            sym = ms[0] + alpha**2 * ks[0]
        else:
            sym = ms[0] * ms[1] + alpha**2 * (ks[0] * ms[1] + ms[0] * ks[1])
        self.symbol = sym[..., None]

    def _apply(self, x, f):
        xh = np.fft.rfftn(x, axes=self.axes)
        return np.fft.irfftn(f(xh), s=self.cells, axes=self.axes)

    def apply_h(self, u):
        """H u."""
        return self._apply(u, lambda x: x * self.symbol)

    def solve_h(self, b):
        """H^-1 b."""
        return self._apply(b, lambda x: x / self.symbol)
