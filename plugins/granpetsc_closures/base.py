"""What the kinetic-theory closures share: their parameters and the radial distribution g0."""

import math

import numpy as np

from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite
from granpetsc.parameters import restitution as check_restitution

from .radial_distribution import RADIAL_DISTRIBUTIONS, TORQUATO_BRANCH, fill_g0


class KineticClosure:
    """Base of the closures for smooth inelastic spheres of one size.

    Parameters (SI): ``restitution`` e, 0 < e ≤ 1; ``diameter`` d [m] > 0; ``particle_density``
    ρ_p [kg/m³] > 0; ``g0`` name of the radial distribution function (``"carnahan_starling"`` or
    ``"carnahan_starling_torquato"``, thesis Eq. 3.5, the default), or a callable
    ``phi -> (chi, dchi_dphi)``.
    """

    def __init__(self, restitution, diameter, particle_density, g0="carnahan_starling_torquato"):
        self.restitution = check_restitution(restitution)
        self.diameter = positive_finite("diameter", diameter, "particle diameter in m")
        self.particle_density = positive_finite("particle_density", particle_density,
                                                "solid density in kg/m^3")
        #: whether g0 is a built-in (compiled, warning-free, shaped like φ) or a user's callable
        self._g0_builtin = not callable(g0)
        if callable(g0):
            self.g0_name = getattr(g0, "__name__", repr(g0))
            self._g0 = g0
        elif isinstance(g0, str) and g0 in RADIAL_DISTRIBUTIONS:
            self.g0_name = g0
            self._g0 = RADIAL_DISTRIBUTIONS[g0]
        else:
            known = ", ".join(sorted(RADIAL_DISTRIBUTIONS))
            raise ParameterError("g0", f"unknown radial distribution function {g0!r}; known: {known}")
        #: Particle mass m = ρ_p π d³/6 [kg].
        self.mass = self.particle_density * math.pi * self.diameter**3 / 6.0

    def __repr__(self):
        return (
            f"{type(self).__name__}(restitution={self.restitution!r}, diameter={self.diameter!r}, "
            f"particle_density={self.particle_density!r}, g0={self.g0_name!r})"
        )

    def chi(self, phi):
        """Radial distribution at contact and its derivative, ``(chi, dchi_dphi)`` (thesis Eq. 3.5)."""
        return self._g0(np.asarray(phi, dtype=float))

    def chi_into(self, phi, chi, dchi):
        """:meth:`chi` of the flat float array ``phi`` written into the flat arrays ``chi`` and
        ``dchi`` (a built-in g0 in one compiled call)."""
        if self._g0_builtin:
            fill_g0(phi, TORQUATO_BRANCH[self.g0_name], chi, dchi)
        else:
            chi[...], dchi[...] = self.chi_shaped(phi)

    def chi_shaped(self, phi):
        """:meth:`chi` of a float array ``phi`` as two arrays of its shape; a user's numpy g0 is
        evaluated with its division warnings silenced (past the singularity it gives inf or
        NaN, which the core rejects), a built-in one needs neither."""
        if self._g0_builtin:
            return self._g0(phi)
        with np.errstate(divide="ignore", invalid="ignore"):
            chi, dchi = self._g0(phi)
        return np.broadcast_to(chi, phi.shape), np.broadcast_to(dchi, phi.shape)

