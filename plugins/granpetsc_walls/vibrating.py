"""Flat vibrating walls: the pressure their flux is taken with (the bed's weight, thesis Eq. 3.35,
or the local wall pressure) and their shared energy-integral form (Eq. 5.3), :class:`VibratingBaseWall`.

The thesis's steady model (SSM, §3.4) fixes the base pressure by the weight of the bed,

    P = N_g m g / (π R²)   [Pa]                                             (Eq. 3.35)

so that the base "supports the total number of grains N_g" (thesis line 542), while its side wall
(Eq. 3.36, "P(R, z) is the pressure, p, at the side wall calculated through Eq. 3.4", line 552)
and every wall of the time-dependent model (ch. 4, Eq. 4.1 with the local p) use the local
pressure. ``base_pressure`` chooses:

- ``weight``: Eq. 3.35 (needs the cell radius and the grains: N_g, m; g = standard gravity);
- ``local``: the wall pressure p the model extrapolates to the wall (2nd order);
- ``auto`` (the default): ``weight`` for the base (``boundary == "base"``) of a steady scene (a
  static frame: a forcing without a period, e.g. ``none`` with the wall's ``rms_velocity``), else
  ``local`` (side walls, lids, the shaking-frame time-dependent model, and a wall built without
  knowing its boundary or cell).

When they differ: in a laterally uniform steady column whose lid carries no load the two agree to
the discretisation error (the base pressure is the weight, dp/dz = −ρ_p φ g). They differ when
something else carries part of the weight or the bed is not uniform: a lid the bed presses on
(the PEPT column, configs/pept_steady.yaml with a slip side wall, under a 16 d lid: T0* = 7.523
with the weight, 8.107 with the local pressure, weight plus the lid's load: 7.8 % apart,
tests/test_base_pressure_column.py), or a convection roll that piles grains at the side wall
(the local base pressure then varies with r; the weight is one number).
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc.constants import GRAVITY
from granpetsc.contracts import base_rms_velocity, forcing_traits
from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite
from granpetsc.parameters import restitution as restitution_value

BASE_PRESSURE_CHOICES = ("auto", "weight", "local")


def resolve_base_pressure(choice, *, grains, forcing, cell, boundary):
    """(mode, weight pressure [Pa] or None) for ``base_pressure`` = ``choice`` (see module doc)."""
    if choice not in BASE_PRESSURE_CHOICES:
        raise ParameterError("base_pressure", f"base_pressure must be one of "
                             f"{', '.join(BASE_PRESSURE_CHOICES)}, got {choice!r}")
    if choice == "auto":
        steady_base = boundary == "base" and forcing_traits(forcing).period is None
        choice = "weight" if steady_base and cell is not None and grains is not None else "local"
    if choice == "local":
        return "local", None
    if boundary not in (None, "base"):
        raise ParameterError("base_pressure", f"base_pressure: weight (Eq. 3.35) is the base's "
                             f"pressure; the {boundary} wall takes the local one (local or auto)")
    if cell is None or grains is None:
        raise ParameterError("base_pressure", "base_pressure: weight needs the cell radius and "
                             "the grains (N_g m g/(π R²), Eq. 3.35); granpetsc supplies them")
    return "weight", weight_pressure(grains, cell.radius)


def weight_pressure(grains, radius):
    """N_g m g/(π R²) [Pa], thesis Eq. 3.35."""
    return grains.count * grains.mass * GRAVITY / (math.pi * radius ** 2)


def wall_pressure(mode, weight, p):
    """The pressure [Pa] a flux law uses: ``p`` (local) or the weight broadcast like ``p``, except
    where p is 0 or NaN (no gas at the wall), which stay (p = 0: no flux)."""
    p = np.asarray(p, dtype=float)
    if mode == "local":
        return p
    return np.where(p > 0.0, weight, p)


# ------------------------------------------------------------------ vibrating-base walls
#: 4√(2π): J = P I_e/(4√(2π) θ^{3/2}), the pressure form of the thesis's Eq. 5.3.
ENERGY_INTEGRAL_FACTOR = 4.0 * math.sqrt(2.0 * math.pi)


class VibratingBaseWall:
    """What the flat vibrating walls (Richman Eq. 3.34, Warr–Huntley Eq. 5.3, Kumaran Eq. 5.4)
    share: the particle–wall restitution e_w, the wall's rms velocity V [m/s] (``rms_velocity``,
    else the forcing's; V² is the mean-square normal velocity of the wall, V_b* = V/√(g d)), the
    pressure P (``base_pressure``, above), no-slip, and the flux in energy-integral form

        J = P I_e / (4√(2π) θ^{3/2})   [W/m²],   I_e* = I_e/(g d)²,   T* = θ/(g d),

    which is the thesis's Eq. 5.3 (line 936), J_b = 3 m η G/(d³ (2π)^{3/2}) (m/T)^{1/2} I_e, with
    T = m θ the energy temperature, η the packing fraction φ, "G" the pair distribution χ (the
    thesis's Eq. 3.5 names χ G; η G read as φ χ, not φ²χ, else a dilute gas would get no flux),
    and its 3 m φ χ/d³ = (π/2) ρ_p φ χ written through the kinetic wall pressure P = ρ_p φ χ θ,
    which P here replaces (the weight, or the closure's wall pressure: that is ρ_p φ θ too in the
    dilute limit; in a dense gas Jenkins–Richman's p = ρ_p φ θ[1 + 2(1 + e)φχ] is larger). The three
    walls then differ only in I_e (Fig. 5.15). Subclasses give :meth:`energy_integral` (I_e
    [m⁴/s⁴] of θ [m²/s²]).
    """

    velocity_condition = "no_slip"
    label = "vibrating"

    def __init__(self, grains, forcing=None, *, restitution, rms_velocity=None,
                 base_pressure="auto", cell=None, boundary=None):
        self.grains = grains
        self.forcing = forcing
        self.restitution = restitution_value(restitution, symbol="e_w")
        traits = forcing_traits(forcing)
        #: V(t) of a carrier-averaged forcing (None: the constant rms_velocity)
        self._velocity_at = None
        #: F, the fraction of the flux a carrier-averaged forcing gives (thesis §5.6)
        self.flux_factor = 1.0
        if rms_velocity is None:
            rms_velocity = traits.rms_velocity
            if not rms_velocity:
                raise ParameterError("rms_velocity", f"the {self.label} wall needs the rms "
                                     "velocity of the wall: give rms_velocity [m/s] (0 for a "
                                     "static wall) or a vibrating forcing")
            if traits.carrier_averaged:
                self._velocity_at = base_rms_velocity(forcing)
                self.flux_factor = traits.flux_factor
        elif rms_velocity != 0:
            if traits.carrier_averaged:
                raise ParameterError("rms_velocity", f"the forcing {traits.name} is "
                                     "carrier-averaged and sets this wall's rms velocity and flux "
                                     "factor: drop the wall's rms_velocity (or give 0 for a static "
                                     "wall)")
            rms_velocity = positive_finite("rms_velocity", rms_velocity, "rms wall velocity in m/s")
        self.rms_velocity = float(rms_velocity)
        self.base_pressure, self.weight_pressure = resolve_base_pressure(
            base_pressure, grains=grains, forcing=forcing, cell=cell, boundary=boundary)

    def __repr__(self):
        return (f"{type(self).__name__}(restitution={self.restitution!r}, "
                f"rms_velocity={self.rms_velocity!r}, base_pressure={self.base_pressure!r})")

    def _inputs(self, phi, theta, p):
        """(θ, P) broadcast against φ (read-only views where a shape differs): P the pressure the
        flux is taken with (``base_pressure``)."""
        theta, p = np.asarray(theta, dtype=float), np.asarray(p, dtype=float)
        if not np.shape(phi) == theta.shape == p.shape:
            shape = np.broadcast_shapes(np.shape(phi), theta.shape, p.shape)
            theta, p = np.broadcast_to(theta, shape), np.broadcast_to(p, shape)
        return theta, wall_pressure(self.base_pressure, self.weight_pressure, p)

    def velocity_at(self, t):
        """The wall's rms velocity V [m/s] at time t [s] (a scalar): the carrier-averaged
        forcing's V(t), else ``rms_velocity``."""
        return self.rms_velocity if self._velocity_at is None else float(self._velocity_at(t))

    def energy_integral(self, theta, rms_velocity=None):
        """I_e [m⁴/s⁴] of θ [m²/s²] at rms wall velocity V [m/s] (default ``rms_velocity``)."""
        raise NotImplementedError

    def heat_flux(self, phi, theta, p, t):
        """Energy flux into the gas [W/m²], J = F P I_e(V(t))/(4√(2π) θ^{3/2}); θ [m²/s²], p [Pa]
        the local wall pressure (``base_pressure: weight`` takes Eq. 3.35's instead), F the flux
        factor (1 unless a carrier-averaged forcing sets it). No gas (P = 0): 0."""
        theta, pressure = self._inputs(phi, theta, p)
        with np.errstate(divide="ignore", invalid="ignore"):
            flux = (self.flux_factor * pressure * self.energy_integral(theta, self.velocity_at(t))
                    / (ENERGY_INTEGRAL_FACTOR * theta ** 1.5))
        return np.where(pressure == 0.0, 0.0, flux)
