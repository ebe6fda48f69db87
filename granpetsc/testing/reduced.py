"""Reduced (dimensionless) form of a closure's public coefficients, for comparing with tables.

closures.md §1 and §5.12: p* = p/(ρθ), η* = η/η0, λ* = λ_b/η0, κ* = κ/κ0, μ* = φμ_φ/(θκ0),
ζ0* = ζ0/ν0, with η0 = (5√π/96)ρ_p d√θ, κ0 = (15/4)η0, ν0 = (96/5)(φ/d)√(θ/π).
"""

import math

import numpy as np


def reduced_coefficients(closure, phi, theta):
    """The reduced coefficients of ``closure.coefficients(phi, theta)`` (θ in m²/s²).

    Uses the closure's ``diameter`` [m] and ``particle_density`` [kg/m³]. Keys: p, eta, lambda,
    kappa, mu, zeta0, zeta_U, chi.
    """
    d, rho_p = closure.diameter, closure.particle_density
    k = closure.coefficients(phi, theta)
    rho = rho_p * phi
    eta0 = (5.0 * math.sqrt(math.pi) / 96.0) * rho_p * d * np.sqrt(theta)
    kappa0 = 15.0 / 4.0 * eta0
    nu0 = (96.0 / 5.0) * (phi / d) * np.sqrt(theta / math.pi)
    return {
        "p": k["p"] / (rho * theta),
        "eta": k["eta"] / eta0,
        "lambda": k["lambda_b"] / eta0,
        "kappa": k["kappa"] / kappa0,
        "mu": phi * k["mu_phi"] / (theta * kappa0),
        "zeta0": k["zeta0"] / nu0,
        "zeta_U": k["zeta_U"],
        "chi": k["chi"],
    }
