"""Richman's flat vibrating wall, thesis Eq. 3.34 (base) and 3.36 (side wall); Richman (1993)."""

import math

import numpy as np

from granpetsc.contracts import forcing_traits
from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite
from granpetsc.parameters import restitution as restitution_value

_SQRT_2_OVER_PI = math.sqrt(2.0 / math.pi)


class RichmanWall:
    """Steady energy flux from a flat wall vibrating with mean-square velocity V² (Eq. 3.34):

        J = (2/π)^{1/2} p [2V²/(θ + V²)^{1/2} − (1 − e_w)(θ + V²)^{1/2}]   [W/m²], into the gas,

    with p the wall pressure [Pa] and θ the wall temperature [m²/s²]. It stands for a drive much
    faster than the bed (the thesis's steady models, ch. 3 and 5): the wall itself is static in the
    model. V is ``rms_velocity`` [m/s] if given, else the forcing's rms base velocity (then run the
    scene with the static-frame forcing ``none`` and give ``rms_velocity``); V = 0 is a static
    dissipative wall (identical to Jenkins–Louge, Eq. 4.1). No-slip.
    """

    name = "richman"
    velocity_condition = "no_slip"

    def __init__(self, grains, forcing=None, *, restitution, rms_velocity=None):
        self.grains = grains
        self.forcing = forcing
        self.restitution = restitution_value(restitution, symbol="e_w")
        if rms_velocity is None:
            rms_velocity = forcing_traits(forcing).rms_velocity
            if not rms_velocity:
                raise ParameterError("rms_velocity", "the Richman wall needs the rms velocity of "
                                     "the wall: give rms_velocity [m/s] (0 for a static wall) or "
                                     "a vibrating forcing")
        elif rms_velocity != 0:
            rms_velocity = positive_finite("rms_velocity", rms_velocity, "rms wall velocity in m/s")
        self.rms_velocity = float(rms_velocity)

    def __repr__(self):
        return f"RichmanWall(restitution={self.restitution!r}, rms_velocity={self.rms_velocity!r})"

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²] (Eq. 3.34); θ [m²/s²], p [Pa]."""
        phi, theta, p = np.broadcast_arrays(
            np.asarray(phi, dtype=float), np.asarray(theta, dtype=float), np.asarray(p, dtype=float))
        v2 = self.rms_velocity ** 2
        s = np.sqrt(theta + v2)
        return _SQRT_2_OVER_PI * p * (2.0 * v2 / s - (1.0 - self.restitution) * s)
