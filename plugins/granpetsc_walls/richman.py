"""Richman's flat vibrating wall, thesis Eq. 3.34 (base) and 3.36 (side wall); Richman (1993)."""

import math

import numpy as np
from numba import njit

from granpetsc_walls.vibrating import VibratingBaseWall

_SQRT_2_OVER_PI = math.sqrt(2.0 / math.pi)


@njit(cache=True, error_model="numpy")
def _flux(theta, pressure, v2, dissipation, factor, out):
    """Eq. 3.34 per point of flat θ [m²/s²] and wall pressure P [Pa]:
    J = factor P [2V²/s − (1 − e_w)s], s = (θ + V²)^{1/2}; ``dissipation`` = 1 − e_w."""
    for k in range(theta.size):
        s = np.sqrt(theta[k] + v2)
        out[k] = factor * pressure[k] * (2.0 * v2 / s - dissipation * s)


class RichmanWall(VibratingBaseWall):
    """Steady energy flux from a flat wall vibrating with mean-square velocity V² (Eq. 3.34):

        J = (2/π)^{1/2} P [2V²/(θ + V²)^{1/2} − (1 − e_w)(θ + V²)^{1/2}]   [W/m²], into the gas,

    with P the wall pressure [Pa] and θ the wall temperature [m²/s²]. It stands for a drive much
    faster than the bed (the thesis's steady models, ch. 3 and 5): the wall itself is static in the
    model. V is ``rms_velocity`` [m/s] if given, else the forcing's rms base velocity (then run the
    scene with the static-frame forcing ``none`` and give ``rms_velocity``); V = 0 is a static
    dissipative wall (identical to Jenkins–Louge, Eq. 4.1). No-slip. Under a carrier-averaged
    forcing (:mod:`granpetsc_forcing.frequency_flux`) V = V(t) follows the drive's envelope and J
    is multiplied by the forcing's flux factor F(f) (thesis §5.6); ``rms_velocity`` is then not
    given.

    ``base_pressure`` (``auto`` | ``weight`` | ``local``, :mod:`granpetsc_walls.vibrating`): P is
    the bed's weight N_g m g/(π R²) (``weight``, the thesis's SSM base, Eq. 3.35) or the local
    extrapolated wall pressure p (``local``: Eq. 3.36's side wall, the time-dependent model);
    ``auto`` (default) is ``weight`` on the base of a steady scene (forcing without a period) and
    ``local`` elsewhere. ``cell`` and ``boundary`` are supplied by granpetsc, not scene parameters.

    In the energy-integral form J = P I_e/(4√(2π) θ^{3/2}) of Fig. 5.15 (Eq. 5.3, see
    :class:`~granpetsc_walls.vibrating.VibratingBaseWall`) this wall is
    I_e = 8 θ^{3/2}[2V²/s − (1 − e_w)s], s = (θ + V²)^{1/2} (:meth:`energy_integral`).
    """

    name = "richman"
    label = "Richman"

    def energy_integral(self, theta, rms_velocity=None):
        """I_e [m⁴/s⁴] of Eq. 3.34 in the form J = P I_e/(4√(2π) θ^{3/2}); θ [m²/s²], V [m/s]
        (default ``rms_velocity``)."""
        theta = np.asarray(theta, dtype=float)
        v2 = (self.rms_velocity if rms_velocity is None else rms_velocity) ** 2
        s = np.sqrt(theta + v2)
        return 8.0 * theta ** 1.5 * (2.0 * v2 / s - (1.0 - self.restitution) * s)

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²] (Eq. 3.34) times the flux factor F; θ [m²/s²], p [Pa]
        the local wall pressure (with ``base_pressure: weight`` the flux takes Eq. 3.35's weight
        instead, where p > 0); V = V(t) of a carrier-averaged forcing, else ``rms_velocity``."""
        theta, pressure = self._inputs(phi, theta, p)
        out = np.empty(theta.shape)
        _flux(np.ascontiguousarray(theta).reshape(-1), np.ascontiguousarray(pressure).reshape(-1),
              self.velocity_at(t) ** 2, 1.0 - self.restitution,
              self.flux_factor * _SQRT_2_OVER_PI, out.reshape(-1))
        return out
