"""Coarse-grained fields, profiles, base heat flux and kinetic-energy spectrum of a DEM run.

Bins are the scene's ``numerics.grid`` (nr, nz) over [0, R] × [0, H] in the frame of the base
(z measured from z_b(t), velocities relative to the base), as in the continuum model.  Per bin
and phase: φ = ⟨N⟩ π d³/6 / V_bin, mean velocity (u radial, v vertical, w azimuthal), granular
temperature θ = (⟨|c|²⟩ − |⟨c⟩|²)/3 and its vertical part θ_z = ⟨c_z²⟩ − ⟨c_z⟩², sample (mass)
averages; bins no grain visited have φ = 0 and NaN velocities/temperatures.  Radial profiles
are per row: φ area-weighted (total grains over row volume), θ mass-weighted.
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc.contracts import forcing_traits

from . import kernels as K


def sample_phases(system, nsamples):
    """Phase index (−1 without period) of each of the ``nsamples`` kinetic-energy samples."""
    ks = system.ke_k0 + system.sample_every * np.arange(nsamples)
    return np.array([K.phase_index(int(k), system.dt, system.period, system.nphase) for k in ks],
                    dtype=np.int64)


def bin_geometry(cell_radius, height, nr, nz):
    r_edges = np.linspace(0.0, cell_radius, nr + 1)
    z_edges = np.linspace(0.0, height, nz + 1)
    area = math.pi * (r_edges[1:] ** 2 - r_edges[:-1] ** 2)
    volume = np.outer(np.diff(z_edges), area)  # (nz, nr)
    return r_edges, z_edges, volume


#: Output phases the tools give particle runs whose cycle-averaged θ is compared (thesis Figs. 5.16,
#: 5.21, 7.16-7.18): at the Fig. 5.21 drive they leave ~0.003 in T* of the window swing (12: 0.01).
CYCLE_AVERAGE_PHASES = 24


def cycle_sums(bins):
    """Cycle-average bin sums (nz, nr, NSAMP) from ``bins`` (nphase + 1, nz, nr, NSAMP) whose
    temperatures are the phase averages of the phase-resolved ones: θ = Σ_p n_p θ_p / Σ_p n_p.

    The bins of every sample pooled (``bins[-1]``) would count the cycle's variation of the mean
    velocity as temperature: in the base frame of a high-frequency drive the bed, nearly at rest in
    the lab, moves at −v_b(t), which adds ⟨v_b²⟩/3 to θ (at V_b* = 1.17, +0.46 in T*).  The
    continuum model's cycle-averaged θ is the average of the instantaneous θ, hence this.  Counts
    and first moments are the pooled ones; the second moments (slots 4, 5) are each phase's sums
    about its own mean, plus the pooled mean's square.  Within a phase window the mean still varies
    (for the base-frame velocity of a sine drive by about v_pk²(2π/nphase)²/24 in θ_z): 12 or more
    phases keep that small.  Without phases, or if the phases do not hold every sample, the pooled
    bins.
    """
    total = bins[-1]
    phases = bins[:-1]
    if phases.shape[0] == 0 or not np.array_equal(phases[..., 0].sum(axis=0), total[..., 0]):
        return total
    out = total.copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(phases[..., 0] > 0, 1.0 / phases[..., 0], 0.0)
        inv_total = np.where(total[..., 0] > 0, 1.0 / total[..., 0], 0.0)
    out[..., 4] = ((phases[..., 4] - (phases[..., 1:4] ** 2).sum(axis=-1) * inv).sum(axis=0)
                   + (total[..., 1:4] ** 2).sum(axis=-1) * inv_total)
    out[..., 5] = ((phases[..., 5] - phases[..., 3] ** 2 * inv).sum(axis=0)
                   + total[..., 3] ** 2 * inv_total)
    return out


def phase_window_warnings(forcing, nphase, theta0):
    """Warnings (a list of sentences) when the base velocity's swing within one of the ``nphase``
    phase windows biases the cycle-averaged θ (:func:`cycle_sums`) by more than 5 % of the base
    row's ``theta0`` [m²/s²].  The estimate: a sinusoid of the fastest drive period p_f swept over
    a window of Δ = 2π P/(nphase p_f) radians (P the phase period) varies by ⟨v_b²⟩ Δ²/12
    (capped at ⟨v_b²⟩: a carrier under an amplitude modulation), a third of which enters θ."""
    traits = forcing_traits(forcing)
    if not traits.period or not traits.periods or nphase <= 0 or theta0 <= 0.0:
        return []
    width = 2.0 * math.pi * traits.period / (nphase * min(traits.periods))
    swing = width * width / 12.0
    bias = traits.rms_velocity ** 2 * min(1.0, swing) / 3.0
    if bias <= 0.05 * theta0:
        return []
    return [f"the cycle-averaged granular temperature may hold up to {bias:.3g} m²/s² "
            f"({100 * bias / theta0:.0f} % of the base row's θ) of the base velocity's swing within "
            f"each of the {nphase} phase windows: raise numerics.output_phases"
            + (" (an amplitude-modulated carrier swings within any window of the modulation: read "
               "the phase-resolved θ instead)" if swing >= 1.0 else "")]


def fields(sums, nsamples, volume, grain_volume, diameter, gravity):
    """Field dict (nz, nr) from bin sums (nz, nr, NSAMP) over ``nsamples`` samples."""
    n = sums[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(n > 0, 1.0 / n, np.nan)
        u = sums[..., 1] * inv
        w = sums[..., 2] * inv
        v = sums[..., 3] * inv
        theta = (sums[..., 4] * inv - u * u - w * w - v * v) / 3.0
        theta_z = sums[..., 5] * inv - v * v
    phi = n / max(nsamples, 1) * grain_volume / volume
    return {"phi": phi, "theta": theta, "T_star": theta / (gravity * diameter), "theta_z": theta_z,
            "Tz_star": theta_z / (gravity * diameter), "u": u, "v": v, "w": w,
            "n_samples": n}


def row_profiles(sums, nsamples, volume, grain_volume, diameter, gravity):
    """Radially aggregated profiles per row: φ (area-weighted), θ, θ_z, v (mass-weighted)."""
    rows = sums.sum(axis=1)  # (nz, NSAMP)
    f = fields(rows[:, None, :], nsamples, volume.sum(axis=1)[:, None], grain_volume, diameter,
               gravity)
    return {k: a[:, 0] for k, a in f.items()}


def richman_flux(pressure, theta, mean_square_base_velocity, e_base):
    """Richman's flat vibrating-base heat flux (thesis Eq. 3.34) [W/m²]."""
    s = math.sqrt(theta + mean_square_base_velocity)
    return math.sqrt(2.0 / math.pi) * pressure * (2.0 * mean_square_base_velocity / s
                                                  - (1.0 - e_base) * s)


def spectrum(ke, interval):
    """Single-sided amplitude spectrum of the kinetic energy (mean removed): (freq, amplitude)."""
    n = ke.size
    if n < 4:
        return np.zeros(0), np.zeros(0)
    x = ke - ke.mean()
    amp = 2.0 * np.abs(np.fft.rfft(x)) / n
    return np.fft.rfftfreq(n, interval), amp


def _coefficient(x, t, f):
    return np.sum((x - x.mean()) * np.exp(-2j * math.pi * f * t)) * 2.0 / x.size


def drive_response(ke, t, forcing):
    """Amplitude and phase lag of the kinetic energy at each drive frequency below Nyquist.

    ``phase_lag_rad`` = arg(reference) − arg(KE) in [0, 2π), the reference being whichever of z_b(t)
    and v_b(t)² has the larger component at that frequency (z_b for a carrier, v_b² for an
    amplitude modulation), and ``lag_time_s`` the same as a time.  ``phase_from_onset_rad`` is the
    KE line's phase from the start of the drive's cycle (t = 0 mod 1/f: for a square modulation the
    switch to the high level), −arg(KE) in [0, 2π) with KE ∝ cos(2πft − phase): the convention of
    thesis Table 6.1, which quotes the lag against "the phase of the driving signal".
    """
    out = []
    if ke.size < 4:
        return out
    nyquist = 0.5 / (t[1] - t[0])
    for period in forcing_traits(forcing).periods:
        f = 1.0 / period
        if f >= nyquist:
            continue
        c_ke = _coefficient(ke, t, f)
        refs = {"base_position": forcing.position(t), "base_velocity_squared": forcing.velocity(t) ** 2}
        coeffs = {name: _coefficient(np.asarray(x, float), t, f) for name, x in refs.items()}
        scale = {name: np.std(refs[name]) or 1.0 for name in refs}
        name = max(coeffs, key=lambda n: abs(coeffs[n]) / scale[n])
        lag = (np.angle(coeffs[name]) - np.angle(c_ke)) % (2.0 * math.pi)
        out.append({"frequency_hz": f, "amplitude_J": float(abs(c_ke)), "phase_lag_rad": float(lag),
                    "lag_time_s": float(lag / (2.0 * math.pi * f)), "reference": name,
                    "phase_from_onset_rad": float(-np.angle(c_ke) % (2.0 * math.pi))})
    return out


def peaks(freq, amp, count=5):
    """The ``count`` largest spectral lines above zero frequency."""
    if freq.size < 2:
        return []
    order = np.argsort(amp[1:])[::-1][:count] + 1
    return [{"frequency_hz": float(freq[i]), "amplitude_J": float(amp[i])} for i in order]
