"""Adiabatic (elastic) wall: no heat flux through the wall."""

import numpy as np

from granpetsc.parameters import velocity_condition


class AdiabaticWall:
    """Zero normal heat flux, J = 0 [W/m²] (thesis: the lid, J(r, L) = 0).

    Velocity condition no-slip by default; ``slip=True`` gives a free-slip (stress-free) wall.
    """

    name = "adiabatic"
    #: the core calls no heat_flux (granpetsc.contracts.WallPlugin)
    zero_heat_flux = True

    def __init__(self, grains, forcing=None, *, slip=False):
        self.velocity_condition = velocity_condition(slip)
        self.grains = grains
        self.forcing = forcing
        self.slip = bool(slip)

    def __repr__(self):
        return f"AdiabaticWall(slip={self.slip!r})"

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²]: identically 0, shaped like the broadcast inputs."""
        return np.zeros(np.broadcast(phi, theta, p).shape)
