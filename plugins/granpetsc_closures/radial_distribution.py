"""Radial distribution functions at contact, χ = g0(φ), with analytic dχ/dφ.

Each function takes the packing fraction φ (dimensionless, numpy array of any shape or scalar) and
returns ``(chi, dchi_dphi)`` as float arrays of the same shape.  Implements closures.md §3 (thesis
Eq. 3.5).  No state guarding here: values past the singularity are returned as ``inf`` and the core
is expected to reject such states.
"""

import numpy as np

#: Packing fraction where the thesis switches from Carnahan–Starling to Torquato (Eq. 3.5).
PHI_FREEZE = 0.49
#: Random close packing, where the Torquato branch diverges.
PHI_RCP = 0.64


def _cs(phi):
    """Carnahan–Starling χ = (2 − φ)/(2(1 − φ)³) and dχ/dφ = (5 − 2φ)/(2(1 − φ)⁴)."""
    inv = 1.0 / (1.0 - phi)
    half_inv3 = 0.5 * inv * inv * inv   # products, not **3: numpy's pow is slow on small arrays
    chi = (2.0 - phi) * half_inv3
    dchi = (5.0 - 2.0 * phi) * half_inv3 * inv
    return chi, dchi


#: χ_CS(0.49) = 5.69162..., computed exactly so the Torquato branch is continuous at 0.49.
CHI_FREEZE = float(_cs(PHI_FREEZE)[0])


def carnahan_starling(phi):
    """Carnahan–Starling g0 (closures.md §3): χ = (2 − φ)/(2(1 − φ)³).

    Returns ``(chi, dchi_dphi)``; ``inf`` for φ ≥ 1.
    """
    phi = np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        chi, dchi = _cs(phi)
    bad = phi >= 1.0
    if np.any(bad):
        chi = np.where(bad, np.inf, chi)
        dchi = np.where(bad, np.inf, dchi)
    return np.asarray(chi), np.asarray(dchi)


def carnahan_starling_torquato(phi):
    """Thesis Eq. 3.5 (closures.md §3): Carnahan–Starling for φ < 0.49, Torquato above.

    χ = χ_CS(0.49)(0.64 − 0.49)/(0.64 − φ) for 0.49 ≤ φ < 0.64, dχ/dφ = χ/(0.64 − φ);
    χ is continuous at 0.49, dχ/dφ jumps there (29.7 → 37.9).  Returns ``(chi, dchi_dphi)``;
    both are ``inf`` for φ ≥ 0.64.
    """
    phi = np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        chi, dchi = _cs(phi)
        dense = phi >= PHI_FREEZE
        if np.any(dense):  # the Torquato branch only where it applies
            gap = PHI_RCP - phi[dense]
            chi_t = np.where(gap > 0.0, CHI_FREEZE * (PHI_RCP - PHI_FREEZE) / gap, np.inf)
            chi = np.array(chi)
            dchi = np.array(dchi)
            chi[dense] = chi_t
            dchi[dense] = np.where(gap > 0.0, chi_t / gap, np.inf)
    return np.asarray(chi), np.asarray(dchi)


#: Name → g0 function, the names accepted by the closures' ``g0=`` parameter.
RADIAL_DISTRIBUTIONS = {
    "carnahan_starling": carnahan_starling,
    "carnahan_starling_torquato": carnahan_starling_torquato,
}
