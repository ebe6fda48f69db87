"""Table 7-1's scaling limits, fitted on the scaled column (thesis §7.4, §7.9).

Each :data:`LIMITS` row sweeps one parameter (N* or Fr, the other fixed or N*/Fr fixed) deep in
one regime and fits the power-law exponent of one output; ``expected`` is Table 7-1's (or §7.9's)
prediction.  ``model_agrees`` records what this model does: False where the column departs from
the table, with the reason in ``note``.  :func:`fit_limits` returns the fitted rows.

Table 7-1 as extracted (thesis.txt lines 1266–1276) lost its layout; read with §7.4 and §7.9 it
says, for N* << 1: T0* ~ Fr/N* (§7.9a: T0 ~ V²/(N*(1−e²)) in physical units), T0/T∞ ~ 1,
T*' ~ N*²; for N* >> 1: T0* ~ Fr, T0/T∞ ~ N*, η0 and η_max ~ N*/Fr, T*' ~ N*, z*_max ~ Fr/N*.
T*' is read as the base temperature gradient |dT*/dz*|_0 (Eq. 7.15).
"""

from __future__ import annotations

import numpy as np

from .model import figures
from .solver import ColumnProblem, solve

_SMALL_N = np.geomspace(0.003, 0.03, 5)
_SMALL_FR = np.geomspace(1.0, 100.0, 5)
_LARGE_N = np.geomspace(10.0, 20.0, 4)
_LARGE_FR = np.geomspace(1e4, 2e4, 4)

#: One row per checked limit: regime, quantity (a :func:`figures` key), what Table 7-1 says,
#: the swept parameter and its values, what is held (``Fr``, ``N_star`` or ``ratio`` = N*/Fr),
#: the expected exponent, and whether this model reproduces it.
LIMITS = [
    dict(regime="N* << 1", quantity="base_gradient_star", table="T*' ~ N*^2", vary="N_star",
         values=_SMALL_N, hold={"Fr": 4.0}, expected=2.0, model_agrees=True),
    dict(regime="N* << 1", quantity="base_gradient_star", table="T*' ~ N*^2 (no Fr)", vary="Fr",
         values=_SMALL_FR, hold={"N_star": 0.01}, expected=0.0, model_agrees=True),
    dict(regime="N* << 1", quantity="T0_star", table="T0* ~ Fr/N*", vary="N_star",
         values=_SMALL_N, hold={"Fr": 4.0}, expected=-1.0, model_agrees=True),
    dict(regime="N* << 1", quantity="T0_star", table="T0* ~ Fr/N*", vary="Fr",
         values=_SMALL_FR, hold={"N_star": 0.01}, expected=1.0, model_agrees=True),
    dict(regime="N* << 1", quantity="T0_over_Tinf", table="T0/Tinf ~ 1", vary="N_star",
         values=_SMALL_N, hold={"Fr": 4.0}, expected=0.0, model_agrees=True),
    dict(regime="N* << 1", quantity="phi_max", table="(not in the table)", vary="N_star",
         values=_SMALL_N, hold={"Fr": 4.0}, expected=2.0, model_agrees=True,
         note="the maximum sits on the base: phi_max = phi0 = alpha M / (Z T0) ~ N*^2/Fr"),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="phi0", table="eta0 ~ N*/Fr", vary="Fr",
         values=_LARGE_FR, hold={"N_star": 10.0}, expected=-1.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="phi0", table="eta0 ~ N*/Fr", vary="N_star",
         values=_LARGE_N, hold={"ratio": 1e-3}, expected=0.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="base_gradient_star", table="T*' ~ N*",
         vary="N_star", values=_LARGE_N, hold={"ratio": 1e-3}, expected=1.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="base_gradient_star", table="T*' ~ N* (no Fr)",
         vary="Fr", values=_LARGE_FR, hold={"N_star": 10.0}, expected=0.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="T0_star", table="T0* ~ Fr", vary="Fr",
         values=_LARGE_FR, hold={"N_star": 10.0}, expected=1.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="z_star_max", table="z*max ~ Fr/N*", vary="Fr",
         values=_LARGE_FR, hold={"N_star": 10.0}, expected=1.0, model_agrees=True, tolerance=0.15,
         note="approached as N*/Fr -> 0 (0.6 at N*/Fr = 1e-2, 0.9 at 1e-3)"),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="z_star_max", table="z*max ~ Fr/N*",
         vary="N_star", values=_LARGE_N, hold={"ratio": 1e-3}, expected=0.0, model_agrees=True),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="phi_max", table="eta_max ~ N*/Fr", vary="Fr",
         values=_LARGE_FR, hold={"N_star": 10.0}, expected=-1.0, model_agrees=False,
         note="the cold top packs into a Carnahan-Starling block (phi_max > 0.6) that Fr hardly "
              "moves"),
    dict(regime="N* >> 1, N*/Fr -> 0", quantity="T0_over_Tinf", table="T0/Tinf ~ N*",
         vary="N_star", values=_LARGE_N, hold={"ratio": 1e-3}, expected=1.0, model_agrees=False,
         note="grows exponentially with N* (dilute limit: T0/Tinf = I0(lambda M)^2), local "
              "exponent > 3"),
]


def exponent(x, y) -> float:
    """Least-squares slope of ln y against ln x."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def sweep_figures(pairs, a=5.31, gravity="physical", closure=None):
    """:func:`figures` of the column at each (N*, Fr) in ``pairs``; each solve starts from the
    previous one (a sweep neighbour)."""
    out, prev = [], None
    for n, fr in pairs:
        kw = {"closure": closure} if closure is not None else {}
        prev = solve(ColumnProblem(float(n), float(fr), a, gravity=gravity, **kw), initial=prev)
        out.append(figures(prev))
    return out


def limit_pairs(row):
    """(N*, Fr) pairs of a :data:`LIMITS` row."""
    hold = row["hold"]
    if row["vary"] == "N_star":
        if "ratio" in hold:
            return [(n, n / hold["ratio"]) for n in row["values"]]
        return [(n, hold["Fr"]) for n in row["values"]]
    return [(hold["N_star"], f) for f in row["values"]]


def fit_limit(row, **kw) -> dict:
    """One :data:`LIMITS` row with the fitted ``exponent`` and whether it is within tolerance."""
    figs = sweep_figures(limit_pairs(row), **kw)
    y = np.array([f[row["quantity"]] for f in figs])
    fitted = exponent(row["values"], y)
    tol = row.get("tolerance", 0.05)
    return {**{k: v for k, v in row.items() if k != "values"}, "values": list(map(float, row["values"])),
            "exponent": fitted, "within_tolerance": abs(fitted - row["expected"]) <= tol,
            "tolerance": tol}


def fit_limits(**kw) -> list:
    """Every :data:`LIMITS` row fitted (keyword arguments as :func:`sweep_figures`)."""
    return [fit_limit(row, **kw) for row in LIMITS]
