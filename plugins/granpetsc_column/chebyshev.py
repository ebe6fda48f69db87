"""Mapped Chebyshev–Gauss–Lobatto collocation on [0, L] (nodes ascending).

The Chebyshev variable t ∈ [−1, 1] (nodes t_j = −cos(πj/N)) maps to ξ = (1 + t)/2 ∈ [0, 1] and to
s = L sinh(βξ)/sinh(β) (s = Lξ for β = 0): an analytic map that clusters nodes towards s = 0 when
β > 0, for a layer of width ~ L β/sinh β there.  Values at the nodes map to Chebyshev coefficients
in t by a DCT-I; the series is evaluated, differentiated and integrated with
:mod:`numpy.polynomial.chebyshev`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import chebyshev as C
from scipy.fft import dct


class Chebyshev:
    """Collocation on [0, ``length``] with ``n`` + 1 nodes and map parameter ``beta`` ≥ 0."""

    def __init__(self, n: int, length: float, beta: float = 0.0):
        if n < 2:
            raise ValueError("a Chebyshev grid needs n >= 2")
        self.n, self.length, self.beta = int(n), float(length), float(beta)
        j = np.arange(self.n + 1)
        self.t = -np.cos(math.pi * j / self.n)
        self.s = self.s_of_t(self.t)
        self.s[0], self.s[-1] = 0.0, self.length
        self.ds_dt = self._ds_dt(self.t)
        self.D = self._diff_matrix() / self.ds_dt[:, None]
        self.weights = self._clenshaw_curtis() * self.ds_dt

    # -- the map --------------------------------------------------------------------------

    def s_of_t(self, t):
        xi = 0.5 * (1.0 + np.asarray(t, dtype=float))
        if self.beta == 0.0:
            return self.length * xi
        return self.length * np.sinh(self.beta * xi) / math.sinh(self.beta)

    def t_of_s(self, s):
        s = np.asarray(s, dtype=float)
        if self.beta == 0.0:
            xi = s / self.length
        else:
            xi = np.arcsinh(s * math.sinh(self.beta) / self.length) / self.beta
        return 2.0 * xi - 1.0

    def _ds_dt(self, t):
        xi = 0.5 * (1.0 + np.asarray(t, dtype=float))
        if self.beta == 0.0:
            return np.full_like(xi, 0.5 * self.length)
        return 0.5 * self.length * self.beta * np.cosh(self.beta * xi) / math.sinh(self.beta)

    # -- collocation ----------------------------------------------------------------------

    def _diff_matrix(self):
        """Trefethen's cheb() on the ascending nodes t (d/dt)."""
        n, x = self.n, self.t
        c = np.ones(n + 1)
        c[0] = c[-1] = 2.0
        c *= (-1.0) ** np.arange(n + 1)
        dx = x[:, None] - x[None, :]
        D = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
        D -= np.diag(D.sum(axis=1))
        return D

    def _clenshaw_curtis(self):
        """Clenshaw–Curtis weights on [-1, 1] (exact for polynomials of degree n)."""
        n = self.n
        inner = math.pi * np.arange(1, n) / n
        w = np.zeros(n + 1)
        v = np.ones(n - 1)
        if n % 2 == 0:
            w[0] = w[n] = 1.0 / (n * n - 1)
            for k in range(1, n // 2):
                v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
            v -= np.cos(n * inner) / (n * n - 1)
        else:
            w[0] = w[n] = 1.0 / (n * n)
            for k in range(1, (n - 1) // 2 + 1):
                v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
        w[1:-1] = 2.0 * v / n
        return w

    def coefficients(self, values):
        """Chebyshev coefficients (in t) of the interpolant of ``values`` at the nodes."""
        v = np.asarray(values, dtype=float)[::-1]           # descending t = cos(πj/N)
        a = dct(v, type=1) / self.n
        a[0] *= 0.5
        a[-1] *= 0.5
        return a

    def evaluate(self, coeffs, s):
        """The series ``coeffs`` at points ``s`` of [0, L]."""
        return C.chebval(self.t_of_s(s), coeffs)

    def integral_from_top(self, values):
        """Coefficients (in t) of F(s) = ∫_s^L f ds' for ``values`` of f at the nodes."""
        return -C.chebint(self.coefficients(np.asarray(values) * self.ds_dt), lbnd=1.0)

    def integrate(self, values) -> float:
        """∫_0^L f ds by Clenshaw–Curtis in t."""
        return float(self.weights @ np.asarray(values, dtype=float))
