"""The dilute (Boltzmann) limit of kinetic theory as a granpetsc closure.

Every coefficient is the φ → 0 limit of the dense closures with χ = 1 and no collisional transfer
(granpetsc's closures.md §1, §4): θ is the granular temperature per unit mass [m²/s²], ρ = ρ_p φ,

- p = ρθ                                     (ideal gas)
- η = η0 = (5√π/96) ρ_p d √θ                 (dilute shear viscosity)
- κ = κ0 = (15/4) η0                         (dilute conductivity, q = −κ∇θ)
- λ_b = 0, μ_φ = 0, ζ_U = 0                  (declared in ``zero_terms``: the core skips them)
- ζ0 = (5/12)(1 − e²) ν0, ν0 = (96/5)(φ/d)√(θ/π)   (Haff's dilute inelastic cooling rate)

It implements the whole closure contract: the constructor takes ``restitution``, ``diameter`` and
``particle_density`` (granpetsc passes them from the scene's ``grains``) plus any keyword parameters of
its own (settable as ``closure: {model: example_dilute, ...}``); ``coefficients(phi, theta)`` returns
the seven coefficient arrays with the broadcast shape of its inputs; ``zero_terms`` names the keys that
are identically zero; the optional ``derivatives(phi, theta)`` gives ``d<key>_dphi`` and
``d<key>_dtheta`` (checked by the conformance kit against finite differences).

Being dilute it has no excluded volume: nothing stops the pressure-free packing from exceeding close
packing, so use it for dilute (strongly driven) beds and as a template, not for dense ones.
"""

import math

import numpy as np

from granpetsc.errors import ParameterError

_SQRT_PI = math.sqrt(math.pi)


def _positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(name, f"{name} must be a finite number > 0, got {value!r}")
    return value


class DiluteBoltzmann:
    """Dilute Boltzmann-limit closure (module docstring).  Parameters in SI units, 0 < e ≤ 1."""

    name = "example_dilute"
    zero_terms = frozenset({"lambda_b", "mu_phi", "zeta_U"})

    def __init__(self, restitution, diameter, particle_density):
        e = _positive("restitution", restitution)
        if e > 1.0:
            raise ParameterError("restitution", f"restitution must satisfy 0 < e <= 1, got {restitution!r}")
        self.restitution = e
        self.diameter = _positive("diameter", diameter)
        self.particle_density = _positive("particle_density", particle_density)

    def __repr__(self):
        return (f"DiluteBoltzmann(restitution={self.restitution!r}, diameter={self.diameter!r}, "
                f"particle_density={self.particle_density!r})")

    def coefficients(self, phi, theta):
        """Coefficients in SI units; ``phi`` and ``theta`` [m²/s²] broadcast against each other."""
        phi, theta = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(theta, dtype=float))
        rho_p, d, e = self.particle_density, self.diameter, self.restitution
        sqrt_theta = np.sqrt(theta)
        eta0 = (5.0 * _SQRT_PI / 96.0) * rho_p * d * sqrt_theta
        nu0 = (96.0 / 5.0) * (phi / d) * sqrt_theta / _SQRT_PI
        zero = np.zeros(phi.shape)
        return {
            "p": rho_p * phi * theta,
            "eta": eta0,
            "lambda_b": zero,
            "kappa": 3.75 * eta0,
            "mu_phi": zero.copy(),
            "zeta0": (5.0 / 12.0) * (1.0 - e * e) * nu0,
            "zeta_U": zero.copy(),
            "chi": np.ones(phi.shape),
        }

    def derivatives(self, phi, theta):
        """∂/∂φ and ∂/∂θ of the non-zero coefficients (keys ``d<key>_dphi``, ``d<key>_dtheta``)."""
        phi, theta = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(theta, dtype=float))
        k = self.coefficients(phi, theta)
        zero = np.zeros(phi.shape)
        return {
            "dp_dphi": self.particle_density * theta,
            "dp_dtheta": self.particle_density * phi,
            "deta_dphi": zero,
            "deta_dtheta": 0.5 * k["eta"] / theta,
            "dkappa_dphi": zero,
            "dkappa_dtheta": 0.5 * k["kappa"] / theta,
            "dzeta0_dphi": k["zeta0"] / phi,
            "dzeta0_dtheta": 0.5 * k["zeta0"] / theta,
        }
