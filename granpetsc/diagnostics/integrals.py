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

INTEGRALS = ("grains", "energy", "input_rate", "wall_loss_rate", "dissipation_rate",
             "base_flux_in", "base_phi", "base_theta")


def local_integrals(disc, t, X):
    """Rank-local contributions to the domain integrals of state ``X`` at scaled time ``t``."""
    g = disc.grid
    T = disc.terms(t, X)
    vol = g.cell_volumes()
    phi, theta = T["phi"], T["theta"]
    u, v = T["u"], T["v"]
    east_vol = 2.0 * math.pi * g.r_east[1:-1] * g.dr * g.dz
    z = g.z_centre[1:-1, None]
    a = disc.frame_acceleration(t)
    base_area = 2.0 * math.pi * g.r_centre[1:-1] * g.dr
    side_area = 2.0 * math.pi * g.radius * g.dz
    flux = T["wall_flux"]
    areas = {"base": base_area, "lid": base_area, "side": side_area}
    gained = lost = 0.0  # wall energy flux into / out of the gas, split face by face
    for name, f in flux.items():
        gained += float(np.sum(np.maximum(f, 0.0) * areas[name]))
        lost -= float(np.sum(np.minimum(f, 0.0) * areas[name]))
    base_in = base_phi = base_theta = 0.0
    if "base" in flux:
        base_in = float(np.sum(flux["base"] * base_area))
        base_phi = float(np.sum(T["base_phi"] * base_area))
        base_theta = float(np.sum(T["base_theta"] * base_area))
    return np.array([
        np.sum(phi * vol) / (math.pi / 6.0),
        np.sum(0.5 * T["phi_east"] * u ** 2 * east_vol)
        + np.sum((0.5 * T["phi_north"] * v ** 2 + 1.5 * phi * theta + phi * z) * vol),
        -a * np.sum(T["phi_north"] * v * vol) + gained,
        lost,
        np.sum(T["dissipation"] * vol),
        base_in, base_phi, base_theta,
    ])


def integrals(disc, t, X):
    """Global domain integrals as a dict (keys :data:`INTEGRALS`); identical on every rank.

    ``base_flux_in``, ``base_phi`` and ``base_theta`` are area-weighted sums over the base; divide
    by the base area π R² for radial averages.
    """
    comm = disc.grid.comm.tompi4py()
    values = comm.allreduce(local_integrals(disc, t, X))
    return dict(zip(INTEGRALS, (float(x) for x in values)))
