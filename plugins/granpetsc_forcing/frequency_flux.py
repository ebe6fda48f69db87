"""Carrier-averaged drives with a frequency-dependent base heat flux (thesis §5.6, ch. 6).

Above ~5 kHz the grain–base contact (~40 µs) lasts a sizeable part of the drive period and the
base gives the bed less than Richman's hard-sphere flux (thesis Fig. 5.16, line 948: "close to
[the hard-sphere value] until frequencies of the order of 5 kHz ... reduces to zero at around
~20 kHz"). These forcings average the carrier out: the cell's frame is static (z_b ≡ 0, no
body-force oscillation), and the drive enters through a vibrating base wall (Richman, Eq. 3.34)
whose rms velocity is the carrier's at time t, V(t), times the flux factor F(f_c) ≤ 1:

    J = F(f_c) · J_Richman(V(t))                                          [W/m²]

- ``frequency_flux``: a sine carrier, V = a0 ω/√2 constant: a steady scene (no period).
- ``square_am_averaged`` / ``sine_am_averaged``: the AM drives of :mod:`granpetsc_forcing.modulated`
  (thesis §6.2), V(t) = a_hi √((ω_c² A² + A'²)/2) following the envelope A(t); ``period`` and
  ``periods`` are the modulation's alone, so the time step is bounded by the modulation, not the
  carrier.

F(f) comes from exactly one of ``flux_table`` (a calibration table: the name of a table shipped
here, ``mustard_seeds``, or the path of a CSV in the format :func:`write_flux_table` writes),
``contact_time`` t_c [s] (the closed form :func:`closed_form_factor` in ω t_c, with ``collapse``
and ``plateau``) or ``flux_factor``
(a number, e.g. 1 for Richman's flux). Contract: the optional forcing attributes
``carrier_averaged``, ``rms_velocity_at(t)`` and ``flux_factor`` of :mod:`granpetsc.contracts`.
"""

from __future__ import annotations

import csv
import importlib.resources
import io
import math
import numbers
import os

import numpy as np

from granpetsc.errors import ParameterError
from granpetsc.parameters import positive_finite
from granpetsc_forcing.modulated import SineAMForcing, SquareAMForcing
from granpetsc_forcing.sine import SineForcing, StaticFrame

#: Tables shipped in granpetsc_forcing/data: name → file.
SHIPPED_TABLES = {"mustard_seeds": "flux_factor_mustard_seeds.csv"}
#: Columns of a flux-factor table (CSV, ``#`` comment lines first).
TABLE_COLUMNS = ("frequency_hz", "flux_factor", "flux_factor_sd", "seeds")
#: Collapse point x_c of the closed form (ω t_c at which F reaches 0), fitted with the plateau
#: F0 to the mustard-seed table at t_c = DEFAULT_CONTACT_TIME
#: (tests/test_frequency_flux.py::test_closed_form_fits_table).
DEFAULT_COLLAPSE = 5.19
#: The closed form's low-frequency factor F0 that fits the mustard-seed table with DEFAULT_COLLAPSE:
#: the DEM's base flux at 1–3 kHz is about 0.8 of Richman's at the DEM's own base temperature.
MUSTARD_SEED_PLATEAU = 0.815
#: Grain–base contact time of the mustard seeds [s], ~40 µs: the DEM's Kuwabara–Kono contact
#: (Table 5-2) lasts 40.8, 46.5, 59.9 µs at impact speeds 0.74, 0.37, 0.1 m/s
#: (``granpetsc dem-restitution --contact grain-base --speed V configs/dem_highfreq_11khz.yaml``).
DEFAULT_CONTACT_TIME = 4.0e-5


def closed_form_factor(omega_tc, collapse=DEFAULT_COLLAPSE, plateau=1.0):
    """F = F0 (1 − (ω t_c/x_c)²)² for ω t_c < x_c, else 0 (dimensionless): an empirical form in
    ω t_c with F → F0 (1 − 2(ω t_c/x_c)²) for short contacts and a smooth collapse at x_c; F0
    (``plateau``, default 1: Richman's flux) is the factor at low frequency. With t_c = 40 µs,
    x_c = 5.19 and F0 = 0.815 it follows the mustard-seed table to 0.038 in F (at 2 kHz; 0.41
    against 0.42 at 11.11 kHz, 0.18 against 0.19 at 15 kHz; tests/test_frequency_flux.py)."""
    x = np.asarray(omega_tc, dtype=float) / collapse
    return np.where(x < 1.0, plateau * (1.0 - x * x) ** 2, 0.0)


def read_flux_table(source):
    """(frequency [Hz], F) arrays of a flux-factor table: a shipped name or a CSV path."""
    if source in SHIPPED_TABLES:
        text = (importlib.resources.files("granpetsc_forcing") / "data"
                / SHIPPED_TABLES[source]).read_text()
        where = f"the shipped table {source!r}"
    else:
        if not isinstance(source, (str, os.PathLike)) or not os.path.isfile(source):
            raise ParameterError("flux_table", f"flux_table must be one of "
                                 f"{', '.join(SHIPPED_TABLES)} or the path of a CSV file "
                                 f"({', '.join(TABLE_COLUMNS[:2])} columns), got {source!r}")
        with open(source, encoding="utf-8") as f:
            text = f.read()
        where = f"flux_table {str(source)!r}"
    rows = list(csv.DictReader(line for line in io.StringIO(text) if not line.startswith("#")))
    try:
        freq = np.array([float(r["frequency_hz"]) for r in rows])
        factor = np.array([float(r["flux_factor"]) for r in rows])
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError("flux_table", f"{where} needs numeric columns frequency_hz and "
                             f"flux_factor after its '#' comment lines ({exc})") from None
    if freq.size < 1 or not (np.all(np.isfinite(freq)) and np.all(np.isfinite(factor))
                             and np.all(np.diff(freq) > 0) and freq[0] > 0):
        raise ParameterError("flux_table", f"{where} must list finite flux factors at positive, "
                             f"increasing frequencies")
    return freq, factor


def write_flux_table(path, rows, comments=()):
    """Write a flux-factor table: ``rows`` of dicts with :data:`TABLE_COLUMNS`, ``comments``
    lines (the scene, the command) as ``#`` lines above the header."""
    with open(path, "w", encoding="utf-8", newline="") as f:
        for line in comments:
            f.write(f"# {line}\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(TABLE_COLUMNS)
        for r in rows:
            w.writerow([f"{r['frequency_hz']:g}", f"{r['flux_factor']:.4f}",
                        f"{r['flux_factor_sd']:.4f}", int(r["seeds"])])


def table_factor(frequency, freq, factor):
    """F at ``frequency`` [Hz], linear in f between the table's rows and the first row's below
    it (the low-frequency plateau: the mustard-seed DEM gives 0.80–0.84 of Richman's flux at
    1–2 kHz, not 1); above its last row a ParameterError."""
    if frequency > freq[-1] * (1.0 + 1e-12):
        raise ParameterError("frequency", f"the flux_table covers frequencies up to "
                             f"{freq[-1]:g} Hz, got {frequency:g} Hz: extend the table "
                             f"(tools/dem_frequency_sweep.py --flux-table) or use contact_time")
    return float(np.interp(frequency, freq, factor))


def flux_factor(frequency, flux_table=None, contact_time=None, collapse=None, factor=None,
                plateau=None):
    """F(f) [-] from exactly one of ``flux_table``, ``contact_time`` t_c [s] (with ``collapse``
    x_c, default :data:`DEFAULT_COLLAPSE`, and ``plateau`` F0, default 1) or a given ``factor``."""
    given = [k for k, v in (("flux_table", flux_table), ("contact_time", contact_time),
                            ("flux_factor", factor)) if v is not None]
    if len(given) != 1:
        raise ParameterError("flux_table", "give exactly one of flux_table (mustard_seeds or a "
                             "CSV path), contact_time [s] (closed form in omega*t_c) or "
                             f"flux_factor (a number); got {', '.join(given) or 'none'}")
    if collapse is not None and contact_time is None:
        raise ParameterError("collapse", "collapse (the closed form's x_c) goes with contact_time")
    if plateau is not None and contact_time is None:
        raise ParameterError("plateau", "plateau (the closed form's low-frequency F0) goes with "
                             "contact_time")
    if flux_table is not None:
        return table_factor(frequency, *read_flux_table(flux_table))
    if contact_time is not None:
        tc = positive_finite("contact_time", contact_time, "grain-base contact time, s")
        xc = DEFAULT_COLLAPSE if collapse is None else positive_finite(
            "collapse", collapse, "omega*t_c at which the flux vanishes")
        f0 = 1.0 if plateau is None else positive_finite(
            "plateau", plateau, "the flux factor at low frequency, F0")
        return float(closed_form_factor(2.0 * math.pi * frequency * tc, xc, f0))
    if isinstance(factor, bool) or not isinstance(factor, numbers.Real) or not math.isfinite(factor):
        raise ParameterError("flux_factor", f"flux_factor must be a finite number, got {factor!r}")
    return float(factor)


def _factor(frequency, flux_table, contact_time, collapse, factor, plateau):
    return flux_factor(frequency, flux_table=flux_table, contact_time=contact_time,
                       collapse=collapse, factor=factor, plateau=plateau)


class _CarrierAveraged(StaticFrame):
    """The static frame of a carrier-averaged drive: z_b ≡ 0, the carrier averaged out (the
    contract's ``carrier_averaged``)."""

    carrier_averaged = True


class FrequencyFluxForcing(_CarrierAveraged):
    """A sine carrier averaged out (steady): the base is a Richman wall with V = a0ω/√2 and the
    flux factor F(f) (thesis §5.6). ``frequency`` f [Hz], exactly one of ``amplitude`` a0 [m],
    ``acceleration`` Γ [g] or ``velocity`` a0ω [m/s, peak]; exactly one of ``flux_table``,
    ``contact_time`` [s] (+ ``collapse``, ``plateau``) or ``flux_factor`` (module docstring)."""

    name = "frequency_flux"
    period = None
    periods = ()

    def __init__(self, frequency, amplitude=None, acceleration=None, velocity=None,
                 flux_table=None, contact_time=None, collapse=None, flux_factor=None,
                 plateau=None):
        carrier = SineForcing(frequency, amplitude, acceleration, velocity)
        self.frequency = carrier.frequency
        self.amplitude = carrier.amplitude
        #: rms base velocity a0ω/√2 [m/s] of the averaged carrier
        self.rms_velocity = carrier.rms_velocity
        self.peak_velocity = carrier.peak_velocity
        #: the carrier's Γ, for the record (the frame does not accelerate)
        self.gamma = carrier.gamma
        self.flux_factor = _factor(self.frequency, flux_table, contact_time, collapse, flux_factor,
                                   plateau)

    def __repr__(self):
        return (f"FrequencyFluxForcing(frequency={self.frequency!r}, amplitude={self.amplitude!r}, "
                f"flux_factor={self.flux_factor!r})")

    def rms_velocity_at(self, t):
        """V(t) = a0ω/√2 [m/s] (constant)."""
        return np.full(np.shape(t), self.rms_velocity)


class _AveragedAM(_CarrierAveraged):
    """An AM drive (``drive``, :mod:`granpetsc_forcing.modulated`) with its carrier averaged out."""

    def __init__(self, drive, flux_table, contact_time, collapse, factor, plateau):
        self.drive = drive
        self.frequency = drive.frequency
        self.modulation_frequency = drive.modulation_frequency
        self.ratio = drive.ratio
        self.amplitude = drive.amplitude
        self.period = drive.period
        #: the modulation's line alone: the carrier is not resolved
        self.periods = (drive.period,)
        #: cycle rms of V(t) [m/s]
        self.rms_velocity = drive.rms_velocity
        #: the carrier's peak velocity a_hi ω_c at the high level [m/s]
        self.peak_velocity = drive.peak_velocity
        self.gamma = drive.gamma
        self.flux_factor = _factor(self.frequency, flux_table, contact_time, collapse, factor,
                                   plateau)

    def __repr__(self):
        return f"{type(self).__name__}({self.drive!r}, flux_factor={self.flux_factor!r})"

    def envelope(self, t):
        """A(t) (dimensionless), as the resolved drive's."""
        return self.drive.envelope(t)

    def rms_velocity_at(self, t):
        """V(t) = a_hi √((ω_c² A² + A'²)/2) [m/s], the rms base velocity over a carrier period."""
        return self.drive.carrier_rms_velocity(t)


class SquareAMAveragedForcing(_AveragedAM):
    """:class:`~granpetsc_forcing.modulated.SquareAMForcing` (same parameters) with the carrier
    averaged out, plus one of ``flux_table``, ``contact_time`` (+ ``collapse``, ``plateau``),
    ``flux_factor``."""

    name = "square_am_averaged"

    def __init__(self, frequency, modulation_frequency, duty, ratio=0.5, rise_time=None,
                 amplitude=None, acceleration=None, velocity=None, onset_cycles=0,
                 flux_table=None, contact_time=None, collapse=None, flux_factor=None,
                 plateau=None):
        drive = SquareAMForcing(frequency, modulation_frequency, duty, ratio, rise_time,
                                amplitude, acceleration, velocity, onset_cycles)
        super().__init__(drive, flux_table, contact_time, collapse, flux_factor, plateau)
        self.duty = drive.duty


class SineAMAveragedForcing(_AveragedAM):
    """:class:`~granpetsc_forcing.modulated.SineAMForcing` (same parameters) with the carrier
    averaged out, plus one of ``flux_table``, ``contact_time`` (+ ``collapse``, ``plateau``),
    ``flux_factor``."""

    name = "sine_am_averaged"

    def __init__(self, frequency, modulation_frequency, ratio=0.5, amplitude=None,
                 acceleration=None, velocity=None, onset_cycles=0, flux_table=None,
                 contact_time=None, collapse=None, flux_factor=None, plateau=None):
        drive = SineAMForcing(frequency, modulation_frequency, ratio, amplitude, acceleration,
                              velocity, onset_cycles)
        super().__init__(drive, flux_table, contact_time, collapse, flux_factor, plateau)
