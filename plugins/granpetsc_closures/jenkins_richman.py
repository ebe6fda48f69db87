"""Jenkins–Richman (1985) constitutive relations, thesis Eq. 3.4–3.9 (closures.md §4).

Near-elastic kinetic theory of dense smooth inelastic spheres.  θ is the granular temperature per unit
mass (m²/s², the thesis's T); G = φχ with χ = g0(φ) from :mod:`granpetsc_closures.radial_distribution`.
No Dufour-like term (μ_φ = 0) and no first-order cooling (ζ_U = 0).
"""

import math

import numpy as np
from numba import njit

from .base import KineticClosure

_SQRT_PI = math.sqrt(math.pi)


@njit(cache=True, error_model="numpy")
def _coefficients(phi, theta, chi, e, d, rho_p, out):
    """p, η, λ_b, κ, ζ0 (rows of ``out``) of flat φ, θ, χ: thesis Eq. 3.4–3.9, with ρ = ρ_p φ,
    G = φχ (see :meth:`JenkinsRichman.coefficients`)."""
    c_lambda = 8.0 * d / (3.0 * _SQRT_PI)
    c_zeta = 8.0 * (1.0 - e * e) / (d * _SQRT_PI)
    a_eta, a_kappa = 0.8 * (1.0 + 12.0 / math.pi), 1.2 * (1.0 + 32.0 / (9.0 * math.pi))
    for k in range(phi.size):
        G = phi[k] * chi[k]
        rho = rho_p * phi[k]
        sqrt_theta = np.sqrt(theta[k])
        rho_sqrt_theta = rho * sqrt_theta
        pref = (d * _SQRT_PI) * rho_sqrt_theta
        dpref = (rho_p * d * _SQRT_PI) * sqrt_theta / chi[k]   # ρ/G = ρ_p/χ: finite as φ → 0
        out[0, k] = rho * theta[k] * (1.0 + 2.0 * (1.0 + e) * G)
        out[1, k] = dpref * (5.0 / 96.0) + pref * (1.0 / 6.0) * (1.0 + a_eta * G)
        out[2, k] = c_lambda * rho_sqrt_theta * G
        out[3, k] = dpref * (75.0 / 384.0) + pref * (15.0 / 16.0) * (1.0 + a_kappa * G)
        out[4, k] = c_zeta * G * sqrt_theta      # ζ0 = Γ/((3/2)ρθ) = 8(1 − e²) G √θ/(d√π)


#: rows of :func:`_coefficients`' output and χ after them (:meth:`JenkinsRichman.coefficients`)
_COEFFICIENT_KEYS = ("p", "eta", "lambda_b", "kappa", "zeta0", "chi")
#: rows of :func:`_derivatives`
_DERIVATIVE_KEYS = ("dp_dphi", "dp_dtheta", "dlambda_b_dphi", "dlambda_b_dtheta", "deta_dphi",
                    "deta_dtheta", "dkappa_dphi", "dkappa_dtheta", "dzeta0_dphi", "dzeta0_dtheta")


@njit(cache=True, error_model="numpy")
def _derivatives(phi, theta, chi, dchi, e, d, rho_p, out):
    """∂/∂φ and ∂/∂θ of p, λ_b, η, κ, ζ0 (rows of ``out`` in :data:`_DERIVATIVE_KEYS` order) of
    flat φ, θ, χ, dχ/dφ: the derivatives of Eq. 3.4–3.9 (see
    :meth:`JenkinsRichman.derivatives`)."""
    a_eta, a_kappa = 0.8 * (1.0 + 12.0 / math.pi), 1.2 * (1.0 + 32.0 / (9.0 * math.pi))
    for k in range(phi.size):
        G = phi[k] * chi[k]
        dG = chi[k] + phi[k] * dchi[k]
        sqrt_theta = np.sqrt(theta[k])
        rho = rho_p * phi[k]
        c = d * _SQRT_PI * sqrt_theta
        dilute = rho_p * c / chi[k]            # ρ_p d√π√θ/χ: the dilute terms of η and κ
        d_dilute = -dilute * dchi[k] / chi[k]
        c_lambda = (8.0 * d / (3.0 * _SQRT_PI)) * sqrt_theta
        c_zeta = (8.0 * (1.0 - e * e) / (d * _SQRT_PI)) * sqrt_theta
        eta_dense, kappa_dense = 1.0 + a_eta * G, 1.0 + a_kappa * G
        half_over_theta = 0.5 / theta[k]
        pressure_factor = 1.0 + 2.0 * (1.0 + e) * G
        out[0, k] = rho_p * theta[k] * pressure_factor + rho * theta[k] * 2.0 * (1.0 + e) * dG
        out[1, k] = rho * pressure_factor
        out[2, k] = c_lambda * (rho_p * G + rho * dG)
        out[3, k] = c_lambda * rho * G * half_over_theta
        out[4, k] = d_dilute * (5.0 / 96.0) + (c / 6.0) * (rho_p * eta_dense + rho * a_eta * dG)
        out[5, k] = (dilute * (5.0 / 96.0) + (c / 6.0) * rho * eta_dense) * half_over_theta
        out[6, k] = (d_dilute * (75.0 / 384.0)
                     + (15.0 * c / 16.0) * (rho_p * kappa_dense + rho * a_kappa * dG))
        out[7, k] = ((dilute * (75.0 / 384.0) + (15.0 * c / 16.0) * rho * kappa_dense)
                     * half_over_theta)
        out[8, k] = c_zeta * dG
        out[9, k] = c_zeta * G * half_over_theta


class JenkinsRichman(KineticClosure):
    """Jenkins–Richman closure (thesis Eq. 3.4–3.9, closures.md §4).

    Parameters as :class:`KineticClosure`: ``restitution``, ``diameter`` [m],
    ``particle_density`` [kg/m³] and ``g0``.
    """

    name = "jenkins_richman"
    #: Terms that are identically zero for this closure; the core may skip them.
    zero_terms = frozenset({"mu_phi", "zeta_U"})

    def coefficients(self, phi, theta):
        """Transport coefficients at packing fraction φ and temperature θ [m²/s²].

        φ and θ are broadcast against each other; every returned array has the broadcast shape.
        Keys (closures.md §4, thesis Eq. 3.4–3.9), ρ = ρ_p φ, G = φχ:

        - ``p``        [Pa]      p = ρθ[1 + 2(1+e)G]                                   (Eq. 3.4)
        - ``lambda_b`` [Pa s]    λ_b = (8/(3√π)) ρ d G √θ                               (Eq. 3.6)
        - ``eta``      [Pa s]    η = (ρd√(πθ)/6)[5/(16G) + 1 + (4/5)(1 + 12/π)G]        (Eq. 3.7)
        - ``kappa``    [kg/(m s)] κ = (15ρd√(πθ)/16)[5/(24G) + 1 + (6/5)(1 + 32/(9π))G]  (Eq. 3.8),
          for q = −κ∇θ − μ_φ∇φ
        - ``zeta0``    [1/s]     ζ0 = Γ/((3/2)ρθ), Γ = 12(1−e²)ρGθ^{3/2}/(d√π)          (Eq. 3.9)
        - ``mu_phi``   [kg m/s³] 0;  ``zeta_U`` [-] 0;  ``chi`` [-] g0(φ)
        """
        phi, theta = np.asarray(phi, dtype=float), np.asarray(theta, dtype=float)
        if phi.shape != theta.shape:
            phi, theta = np.broadcast_arrays(phi, theta)
        values = np.empty((len(_COEFFICIENT_KEYS) + 1,) + phi.shape)   # and dχ/dφ, not returned
        flat = values.reshape(len(values), -1)
        phi_flat = np.ascontiguousarray(phi).reshape(-1)
        self.chi_into(phi_flat, flat[-2], flat[-1])
        _coefficients(phi_flat, np.ascontiguousarray(theta).reshape(-1), flat[-2],
                      self.restitution, self.diameter, self.particle_density, flat)
        out = dict(zip(_COEFFICIENT_KEYS, values))
        if phi.ndim == 0:  # 0-d arrays, never numpy scalars
            out = {k: np.array(v, dtype=float) for k, v in out.items()}
        zeros = np.zeros(phi.shape)
        out["mu_phi"] = zeros
        out["zeta_U"] = zeros
        return out

    def derivatives(self, phi, theta):
        """Exact ∂/∂φ and ∂/∂θ [SI per unit φ, per m²/s²] of p, λ_b, η, κ, ζ0 (Eq. 3.4–3.9), keys
        ``d<key>_dphi`` and ``d<key>_dtheta``; with G = φχ, G' = χ + φ dχ/dφ. Every coefficient
        but p is ∝ √θ (∂/∂θ = value/(2θ)); p ∝ θ."""
        phi, theta = np.asarray(phi, dtype=float), np.asarray(theta, dtype=float)
        if phi.shape != theta.shape:
            phi, theta = np.broadcast_arrays(phi, theta)
        phi_flat = np.ascontiguousarray(phi).reshape(-1)
        chi = np.empty((2, phi_flat.size))
        self.chi_into(phi_flat, chi[0], chi[1])
        values = np.empty((len(_DERIVATIVE_KEYS),) + phi.shape)
        _derivatives(phi_flat, np.ascontiguousarray(theta).reshape(-1), chi[0], chi[1],
                     self.restitution, self.diameter, self.particle_density,
                     values.reshape(len(_DERIVATIVE_KEYS), -1))
        out = dict(zip(_DERIVATIVE_KEYS, values))
        if phi.ndim == 0:
            out = {key: np.array(value, dtype=float) for key, value in out.items()}
        return out

    def reduced(self, phi):
        """Reduced coefficients (closures.md §1 definitions, §4 reduced forms), functions of φ only.

        Keys: ``p_star`` = p/(ρθ) = 1 + 2(1+e)φχ; ``eta_star`` = η/η0 = 1/χ + 3.2φ + (64/25)(1+12/π)φ²χ;
        ``lambda_star`` = λ_b/η0 = (256/(5π))φ²χ; ``kappa_star`` = κ/κ0 = 1/χ + 4.8φ
        + (144/25)(1 + 32/(9π))φ²χ; ``mu_star`` = φμ_φ/(θκ0) = 0; ``zeta0_star`` = ζ0/ν0 = (5/12)(1−e²)χ;
        ``zeta_U`` = 0; ``chi``.  η0 = (5√π/96)ρ_p d√θ, κ0 = (15/4)η0, ν0 = (96/5)(φ/d)√(θ/π).
        """
        phi = np.asarray(phi, dtype=float)
        e = self.restitution
        chi, _ = self.chi(phi)
        chi = np.array(np.broadcast_to(chi, phi.shape), dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            f2 = phi * phi * chi
            out = {
                "p_star": 1.0 + 2.0 * (1.0 + e) * phi * chi,
                "eta_star": 1.0 / chi + 3.2 * phi + (64.0 / 25.0) * (1.0 + 12.0 / math.pi) * f2,
                "lambda_star": (256.0 / (5.0 * math.pi)) * f2,
                "kappa_star": 1.0 / chi
                + 4.8 * phi
                + (144.0 / 25.0) * (1.0 + 32.0 / (9.0 * math.pi)) * f2,
                "mu_star": np.zeros(phi.shape),
                "zeta0_star": (5.0 / 12.0) * (1.0 - e * e) * chi,
                "zeta_U": np.zeros(phi.shape),
                "chi": chi,
            }
        return {k: np.array(v, dtype=float) for k, v in out.items()}
