"""Adiabatic (elastic) wall: no heat flux through the wall."""

import numpy as np

from granpetsc.errors import ParameterError


class AdiabaticWall:
    """Zero normal heat flux, J = 0 [W/m²] (thesis: the lid, J(r, L) = 0).

    Velocity condition no-slip by default; ``slip=True`` gives a free-slip (stress-free) wall.
    """

    name = "adiabatic"

    def __init__(self, grains, forcing=None, *, slip=False):
        if not isinstance(slip, (bool, np.bool_)):
            raise ParameterError("slip", f"slip must be true or false, got {slip!r}")
        self.grains = grains
        self.forcing = forcing
        self.slip = bool(slip)
        self.velocity_condition = "slip" if self.slip else "no_slip"

    def __repr__(self):
        return f"AdiabaticWall(slip={self.slip!r})"

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²]: identically 0, shaped like the broadcast inputs."""
        shape = np.broadcast_shapes(np.shape(phi), np.shape(theta), np.shape(p))
        return np.zeros(shape)
