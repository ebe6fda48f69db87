"""A bed's response to a slow periodic drive: spectral lines of a sampled series and the
first-order lag model of thesis §6.4 (Eq. 6.1–6.2).

The thesis estimates the bed's lag behind a change of the base flux by transient heat conduction
in a dilute elastic gas: the kinetic energy rises as 1 − e^{−bt} with time constant 1/b ≈ 0.015 s
(thesis line 1115). As a model of a periodic drive that is the first-order lag

    τ dK/dt = K∞(t) − K,   K∞ = c0 + c1 V(t)²,   τ = 1/b,

whose line at frequency f lags the drive's V² line by atan(2π f τ). :func:`first_order_fit`
fits τ, c0, c1 to a sampled K(t) given the drive's V(t)² over one modulation period.
Samples may be non-uniform (the continuum model's adaptive steps): integrals are trapezoidal.
"""

from __future__ import annotations

import math

import numpy as np

#: Harmonics of the modulation the first-order model carries.
HARMONICS = 64


def line(t, x, f):
    """Complex amplitude c of x(t) at frequency f [Hz] over the samples' span:
    c = (2/T) ∫ (x − x̄) e^{−2πi f t} dt, so x ≈ x̄ + |c| cos(2π f t + arg c)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    span = t[-1] - t[0]
    mean = np.trapz(x, t) / span
    return 2.0 / span * np.trapz((x - mean) * np.exp(-2j * math.pi * f * t), t)


def phase_lag(t, x, reference, f):
    """arg(reference line) − arg(x line) at f, in [0, 2π) [rad]: how far x lags the reference."""
    return float((np.angle(line(t, reference, f)) - np.angle(line(t, x, f))) % (2.0 * math.pi))


def phase_from_onset(t, x, f):
    """−arg(x line) at f in [0, 2π) [rad]: x's phase from t = 0 mod 1/f (thesis Table 6.1)."""
    return float(-np.angle(line(t, x, f)) % (2.0 * math.pi))


def _harmonics(drive_square, frequency, start, samples=4096):
    """Mean and complex amplitudes c_k (k = 1..HARMONICS, phases from t = 0) of a periodic V(t)²
    [m²/s²] of modulation frequency ``frequency`` [Hz], from ``samples`` midpoints of the period
    from ``start`` [s] (one where the drive is periodic: after an onset)."""
    s = (np.arange(samples) + 0.5) / samples
    y = np.fft.rfft(np.asarray(drive_square(start + s / frequency), dtype=float)) / samples
    # midpoint sampling shifts each harmonic's phase by π k/samples, the start by 2π k f start
    k = np.arange(1, HARMONICS + 1)
    return float(y[0].real), 2.0 * y[k] * np.exp(-1j * math.pi * k / samples
                                                 - 2j * math.pi * k * frequency * start)


def lagged_drive(t, drive_square, frequency, tau):
    """The periodic response y(t) of τ dy/dt = V² − y to V(t)² (``drive_square`` of t [s]),
    periodic as the drive over the samples' last period."""
    t = np.asarray(t, dtype=float)
    mean, c = _harmonics(drive_square, frequency, t[-1] - 1.0 / frequency)
    k = np.arange(1, HARMONICS + 1)
    phase = np.exp(2j * math.pi * frequency * np.outer(t, k))
    return mean + (phase * (c / (1.0 + 2j * math.pi * k * frequency * tau))).real.sum(axis=1)


def first_order_fit(t, x, drive_square, frequency, tau_bounds=(1e-4, 1.0)):
    """Fit K(t) ≈ c0 + c1 y_τ(t) (:func:`lagged_drive`) by least squares over τ [s] in
    ``tau_bounds``; returns {tau_s, c0, c1, r2, lag_rad = atan(2π f τ)}."""
    from scipy.optimize import minimize_scalar

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    w = np.gradient(t)          # trapezoid-like weights for non-uniform samples

    def solve(log_tau):
        y = lagged_drive(t, drive_square, frequency, math.exp(log_tau))
        a = np.stack([np.ones_like(y), y], axis=1) * np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(a, x * np.sqrt(w), rcond=None)
        residual = x - coef[0] - coef[1] * y
        return float(np.sum(w * residual ** 2)), coef

    lo, hi = (math.log(b) for b in tau_bounds)
    grid = np.linspace(lo, hi, 41)
    best = grid[int(np.argmin([solve(g)[0] for g in grid]))]
    step = grid[1] - grid[0]
    res = minimize_scalar(lambda g: solve(g)[0], bounds=(max(lo, best - step), min(hi, best + step)),
                          method="bounded", options={"xatol": 1e-4})
    sse, coef = solve(res.x)
    mean = np.sum(w * x) / np.sum(w)
    total = float(np.sum(w * (x - mean) ** 2))
    tau = math.exp(res.x)
    return {"tau_s": tau, "c0": float(coef[0]), "c1": float(coef[1]),
            "r2": 1.0 - sse / total if total > 0 else float("nan"),
            "lag_rad": math.atan(2.0 * math.pi * frequency * tau)}
