"""Static dissipative wall of Jenkins & Louge (1997), thesis Eq. 4.1 (base) and 4.2 (side wall)."""

import math

import numpy as np

from granpetsc.parameters import restitution as restitution_value
from granpetsc.parameters import velocity_condition

# (π/6)^{1/2} (2/π): constant factor of Eq. 4.1/4.2.
_JL_FACTOR = math.sqrt(math.pi / 6.0) * (2.0 / math.pi)


class JenkinsLougeWall:
    """Static, flat, dissipative wall (thesis Eq. 4.1/4.2), no-slip by default.

    Heat flux into the gas J = −p (3θ)^{1/2} (π/6)^{1/2} (2/π)(1 − e_w)  [W/m²], with p [Pa] and θ
    [m²/s²] the wall values (θ is the thesis's T, temperature per unit mass).  J ≤ 0: the wall only
    removes energy.  Parameters: ``restitution`` e_w, 0 < e_w ≤ 1 (particle–wall); ``slip``
    (default false: no-slip, the thesis's base, line 642): true makes the wall exert no tangential
    stress, as the smooth side wall of the hard-sphere MD, whose impacts reverse only the normal
    velocity (a no-slip side wall in the shaking frame shears the gas at the drive frequency).
    """

    name = "jenkins_louge"

    def __init__(self, grains, forcing=None, *, restitution, slip=False):
        e = restitution_value(restitution, symbol="e_w")
        self.velocity_condition = velocity_condition(slip)
        self.slip = bool(slip)
        self.grains = grains
        self.forcing = forcing
        self.restitution = e
        #: J = −coefficient · p √θ
        self.coefficient = math.sqrt(3.0) * _JL_FACTOR * (1.0 - e)

    def __repr__(self):
        return f"JenkinsLougeWall(restitution={self.restitution!r}, slip={self.slip!r})"

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²], thesis Eq. 4.1/4.2: J = −p(3θ)^{1/2}(π/6)^{1/2}(2/π)(1 − e_w).

        ``phi`` (unused), ``theta`` [m²/s²] and ``p`` [Pa] are broadcast numpy arrays; ``t`` [s] unused.
        """
        phi, theta, p = np.broadcast_arrays(
            np.asarray(phi, dtype=float), np.asarray(theta, dtype=float), np.asarray(p, dtype=float)
        )
        return -self.coefficient * p * np.sqrt(theta)
