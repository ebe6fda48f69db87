"""Domain integrals of one state: grain count (thesis Eq. 4.3) and the energy budget (DESIGN §6).

All in scaled units (d, g, ρ_p): energy in ρ_p g d⁴, rates in ρ_p g d⁴ / √(d/g). The total energy
E = ∫[½φ|u|² + (3/2)φθ + φz] dV changes as dE/dt = P_in − P_wall − ∫Γ dV. The input P_in is the
work of the shaking-frame force, −a(t)∫φv dV (a = z_b''/g), plus the wall energy fluxes J into the
gas where they are positive (a vibrating wall such as Richman's); P_wall collects where they are
negative (dissipative walls). Kinetic energy and the frame power are summed over the velocity
faces (face volumes 2πr_face Δr Δz), the discrete counterparts of the momentum equation's inertia
and body force.
"""

import math

import numpy as np
from numba import njit

INTEGRALS = ("grains", "energy", "input_rate", "wall_loss_rate", "dissipation_rate",
             "base_flux_in", "base_phi", "base_theta", "kinetic_energy")


@njit(cache=True)
def _volume_integrals(phi, theta, u, v, phi_east, phi_north, dissipation, r_centre, r_east, z_centre,
                      dr, dz, a, out):
    """out[0:5] += N, E, −a∫φv dV, 0, ∫Γ dV and out[8] += K over the owned cells (r, z arrays
    padded by one).

    N = ∫φ dV/(π/6); E = K + ∫φz dV, K = ∫½φ_east u² dV_east + ∫(½φ_north v² + (3/2)φθ) dV the
    kinetic energy (mean flow and fluctuations, the DEM's total kinetic energy), with the
    annulus volumes dV = 2π r Δr Δz of the cells and of their east faces.
    """
    ny, nx = phi.shape
    ring = 2.0 * math.pi * dr * dz
    grains = kinetic = potential = frame = gamma = 0.0
    for j in range(ny):
        z = z_centre[j + 1]
        for i in range(nx):
            vol = ring * r_centre[i + 1]
            east_vol = ring * r_east[i + 1]
            grains += phi[j, i] * vol
            kinetic += 0.5 * phi_east[j, i] * u[j, i] ** 2 * east_vol
            kinetic += (0.5 * phi_north[j, i] * v[j, i] ** 2 + 1.5 * phi[j, i] * theta[j, i]) * vol
            potential += phi[j, i] * z * vol
            frame += phi_north[j, i] * v[j, i] * vol
            gamma += dissipation[j, i] * vol
    out[0] += grains / (math.pi / 6.0)
    out[1] += kinetic + potential
    out[2] += -a * frame
    out[4] += gamma
    out[8] += kinetic


@njit(cache=True)
def _flux_integrals(flux, area, out):
    """out[2] += ∫max(J, 0) dA (input), out[3] += −∫min(J, 0) dA (wall loss); returns ∫J dA."""
    total = 0.0
    for k in range(flux.shape[0]):
        f = flux[k] * area[k]
        total += f
        if f > 0.0:
            out[2] += f
        else:
            out[3] -= f
    return total


@njit(cache=True)
def _area_sum(values, area):
    total = 0.0
    for k in range(values.shape[0]):
        total += values[k] * area[k]
    return total


def local_integrals(disc, t, X):
    """Rank-local contributions to the domain integrals of state ``X`` at scaled time ``t``."""
    g = disc.grid
    T = disc.terms(t, X)
    out = np.zeros(len(INTEGRALS))
    _volume_integrals(T["phi"], T["theta"], T["u"], T["v"], T["phi_east"], T["phi_north"],
                      T["dissipation"], g.r_centre, g.r_east, g.z_centre, g.dr, g.dz,
                      disc.frame_acceleration(t), out)
    base_area = 2.0 * math.pi * g.r_centre[1:-1] * g.dr
    areas = {"base": base_area, "lid": base_area,
             "side": np.full(g.ny, 2.0 * math.pi * g.radius * g.dz)}
    for name, flux in T["wall_flux"].items():   # wall energy flux into / out of the gas
        total = _flux_integrals(np.ascontiguousarray(flux, dtype=float), areas[name], out)
        if name == "base":
            out[5] = total
            out[6] = _area_sum(np.ascontiguousarray(T["base_phi"]), base_area)
            out[7] = _area_sum(np.ascontiguousarray(T["base_theta"]), base_area)
    return out


def integrals(disc, t, X):
    """Global domain integrals as a dict (keys :data:`INTEGRALS`); identical on every rank.

    ``base_flux_in``, ``base_phi`` and ``base_theta`` are area-weighted sums over the base; divide
    by the base area π R² for radial averages.
    """
    comm = disc.grid.comm.tompi4py()
    values = np.empty(len(INTEGRALS))
    comm.Allreduce(local_integrals(disc, t, X), values)
    return dict(zip(INTEGRALS, (float(x) for x in values)))
