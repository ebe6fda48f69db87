"""Amplitude-modulated base vibration (thesis ch. 6, §6.2): a sine carrier whose amplitude follows a
slow square or sine envelope.

z_b(t) = a_hi A(t) cos(ω_c t), ω_c = 2π f_c, with the envelope A(t) ∈ [ratio, 1] periodic in the
modulation period 1/f_m.  The derivatives are exact (product rule on the smooth envelope):
z_b' = a_hi (A' cos − A ω_c sin), z_b'' = a_hi (A'' cos − 2A' ω_c sin − A ω_c² cos).
``period`` is the modulation period 1/f_m (phase averaging over the slow cycle, as thesis
Fig. 6.17); ``periods`` = (1/f_m, 1/f_c) are the drive's lines for the kinetic-energy phase lag
(thesis Table 6.1).  Same forcing contract as ``granpetsc_forcing.sine``.

``onset_cycles`` n ≥ 0 (default 0) holds the envelope at the low level until the modulation
starts, the first rise ending at t = n/f_m: the start-up that lets a bed settle at the low level
first (the thesis's likely protocol, §6.2). The rise starts where the shape leaves the low level
(the square's ramp half a rise time, the sine half a cycle before t = n/f_m), so z_b stays smooth.
"""

import functools
import math

import numpy as np

from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite, unit_fraction
from granpetsc_forcing.sine import G_STANDARD, carrier_amplitude

#: Midpoints per modulation period for the cycle means of A² and (dA/dt)² (rms velocity).
_RMS_QUADRATURE_POINTS = 1 << 16


class _ModulatedSine:
    """Shared carrier × envelope algebra; subclasses define ``_shape(s)`` → (H, dH/ds, d²H/ds²) of
    the unit envelope H ∈ [0, 1] over the modulation phase s = f_m t (A = ratio + (1 − ratio) H)."""

    #: modulation phase before s = 0 at which the shape H leaves 0 (the rise's start)
    _rise_start = 0.5

    def __init__(self, frequency, modulation_frequency, ratio=0.5, amplitude=None, acceleration=None,
                 velocity=None, onset_cycles=0):
        self.frequency = positive_finite("frequency", frequency, "carrier frequency f_c, Hz")
        self.modulation_frequency = positive_finite(
            "modulation_frequency", modulation_frequency, "envelope frequency f_m, Hz")
        if self.modulation_frequency > 0.5 * self.frequency:
            raise ParameterError(
                "modulation_frequency",
                f"modulation_frequency must be at most half the carrier frequency "
                f"({0.5 * self.frequency:g} Hz) for an amplitude modulation, got "
                f"{self.modulation_frequency:g} Hz")
        self.ratio = unit_fraction("ratio", ratio, "low/high amplitude ratio", open_low=False,
                                   open_high=False)
        if isinstance(onset_cycles, bool) or not isinstance(onset_cycles, int) or onset_cycles < 0:
            raise ParameterError("onset_cycles", f"onset_cycles must be a whole number >= 0 "
                                 f"(modulation cycles at the low level first), got {onset_cycles!r}")
        self.onset_cycles = onset_cycles
        self.omega = 2.0 * math.pi * self.frequency
        #: Carrier amplitude at the high level, a_hi [m].
        self.amplitude = carrier_amplitude(self.omega, amplitude, acceleration, velocity)
        self.period = 1.0 / self.modulation_frequency
        self.periods = (self.period, 1.0 / self.frequency)
        #: Peak carrier velocity at the high level a_hi ω_c [m/s].
        self.peak_velocity = self.amplitude * self.omega
        #: Peak carrier acceleration at the high level a_hi ω_c² [m/s²].
        self.peak_acceleration = self.amplitude * self.omega**2
        #: Γ = a_hi ω_c²/g (dimensionless).
        self.gamma = self.peak_acceleration / G_STANDARD

    @functools.cached_property
    def rms_velocity(self):
        """rms base velocity over a modulation cycle, carrier-averaged (f_c ≫ f_m):
        a_hi √((ω_c² ⟨A²⟩ + ⟨(dA/dt)²⟩)/2) [m/s], the cycle rms of
        :meth:`carrier_rms_velocity`."""
        s = (np.arange(_RMS_QUADRATURE_POINTS) + 0.5) / _RMS_QUADRATURE_POINTS
        return math.sqrt(float(np.mean(self._carrier_mean_square(*self._envelope(s)[:2]))))

    def _carrier_mean_square(self, a, da):
        """a_hi² (ω_c² A² + (dA/dt)²)/2 [m²/s²] from A and dA/ds."""
        rate = da * self.modulation_frequency
        return 0.5 * self.amplitude**2 * (self.omega**2 * a * a + rate * rate)

    def carrier_rms_velocity(self, t):
        """rms base velocity over the carrier period about t [s] (f_c ≫ f_m):
        a_hi √((ω_c² A(t)² + A'(t)²)/2) [m/s]."""
        a, da, _ = self._envelope_at(np.asarray(t, dtype=float))
        return np.sqrt(self._carrier_mean_square(a, da))

    def _envelope(self, s):
        """A, dA/ds, d²A/ds² at modulation phase s (the periodic shape, no onset)."""
        h, dh, d2h = self._shape(s)
        span = 1.0 - self.ratio
        return self.ratio + span * h, span * dh, span * d2h

    def _envelope_at(self, t):
        """A, dA/ds, d²A/ds² at times t [s], held at the low level before the onset."""
        s = self.modulation_frequency * t
        a, da, d2a = self._envelope(s)
        if self.onset_cycles:
            held = s < self.onset_cycles - self._rise_start
            a, da, d2a = (np.where(held, v, x) for v, x in ((self.ratio, a), (0.0, da), (0.0, d2a)))
        return a, da, d2a

    def envelope(self, t):
        """The amplitude factor A(t) ∈ [ratio, 1] (dimensionless)."""
        return self._envelope_at(np.asarray(t, dtype=float))[0]

    def _parts(self, t):
        """A, dA/dt [1/s], d²A/dt² [1/s²], cos ω_c t, sin ω_c t at times t [s]."""
        t = np.asarray(t, dtype=float)
        fm = self.modulation_frequency
        a, da, d2a = self._envelope_at(t)
        phase = self.omega * t
        return a, da * fm, d2a * fm * fm, np.cos(phase), np.sin(phase)

    def position(self, t):
        """z_b = a_hi A cos(ω_c t) [m]."""
        a, _, _, c, _ = self._parts(t)
        return self.amplitude * a * c

    def velocity(self, t):
        """z_b' = a_hi (A' cos ω_c t − A ω_c sin ω_c t) [m/s]."""
        a, da, _, c, s = self._parts(t)
        return self.amplitude * (da * c - a * self.omega * s)

    def acceleration(self, t):
        """z_b'' = a_hi (A'' cos − 2A' ω_c sin − A ω_c² cos) [m/s²]."""
        a, da, d2a, c, s = self._parts(t)
        w = self.omega
        return self.amplitude * ((d2a - a * w * w) * c - 2.0 * da * w * s)


class SquareAMForcing(_ModulatedSine):
    """Square-wave amplitude modulation (thesis §6.2a, Fig. 6.1: DC20/DC40 at 20 Hz, low = 50 %).

    ``frequency`` f_c [Hz]; ``modulation_frequency`` f_m [Hz] ≤ f_c/2; ``duty`` ∈ (0, 1): the
    fraction of the modulation cycle at the high level, starting at t = 0 (between half-level
    crossings); ``ratio`` ∈ [0, 1]: low/high amplitude (default 0.5); ``rise_time`` [s]: each switch
    is a raised-sine ramp of this length so z_b stays smooth (default one carrier period; at most
    min(duty, 1 − duty)/f_m); exactly one of ``amplitude`` a_hi [m], ``acceleration`` [g] or
    ``velocity`` a_hi ω_c [m/s] of the high level; ``onset_cycles`` (module docstring).
    """

    name = "square_am"

    def __init__(self, frequency, modulation_frequency, duty, ratio=0.5, rise_time=None,
                 amplitude=None, acceleration=None, velocity=None, onset_cycles=0):
        super().__init__(frequency, modulation_frequency, ratio, amplitude, acceleration, velocity,
                         onset_cycles)
        self.duty = unit_fraction("duty", duty, "fraction of the cycle at the high level",
                                  open_low=True, open_high=True)
        if rise_time is None:
            rise_time = 1.0 / self.frequency
        self.rise_time = positive_finite("rise_time", rise_time, "s, length of each switch")
        self._width = self.rise_time * self.modulation_frequency
        longest = min(self.duty, 1.0 - self.duty)
        if self._width > longest:
            raise ParameterError(
                "rise_time",
                f"rise_time must be at most min(duty, 1 - duty)/modulation_frequency = "
                f"{longest / self.modulation_frequency:g} s, got {self.rise_time:g} s")
        self._rise_start = 0.5 * self._width

    def __repr__(self):
        return (f"SquareAMForcing(frequency={self.frequency!r}, modulation_frequency="
                f"{self.modulation_frequency!r}, duty={self.duty!r}, ratio={self.ratio!r}, "
                f"rise_time={self.rise_time!r}, amplitude={self.amplitude!r}, "
                f"onset_cycles={self.onset_cycles!r})")

    def _shape(self, s):
        """H = 1 on the high part [w/2, duty − w/2] of each cycle, 0 on the low part, raised-sine
        ramps of width w = rise_time f_m centred on s = 0 (up) and s = duty (down)."""
        s = np.mod(s, 1.0)
        w = self._width
        up = s - np.round(s)
        down = s - self.duty
        in_up = np.abs(up) < 0.5 * w
        in_down = np.abs(down) < 0.5 * w
        u = np.where(in_up, up, down) * (math.pi / w)
        sign = np.where(in_up, 1.0, -1.0)
        ramp = in_up | in_down
        high = (s >= 0.5 * w) & (s <= self.duty - 0.5 * w)
        h = np.where(ramp, 0.5 * (1.0 + sign * np.sin(u)), np.where(high, 1.0, 0.0))
        dh = np.where(ramp, sign * (0.5 * math.pi / w) * np.cos(u), 0.0)
        d2h = np.where(ramp, -sign * 0.5 * (math.pi / w) ** 2 * np.sin(u), 0.0)
        return h, dh, d2h


class SineAMForcing(_ModulatedSine):
    """Sine-wave amplitude modulation (thesis §6.2b, Fig. 6.2: 40 Hz, maximum 0.37 m/s).

    A(t) = ratio + (1 − ratio)(1 + cos 2π f_m t)/2: the high level at t = 0, the low level
    ``ratio`` (default 0.5; the thesis does not give it) half a modulation cycle later.
    ``frequency`` f_c, ``modulation_frequency`` f_m [Hz] ≤ f_c/2 and exactly one of ``amplitude``
    a_hi [m], ``acceleration`` [g] or ``velocity`` a_hi ω_c [m/s] of the high level;
    ``onset_cycles`` (module docstring).
    """

    name = "sine_am"

    def __repr__(self):
        return (f"SineAMForcing(frequency={self.frequency!r}, modulation_frequency="
                f"{self.modulation_frequency!r}, ratio={self.ratio!r}, amplitude={self.amplitude!r}, "
                f"onset_cycles={self.onset_cycles!r})")

    @staticmethod
    def _shape(s):
        """H = (1 + cos 2πs)/2."""
        arg = 2.0 * math.pi * np.asarray(s, dtype=float)
        return 0.5 * (1.0 + np.cos(arg)), -math.pi * np.sin(arg), -2.0 * math.pi**2 * np.cos(arg)
