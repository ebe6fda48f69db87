"""Warr & Huntley's (1995) energy input from a sinusoidally vibrating base, thesis Eq. 5.3 (ch. 5).

The high-frequency limit (vibration period ≪ time between a grain's base impacts, amplitude ≪ the
grains' free path): a grain meets the base at a phase uniform in time, at a rate proportional to
the approach speed, with its normal velocity w from the Maxwellian at the wall temperature θ
[m²/s²]. The base moves with V(ψ) = √2 V sin ψ (V the rms velocity [m/s], ψ the phase); an impact
with approach speed c = V(ψ) − w > 0 leaves the grain with w' = V(ψ) + e_w c, so its
v² changes by Δ(v²) = 2(1 + e_w)V(ψ)c − (1 − e_w²)c². The energy-transfer integral

    I_e = 2 ⟨ ∫_{−∞}^{V(ψ)} exp(−w²/(2θ)) c Δ(v²) dw ⟩_ψ        [m⁴/s⁴]

(⟨·⟩_ψ the mean over a period) gives the flux into the gas, thesis Eq. 5.3,

    J_b = 3 m η G/(d³ (2π)^{3/2}) (m/T)^{1/2} I_e = P I_e/(4√(2π) θ^{3/2})   [W/m²]

(η G = φ χ, T = m θ, P = ρ_p φ χ θ: see :class:`~granpetsc_walls.vibrating.VibratingBaseWall`,
which also says how P is chosen, ``base_pressure``). With this normalisation the dilute kinetic
flux n m ⟨∫ f(w) c Δ(v²)/2 dw⟩ is J exactly (P = n m θ), and I_e* = I_e/(g d)², T* = θ/(g d),
V_b* = V/√(g d) are the axes of the thesis's Fig. 5.15.

The velocity integral is closed form: with u = V(ψ)/√θ, N(u) = ∫_{−∞}^u e^{−s²/2} ds,
g(u) = e^{−u²/2}, m₂(u) = (u² + 1)N + u g and m₃(u) = (u³ + 3u)N + (u² + 2)g,

    I_e = 2θ² ⟨2(1 + e_w) u m₂(u) − (1 − e_w²) m₃(u)⟩_ψ,

and the phase mean is a quadrature. Limits (tests): V → 0, I_e = −4(1 − e_w²)θ² (a static
wall; Richman's −8(1 − e_w)θ² near e_w = 1); small V, I_e = 2θV²(1 + e_w)(1 + 3e_w) − 4(1 − e_w²)θ²
+ O(V⁴) (16 θ V² at e_w = 1, as Richman and Kumaran); θ → 0, J → n m (1 + e_w)²⟨max(V(ψ), 0)³⟩/2.

Cost: I_e = 2(θ + V²)² G(q), q = √(θ/(θ + V²)) ∈ [0, 1], and G is tabulated once per e_w (a
Gauss–Legendre phase quadrature graded towards V(ψ) = 0, 24 panels of 12 nodes, on 513 points of
q; cached for the process, ~0.1 s) and interpolated by a cubic spline: a call costs a spline
evaluation (error < 1e-10 of the scale (θ + V²)²; the tests check it against scipy's adaptive
quadrature of the double integral).
"""

import functools
import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.special import ndtr

from granpetsc_walls.vibrating import VibratingBaseWall

_SQRT_2PI = math.sqrt(2.0 * math.pi)


def integrand(u, e):
    """2(1 + e) u m₂(u) − (1 − e²) m₃(u): the phase integrand of I_e/(2θ²) at u = V(ψ)/√θ."""
    n = _SQRT_2PI * ndtr(u)
    g = np.exp(-0.5 * u * u)
    m2 = (u * u + 1.0) * n + u * g
    m3 = (u ** 3 + 3.0 * u) * n + (u * u + 2.0) * g
    return 2.0 * (1.0 + e) * u * m2 - (1.0 - e * e) * m3


@functools.lru_cache(maxsize=None)
def _phase_rule(panels=24, order=12, smallest=1e-7):
    """Nodes and weights on ψ ∈ [0, π/2] of a Gauss–Legendre rule graded towards ψ = 0 (where
    V(ψ) = 0 and the integrand turns on a scale √θ/V for a cold gas)."""
    edges = np.concatenate(([0.0], np.geomspace(smallest, 0.5 * math.pi, panels)))
    x, w = np.polynomial.legendre.leggauss(order)
    a, b = edges[:-1, None], edges[1:, None]
    return (0.5 * (b - a) * x + 0.5 * (a + b)).ravel(), (0.5 * (b - a) * w).ravel()


def reduced_integral(q, e):
    """G(q) = I_e/(2(θ + V²)²) at q = √(θ/(θ + V²)) (numpy array in [0, 1]) by the phase rule.

    With θ + V² = 1: θ = q², V = √(1 − q²), u = √2 V sin ψ/q; ⟨h(u)⟩_ψ over a period is
    (1/π)∫_0^{π/2} [h(a sin ψ) + h(−a sin ψ)] dψ, a = √2 V/q.
    """
    q = np.asarray(q, dtype=float)
    psi, w = _phase_rule()
    out = np.zeros_like(q)
    hot = q > 0.0
    qh = q[hot][:, None]
    a = math.sqrt(2.0) * np.sqrt(1.0 - qh * qh) / qh
    u = a * np.sin(psi)[None, :]
    mean = ((integrand(u, e) + integrand(-u, e)) @ w) / math.pi
    out[hot] = qh[:, 0] ** 4 * mean
    return out


@functools.lru_cache(maxsize=None)
def reduced_table(e, points=513):
    """Cubic spline of G(q) on [0, 1] for restitution ``e`` (cached per process)."""
    q = np.linspace(0.0, 1.0, points)
    return CubicSpline(q, reduced_integral(q, e))


def energy_integral(theta, rms_velocity, e):
    """I_e [m⁴/s⁴] at wall temperature θ [m²/s²], base rms velocity V [m/s], restitution e."""
    theta = np.asarray(theta, dtype=float)
    scale = theta + rms_velocity ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.sqrt(np.clip(theta / scale, 0.0, 1.0))
    q = np.where(np.isnan(q), 0.0, q)
    value = 2.0 * scale ** 2 * reduced_table(float(e))(q)
    return np.where(np.isnan(theta), np.nan, value)


class WarrHuntleyWall(VibratingBaseWall):
    """Flat sinusoidally vibrating wall with Warr & Huntley's energy integral (Eq. 5.3, module doc):

        J = P I_e(θ, V, e_w)/(4√(2π) θ^{3/2})   [W/m²] into the gas,

    θ the wall temperature [m²/s²], P the wall pressure [Pa] (``base_pressure``: the weight,
    Eq. 3.35, on a steady scene's base), V the rms base velocity [m/s] (``rms_velocity``, else the
    forcing's), e_w ``restitution`` (particle–base). It removes energy from a gas hotter than
    about (1 + e_w)(1 + 3e_w)V²/(2(1 − e_w²)) (V ≪ √θ) and, unlike Kumaran's law, stays finite per
    grain as θ → 0.
    """

    name = "warr_huntley"
    label = "Warr–Huntley"

    def __init__(self, grains, forcing=None, *, restitution, rms_velocity=None,
                 base_pressure="auto", cell=None, boundary=None):
        super().__init__(grains, forcing, restitution=restitution, rms_velocity=rms_velocity,
                         base_pressure=base_pressure, cell=cell, boundary=boundary)
        reduced_table(self.restitution)           # tabulate now, not in the first residual

    def energy_integral(self, theta, rms_velocity=None):
        """I_e [m⁴/s⁴] (module doc) at wall temperature θ [m²/s²]."""
        v = self.rms_velocity if rms_velocity is None else rms_velocity
        return energy_integral(theta, v, self.restitution)
