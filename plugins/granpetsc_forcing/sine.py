"""Sinusoidal base vibration (thesis §4.2) and the static base.

Forcing contract: ``position(t)``, ``velocity(t)``, ``acceleration(t)`` give the base motion z_b(t)
in the lab frame [m, m/s, m/s²], vectorised over numpy ``t`` [s]; attributes ``period`` [s]
(fundamental, None without drive), ``periods`` (tuple of s), ``rms_velocity`` [m/s],
``peak_acceleration`` [m/s²].  The shaking-frame body force is −z_b''(t) ẑ (closures.md §2).
"""

import math

import numpy as np

from granpetsc.constants import GRAVITY
from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite

#: Standard gravity used to convert a dimensionless acceleration Γ to m/s².
G_STANDARD = GRAVITY


def carrier_amplitude(omega, amplitude=None, acceleration=None, velocity=None):
    """a0 [m] from exactly one of ``amplitude`` a0 [m], ``acceleration`` Γ = a0ω²/g [units of g]
    or ``velocity`` a0ω [m/s, peak]; ω [rad/s] is the angular frequency of the vibration."""
    given = {
        k: v
        for k, v in (("amplitude", amplitude), ("acceleration", acceleration), ("velocity", velocity))
        if v is not None
    }
    if len(given) != 1:
        which = ", ".join(given) if given else "none"
        raise ParameterError(
            "amplitude",
            "give exactly one of amplitude [m], acceleration [units of g] or velocity [m/s]; "
            f"got {which}",
        )
    (key, value), = given.items()
    units = {"amplitude": "m", "acceleration": "units of g", "velocity": "m/s, peak a0*omega"}
    value = positive_finite(key, value, units[key])
    if key == "amplitude":
        return value
    if key == "acceleration":
        return value * G_STANDARD / omega**2
    return value / omega


class SineForcing:
    """z_b(t) = a0 cos(ωt), ω = 2πf (thesis §4.2: shaking-frame force +a0ω² cos ωt ẑ).

    ``frequency`` f [Hz] > 0 and exactly one of ``amplitude`` a0 [m], ``acceleration`` Γ = a0ω²/g
    (peak acceleration in units of g = 9.81 m/s²) or ``velocity`` a0ω (peak base velocity, m/s).
    """

    name = "sine"

    def __init__(self, frequency, amplitude=None, acceleration=None, velocity=None):
        self.frequency = positive_finite("frequency", frequency, "Hz")
        self.omega = 2.0 * math.pi * self.frequency
        a0 = carrier_amplitude(self.omega, amplitude, acceleration, velocity)
        #: Amplitude a0 [m].
        self.amplitude = a0
        self.period = 1.0 / self.frequency
        self.periods = (self.period,)
        #: Peak velocity a0ω [m/s].
        self.peak_velocity = a0 * self.omega
        #: rms base velocity a0ω/√2 [m/s].
        self.rms_velocity = self.peak_velocity / math.sqrt(2.0)
        #: Peak acceleration a0ω² [m/s²].
        self.peak_acceleration = a0 * self.omega**2
        #: Γ = a0ω²/g (dimensionless).
        self.gamma = self.peak_acceleration / G_STANDARD

    def __repr__(self):
        return f"SineForcing(frequency={self.frequency!r}, amplitude={self.amplitude!r})"

    def position(self, t):
        """z_b = a0 cos(ωt) [m]."""
        return self.amplitude * np.cos(self.omega * np.asarray(t, dtype=float))

    def velocity(self, t):
        """dz_b/dt = −a0ω sin(ωt) [m/s]."""
        return -self.peak_velocity * np.sin(self.omega * np.asarray(t, dtype=float))

    def acceleration(self, t):
        """d²z_b/dt² = −a0ω² cos(ωt) [m/s²]."""
        return -self.peak_acceleration * np.cos(self.omega * np.asarray(t, dtype=float))


class StaticFrame:
    """A base that does not move, z_b ≡ 0: a static cell, or a drive whose carrier is averaged
    out (:mod:`granpetsc_forcing.frequency_flux`)."""

    def position(self, t):
        """z_b = 0 [m]."""
        return np.zeros(np.shape(t))

    def velocity(self, t):
        """dz_b/dt = 0 [m/s]."""
        return np.zeros(np.shape(t))

    def acceleration(self, t):
        """d²z_b/dt² = 0 [m/s²]."""
        return np.zeros(np.shape(t))


class NoForcing(StaticFrame):
    """Static base: z_b ≡ 0, no period."""

    name = "none"
    period = None
    periods = ()
    amplitude = 0.0
    rms_velocity = 0.0
    peak_velocity = 0.0
    peak_acceleration = 0.0

    def __repr__(self):
        return "NoForcing()"
