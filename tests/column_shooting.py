"""The steady, laterally uniform column of the r–z equations as a 1-D boundary-value problem, solved
by shooting (scipy): the reference the grid-convergence test of the ``base_pressure`` wall compares
``granpetsc run`` against.

With no flow (v = 0, a slip adiabatic side wall) the steady equations (closures.md §2) reduce to

    dp/dz = −ρ_p φ g,   d/dz(κ dθ/dz) = Γ,   q = −κ dθ/dz,

with the base flux q(0) = J(θ0, P) of the base wall (P the weight, Eq. 3.35, or p(φ0, θ0)), no flux
at the lid, q(H) = 0, and the grain count ∫_0^H φ dz = N_g d³/(6R²). Written for φ, θ, q and the
cumulative ∫φ dz, with dφ/dz = (−ρ_p φ g − ∂p/∂θ θ')/(∂p/∂φ), integrated by DOP853 from the base;
(ln θ0, ln φ0) are found by a Newton-type root (hybr) on (q(H)/q(0), ∫φ dz/column − 1).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

from granpetsc.constants import GRAVITY


def solve_column(closure, wall, *, count, diameter, radius, height, pressure, guess):
    """The column's solution (``solve_ivp`` result with dense output; y = φ, θ, q, ∫φ dz) for base
    pressure ``pressure`` = "weight" or "local"; ``guess`` = (θ0 [m²/s²], φ0)."""
    d, g = diameter, GRAVITY
    rho_p = closure.particle_density
    weight = count * rho_p * math.pi * d ** 3 / 6.0 * g / (math.pi * radius ** 2)
    column = count * d ** 3 / (6.0 * radius ** 2)

    def rhs(z, y):
        phi, theta, q, _ = y
        c, dc = closure.coefficients(phi, theta), closure.derivatives(phi, theta)
        dtheta = -q / float(c["kappa"])
        gamma = 1.5 * rho_p * phi * theta * float(c["zeta0"])
        dphi = (-rho_p * phi * g - float(dc["dp_dtheta"]) * dtheta) / float(dc["dp_dphi"])
        return [dphi, dtheta, -gamma, phi]

    def shoot(x, dense=False):
        theta0, phi0 = np.exp(x)
        p0 = weight if pressure == "weight" else float(closure.coefficients(phi0, theta0)["p"])
        flux = float(wall.heat_flux(phi0, theta0, p0, 0.0))
        sol = solve_ivp(rhs, (0.0, height), [phi0, theta0, flux, 0.0], method="DOP853",
                        rtol=1e-11, atol=1e-14, dense_output=dense)
        end = sol.y[:, -1]
        return [end[2] / flux, end[3] / column - 1.0], sol

    with np.errstate(invalid="ignore"):
        found = root(lambda x: shoot(x)[0], np.log(guess), method="hybr", options={"xtol": 1e-13})
        residual, sol = shoot(found.x, dense=True)
    assert found.success and np.max(np.abs(residual)) < 1e-9, (found.message, residual)
    return sol
