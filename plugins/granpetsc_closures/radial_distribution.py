"""Radial distribution functions at contact, χ = g0(φ), with analytic dχ/dφ.

Each function takes the packing fraction φ (dimensionless, numpy array of any shape or scalar) and
returns ``(chi, dchi_dphi)`` as float arrays of the same shape.  Implements closures.md §3 (thesis
Eq. 3.5).  No state guarding here: values past the singularity are returned as ``inf`` and the core
is expected to reject such states.
"""

import numpy as np
from numba import njit

from granpetsc.constants import RANDOM_CLOSE_PACKING

#: Packing fraction where the thesis switches from Carnahan–Starling to Torquato (Eq. 3.5).
PHI_FREEZE = 0.49
#: Random close packing, where the Torquato branch diverges.
PHI_RCP = RANDOM_CLOSE_PACKING


def _cs(phi):
    """Carnahan–Starling χ = (2 − φ)/(2(1 − φ)³) and dχ/dφ = (5 − 2φ)/(2(1 − φ)⁴)."""
    inv = 1.0 / (1.0 - phi)
    half_inv3 = 0.5 * inv * inv * inv   # products, not **3: numpy's pow is slow on small arrays
    chi = (2.0 - phi) * half_inv3
    dchi = (5.0 - 2.0 * phi) * half_inv3 * inv
    return chi, dchi


#: χ_CS(0.49) = 5.69162..., computed exactly so the Torquato branch is continuous at 0.49.
CHI_FREEZE = float(_cs(PHI_FREEZE)[0])

_cs_compiled = njit(cache=True, error_model="numpy")(_cs)


@njit(cache=True, error_model="numpy")
def fill_g0(phi, torquato, chi, dchi):
    """χ and dχ/dφ of the flat array ``phi`` into ``chi``, ``dchi``: Carnahan–Starling (``inf``
    for φ ≥ 1), with ``torquato`` the Torquato branch from 0.49 (``inf`` for φ ≥ 0.64). NaN stays
    NaN."""
    for k in range(phi.size):
        x = phi[k]
        if torquato and x >= PHI_FREEZE:
            gap = PHI_RCP - x
            if gap > 0.0:
                chi[k] = CHI_FREEZE * (PHI_RCP - PHI_FREEZE) / gap
                dchi[k] = chi[k] / gap
            else:
                chi[k] = dchi[k] = np.inf
        elif x >= 1.0:
            chi[k] = dchi[k] = np.inf
        else:
            chi[k], dchi[k] = _cs_compiled(x)


def _g0(phi, torquato):
    phi = np.asarray(phi, dtype=float)
    flat = np.ascontiguousarray(phi).reshape(-1)
    chi, dchi = np.empty(flat.shape), np.empty(flat.shape)
    fill_g0(flat, torquato, chi, dchi)
    return chi.reshape(phi.shape), dchi.reshape(phi.shape)


def carnahan_starling(phi):
    """Carnahan–Starling g0 (closures.md §3): χ = (2 − φ)/(2(1 − φ)³).

    Returns ``(chi, dchi_dphi)``; ``inf`` for φ ≥ 1.
    """
    return _g0(phi, False)


def carnahan_starling_torquato(phi):
    """Thesis Eq. 3.5 (closures.md §3): Carnahan–Starling for φ < 0.49, Torquato above.

    χ = χ_CS(0.49)(0.64 − 0.49)/(0.64 − φ) for 0.49 ≤ φ < 0.64, dχ/dφ = χ/(0.64 − φ);
    χ is continuous at 0.49, dχ/dφ jumps there (29.7 → 37.9).  Returns ``(chi, dchi_dphi)``;
    both are ``inf`` for φ ≥ 0.64.
    """
    return _g0(phi, True)


#: The built-in g0: name (the closures' ``g0=`` parameter), function, whether it has the
#: Torquato branch (:func:`fill_g0`'s ``torquato``).
_BUILT_IN = (("carnahan_starling", carnahan_starling, False),
             ("carnahan_starling_torquato", carnahan_starling_torquato, True))
#: Name → g0 function, the names accepted by the closures' ``g0=`` parameter.
RADIAL_DISTRIBUTIONS = {name: function for name, function, _ in _BUILT_IN}
#: Name → whether the built-in g0 has the Torquato branch.
TORQUATO_BRANCH = {name: torquato for name, _, torquato in _BUILT_IN}
