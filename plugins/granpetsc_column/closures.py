"""Scaled constitutive relations of the chapter-7 column (thesis Eq. 7.5–7.8), with d = m = 1.

In the scaled variables of Eq. 7.10–7.11 the pressure, conductivity and dissipation are
p = p_c T*, κ = κ_c √T*, γ = γ_c T*^{3/2} with, for the packing fraction η and the
Carnahan–Starling χ(η) = (2 − η)/(2(1 − η)³) (the formula under Eq. 7.8):

- Z(η) = 1 + 4ηχ, the reduced pressure η Z(η) (Eq. 7.6 times πd³/6; e → 1 in 1 + 2(1+e)ηχ);
- κ_c = 75/(64√π χ) (1 + 12ηχ/5)² + K η²χ/π^{3/2} (Eq. 7.7): K = 72 as printed, or 24, the
  Enskog/Jenkins–Richman value (closures.md §4: the printed collisional term is 3× too large);
- γ_c = 72 η²χ/π^{3/2} (Eq. 7.8; (1 − e²) is absorbed by the scaling).

The dilute limit used for verification (``dilute=True``): χ = 1, no excluded volume
(p = ηT*, κ_c = κ_c0 = 75/(64√π), γ_c = 72η²/π^{3/2}).

The formulas are scalar numba kernels (the solver's inner loop, :func:`node_state`); the
:class:`ColumnClosure` methods are their vectorised face, returning (value, d value/dη).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from granpetsc_closures.radial_distribution import _cs

PI32 = math.pi ** 1.5
#: Dilute conductivity coefficient κ_c0 = 75/(64√π) (Eq. 7.7 at η → 0).
KAPPA_C0 = 75.0 / (64.0 * math.sqrt(math.pi))
#: Dissipation coefficient of Eq. 7.8.
GAMMA_COEFF = 72.0 / PI32
#: Collisional conductivity coefficients K of Eq. 7.7.
CONDUCTIVITY = {"printed": 72.0, "enskog": 24.0}

#: Carnahan–Starling (χ, dχ/dη) of granpetsc_closures, compiled for scalars (η < 1 here).
_cs_scalar = njit(cache=True)(_cs)

#: Rows of :func:`closure_terms`.
TERMS = ("chi", "dchi", "pz", "dpz", "kappa", "dkappa", "s", "ds")


@njit(cache=True, error_model="numpy")
def _terms(eta, K, dilute):
    """(χ, χ', ηZ, (ηZ)', κ_c, κ_c', γ_c/η, (γ_c/η)') at one η."""
    if dilute:
        chi, dchi = 1.0, 0.0
        pz, dpz = eta, 1.0
        kap, dkap = KAPPA_C0, 0.0
    else:
        chi, dchi = _cs_scalar(eta)
        g = eta * chi
        dg = chi + eta * dchi
        pz = eta + 4.0 * eta * g
        dpz = 1.0 + 4.0 * (g + eta * dg)
        b = 1.0 + 2.4 * g
        kap = KAPPA_C0 * b * b / chi + K * eta * g / PI32
        dkap = KAPPA_C0 * (4.8 * b * dg / chi - b * b * dchi / (chi * chi)) + K * (g + eta * dg) / PI32
    s = GAMMA_COEFF * eta * chi
    ds = GAMMA_COEFF * (chi + eta * dchi)
    return chi, dchi, pz, dpz, kap, dkap, s, ds


@njit(cache=True, error_model="numpy")
def _invert(P, K, dilute):
    """η ≥ 0 with ηZ(η) = P: safeguarded Newton on ln(ηZ) − ln P in the bracket [0, 1)."""
    if P <= 0.0:
        return 0.0
    if dilute:
        return P
    lo, hi = 0.0, 1.0
    x = P / (1.0 + 4.0 * P) if P < 0.5 else 1.0 - (2.0 / (P + 2.0)) ** (1.0 / 3.0)
    x = min(x, 1.0 - 1e-15)
    lp = math.log(P)
    for _ in range(200):
        t = _terms(x, K, dilute)
        r = math.log(t[2]) - lp
        if r < 0.0:
            lo = x
        elif r > 0.0:
            hi = x
        else:
            return x
        new = x - r * t[2] / t[3]
        if (new <= lo or new >= hi) and abs(r) > 1e-15:
            new = 0.5 * (lo + hi)
        if abs(new - x) <= 1e-15 * x:
            return new
        x = new
    return x


@njit(cache=True, error_model="numpy")
def closure_terms(eta, K, dilute):
    """The :data:`TERMS` rows at every η (shape (8, n))."""
    out = np.empty((8, eta.size))
    for i in range(eta.size):
        t = _terms(eta[i], K, dilute)
        for k in range(8):
            out[k, i] = t[k]
    return out


@njit(cache=True, error_model="numpy")
def invert(P, K, dilute):
    """:func:`_invert` at every P."""
    out = np.empty(P.size)
    for i in range(P.size):
        out[i] = _invert(P[i], K, dilute)
    return out


@njit(cache=True, error_model="numpy")
def node_state(m, y, alpha, K, dilute):
    """Per node, for the momentum integral ηZ(η) T = α m and T = e^y: rows
    (T, η, ∂η/∂y, κ_c, κ_c', χ, χ', Q = κ_c η T^{3/2}, ∂Q/∂y, S = (γ_c/η) T^{3/2}, ∂S/∂y)."""
    n = m.size
    out = np.empty((11, n))
    for i in range(n):
        T = math.exp(max(y[i], -700.0))      # a wild Newton trial must not divide by zero
        eta = _invert(alpha * m[i] / T, K, dilute)
        chi, dchi, pz, dpz, kap, dkap, s, ds = _terms(eta, K, dilute)
        eta_y = -pz / dpz if eta > 0.0 else 0.0
        T32 = T * math.sqrt(T)
        Q = kap * eta * T32
        S = s * T32
        out[0, i] = T
        out[1, i] = eta
        out[2, i] = eta_y
        out[3, i] = kap
        out[4, i] = dkap
        out[5, i] = chi
        out[6, i] = dchi
        out[7, i] = Q
        out[8, i] = (dkap * eta + kap) * eta_y * T32 + 1.5 * Q
        out[9, i] = S
        out[10, i] = ds * eta_y * T32 + 1.5 * S
    return out


@dataclass(frozen=True)
class ColumnClosure:
    """The scaled closure: ``collisional`` K of Eq. 7.7 (72 printed, 24 Enskog), or ``dilute``."""

    collisional: float = CONDUCTIVITY["printed"]
    dilute: bool = False

    def _rows(self, eta, i):
        eta = np.asarray(eta, dtype=float)
        t = closure_terms(np.ascontiguousarray(eta.ravel()), self.collisional, self.dilute)
        return t[i].reshape(eta.shape), t[i + 1].reshape(eta.shape)

    def chi(self, eta):
        """χ(η), χ'(η): Carnahan–Starling (Eq. 7.8), 1 in the dilute limit."""
        return self._rows(eta, 0)

    def reduced_pressure(self, eta):
        """η Z(η) = η(1 + 4ηχ) (Eq. 7.6 × πd³/6) and its η-derivative (η in the dilute limit)."""
        return self._rows(eta, 2)

    def conductivity(self, eta):
        """κ_c(η) of Eq. 7.7 and dκ_c/dη."""
        return self._rows(eta, 4)

    def dissipation_per_eta(self, eta):
        """γ_c/η = 72ηχ/π^{3/2} (Eq. 7.8 divided by η) and its η-derivative."""
        return self._rows(eta, 6)

    def packing(self, P):
        """η with η Z(η) = ``P`` (the equation of state inverted; η < 1 for Carnahan–Starling)."""
        P = np.asarray(P, dtype=float)
        return invert(np.ascontiguousarray(P.ravel()), self.collisional, self.dilute).reshape(P.shape)
