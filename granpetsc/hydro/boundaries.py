"""Boundary rules of the r–z patch, one object per side: axis, side wall, base and lid (DESIGN §5).

Each side knows, for the blocks that touch it, its ghost rule (the values beyond the boundary in a
padded patch), and a wall also its heat-flux face row (the wall plugin's energy flux into the gas,
from 2nd-order extrapolated wall values), its algebraic row (the side wall's u and the lid's v are
stored unknowns held at zero) and its part of the Jacobian (the flux row's derivatives with
respect to the wall values). The ghost rules are compiled so that the compiled Jacobian applies
exactly the rules the residual applies.

Ghost rules: axis r = 0: φ, θ, v even, u = 0 (symmetry; the thesis's ∂u/∂r = 0, Eq. 3.32, is wrong
for u). Walls: φ, θ extrapolated linearly through the wall, the normal velocity zero on the wall,
the tangential velocity reflected: odd (no-slip, u_t = 0 on the wall) or even (slip, zero shear).

Extrapolations through a wall are limited so that they stay positive: the second cell's value f_2
enters as min(f_2, 2f_1), so the ghost 2f_1 − f_2 ≥ 0 and the wall value (3/2)f_1 − (1/2)f_2 ≥ f_1/2.
Where the field is resolved (f_2 ≈ f_1) the limiter is inactive and the rules stay 2nd order; on
a grid too coarse for the bed (a steep rise away from the wall) it keeps φ, θ and p at the wall
from going negative.
"""

import numpy as np
from numba import njit

from granpetsc.contracts import velocity_condition, wall_zero_heat_flux
from granpetsc.hydro.stencil import K_P, PHI, THETA, U, V


# ------------------------------------------------------------------- compiled ghost rules
@njit(cache=True)
def limited(second, first):
    """The second cell's value as the extrapolations use it: min(f_2, 2 f_1)."""
    return min(second, 2.0 * first)


@njit(cache=True)
def fill_axis(P):
    """Axis ghost column: even φ, θ, v; u = 0 on the axis face."""
    for J in range(P.shape[0]):
        P[J, 0, PHI] = P[J, 1, PHI]
        P[J, 0, THETA] = P[J, 1, THETA]
        P[J, 0, U] = 0.0
        P[J, 0, V] = P[J, 1, V]


@njit(cache=True)
def fill_side(P, reflection):
    """Side-wall ghost column: u = 0 on the wall face (and beyond), φ, θ extrapolated, v reflected."""
    NX = P.shape[1]
    for J in range(P.shape[0]):
        P[J, NX - 2, U] = 0.0
        P[J, NX - 1, U] = 0.0
        P[J, NX - 1, PHI] = 2.0 * P[J, NX - 2, PHI] - limited(P[J, NX - 3, PHI], P[J, NX - 2, PHI])
        P[J, NX - 1, THETA] = 2.0 * P[J, NX - 2, THETA] - limited(P[J, NX - 3, THETA], P[J, NX - 2, THETA])
        P[J, NX - 1, V] = reflection * P[J, NX - 2, V]


@njit(cache=True)
def fill_base(P, reflection):
    """Base ghost row: v = 0 on the base face, φ, θ extrapolated, u reflected."""
    for I in range(P.shape[1]):
        P[0, I, V] = 0.0
        P[0, I, PHI] = 2.0 * P[1, I, PHI] - limited(P[2, I, PHI], P[1, I, PHI])
        P[0, I, THETA] = 2.0 * P[1, I, THETA] - limited(P[2, I, THETA], P[1, I, THETA])
        P[0, I, U] = reflection * P[1, I, U]


@njit(cache=True)
def fill_lid(P, reflection):
    """Lid ghost row: v = 0 on the lid face (and beyond), φ, θ extrapolated, u reflected."""
    NY = P.shape[0]
    for I in range(P.shape[1]):
        P[NY - 2, I, V] = 0.0
        P[NY - 1, I, V] = 0.0
        P[NY - 1, I, PHI] = 2.0 * P[NY - 2, I, PHI] - limited(P[NY - 3, I, PHI], P[NY - 2, I, PHI])
        P[NY - 1, I, THETA] = 2.0 * P[NY - 2, I, THETA] - limited(P[NY - 3, I, THETA], P[NY - 2, I, THETA])
        P[NY - 1, I, U] = reflection * P[NY - 2, I, U]


@njit(cache=True)
def fill_ghosts(P, owns, reflections):
    """All ghost rules of the sides this block touches, in the order axis, side, base, lid.

    ``owns`` = (axis, side, base, lid) flags, ``reflections`` = (side, base, lid) signs.
    """
    if owns[0]:
        fill_axis(P)
    if owns[1]:
        fill_side(P, reflections[0])
    if owns[2]:
        fill_base(P, reflections[1])
    if owns[3]:
        fill_lid(P, reflections[2])


WALL_BASE, WALL_LID, WALL_SIDE = 0, 1, 2


@njit(cache=True)
def wall_values(P, K, wall, out):
    """2nd-order extrapolated wall values (φ, θ, p) → ``out`` (3, n) on wall ``wall`` (WALL_*):
    f_wall = (3/2)f_1 − (1/2)min(f_2, 2f_1) from the two cells next to the wall."""
    NY, NX = P.shape[0], P.shape[1]
    if wall == WALL_SIDE:
        for j in range(NY - 2):
            J = j + 1
            out[0, j] = 1.5 * P[J, NX - 2, PHI] - 0.5 * limited(P[J, NX - 3, PHI], P[J, NX - 2, PHI])
            out[1, j] = 1.5 * P[J, NX - 2, THETA] - 0.5 * limited(P[J, NX - 3, THETA], P[J, NX - 2, THETA])
            out[2, j] = 1.5 * K[J, NX - 2, K_P] - 0.5 * limited(K[J, NX - 3, K_P], K[J, NX - 2, K_P])
    else:
        first, second = (1, 2) if wall == WALL_BASE else (NY - 2, NY - 3)
        for i in range(NX - 2):
            I = i + 1
            out[0, i] = 1.5 * P[first, I, PHI] - 0.5 * limited(P[second, I, PHI], P[first, I, PHI])
            out[1, i] = 1.5 * P[first, I, THETA] - 0.5 * limited(P[second, I, THETA], P[first, I, THETA])
            out[2, i] = 1.5 * K[first, I, K_P] - 0.5 * limited(K[second, I, K_P], K[first, I, K_P])


@njit(cache=True)
def wall_inputs(values, phi_floor, phi_ceiling, theta_floor, theta_scale, pressure_scale, out):
    """A wall plugin's arguments from scaled wall values (3, ...): φ clipped to [floor, ceiling],
    θ ≥ floor in m²/s², p ≥ 0 in Pa → ``out`` (3, ...)."""
    v = values.reshape(3, -1)
    o = out.reshape(3, -1)
    for k in range(v.shape[1]):
        o[0, k] = min(max(v[0, k], phi_floor), phi_ceiling)
        o[1, k] = max(v[1, k], theta_floor) * theta_scale
        o[2, k] = max(v[2, k], 0.0) * pressure_scale


#: relative forward-difference step of the wall flux linearisation (≈ √ε), and its floor
LINEARISATION_STEP, LINEARISATION_FLOOR = 1.5e-8, 1e-2


@njit(cache=True)
def perturbed_wall_inputs(values, phi_floor, phi_ceiling, theta_floor, theta_scale,
                          pressure_scale, h, out):
    """The plugin's arguments (3, 4, n) (:func:`wall_inputs`) of scaled wall values (3, n) and of
    the three values each moved by its forward-difference step ``h`` (3, n, written here)."""
    n = values.shape[1]
    stacked = np.empty((3, 4, n))
    for k in range(3):
        for m in range(n):
            h[k, m] = LINEARISATION_STEP * max(abs(values[k, m]), LINEARISATION_FLOOR)
            for variant in range(4):
                stacked[k, variant, m] = values[k, m]
            stacked[k, k + 1, m] += h[k, m]
    wall_inputs(stacked, phi_floor, phi_ceiling, theta_floor, theta_scale, pressure_scale, out)


@njit(cache=True)
def linearisation_from_fluxes(flux, flux_scale, h, values, out):
    """(7, n) linearisation of the fluxes (4, n) [SI] of :func:`perturbed_wall_inputs`' four
    variants: the scaled flux, its forward differences by φ_w, θ_w, p_w, the wall values."""
    n = values.shape[1]
    for m in range(n):
        base = flux[0, m] / flux_scale
        out[0, m] = base
        for k in range(3):
            out[1 + k, m] = (flux[1 + k, m] / flux_scale - base) / h[k, m]
            out[4 + k, m] = values[k, m]


# ------------------------------------------------------------------------- side objects
class Axis:
    """The symmetry axis r = 0 (no flux, no plugin)."""

    name = "axis"

    def __init__(self, owned):
        self.owned = bool(owned)

    def fill(self, P):
        if self.owned:
            fill_axis(P)


class Wall:
    """A wall side (``base``, ``lid`` or ``side``) built from its wall plugin.

    ``heat_flux(values, t)`` is the plugin's energy flux into the gas in scaled units from scaled
    wall values (φ, θ, p); the plugin is evaluated on floored values (φ, θ ≥ floors, p ≥ 0).
    With ``zero_flux`` (a plugin that declares ``zero_heat_flux``) the flux is zero without a
    plugin call, and the Jacobian takes no linearisation of it.
    """

    CODES = {"base": WALL_BASE, "lid": WALL_LID, "side": WALL_SIDE}

    def __init__(self, name, plugin, owned, scales, phi_floor, phi_ceiling, theta_floor):
        self.name = name
        self.code = self.CODES[name]
        self.plugin = plugin
        self.owned = bool(owned)
        self.condition = velocity_condition(plugin, name)
        self.reflection = self.condition.reflection
        self.zero_flux = wall_zero_heat_flux(plugin)
        self.scales = scales
        self.phi_floor, self.phi_ceiling, self.theta_floor = phi_floor, phi_ceiling, theta_floor

    def fill(self, P):
        if self.owned:
            {"base": fill_base, "lid": fill_lid, "side": fill_side}[self.name](P, self.reflection)

    def values(self, P, K):
        """Extrapolated wall values (3, n): φ, θ, p (scaled)."""
        n = P.shape[0] - 2 if self.code == WALL_SIDE else P.shape[1] - 2
        out = np.empty((3, n))
        wall_values(P, K, self.code, out)
        return out

    def heat_flux(self, values, t):
        """Scaled energy flux into the gas at scaled time ``t`` from scaled wall values (3, ...)."""
        if self.zero_flux:
            return np.zeros(values.shape[1:])
        s = self.scales
        si = np.empty(values.shape)
        wall_inputs(np.ascontiguousarray(values), self.phi_floor, self.phi_ceiling,
                    self.theta_floor, s.theta, s.pressure, si)
        flux = self.plugin.heat_flux(si[0], si[1], si[2], t * s.time)
        return np.asarray(flux, dtype=float) / s.heat_flux

    def linearisation(self, values, t):
        """(7, n): flux, its derivatives by φ_w, θ_w, p_w, and the wall values it is taken at.

        Forward differences of :meth:`heat_flux` in one plugin call on the stacked base and
        perturbed values (the flux is pointwise in the wall values).
        """
        s = self.scales
        values = np.ascontiguousarray(values)
        h = np.empty(values.shape)
        si = np.empty((3, 4, values.shape[1]))
        perturbed_wall_inputs(values, self.phi_floor, self.phi_ceiling, self.theta_floor, s.theta,
                              s.pressure, h, si)
        flux = np.asarray(self.plugin.heat_flux(si[0], si[1], si[2], t * s.time), dtype=float)
        out = np.empty((7, values.shape[1]))
        linearisation_from_fluxes(np.ascontiguousarray(flux), s.heat_flux, h, values, out)
        return out


class Boundaries:
    """The four sides of this rank's block: ``axis``, ``side``, ``base``, ``lid``."""

    def __init__(self, bounds, walls, scales, phi_floor, phi_ceiling, theta_floor):
        self.axis = Axis(bounds.axis)
        self.walls = {name: Wall(name, walls[name], getattr(bounds, name), scales, phi_floor,
                                 phi_ceiling, theta_floor) for name in ("side", "base", "lid")}
        self.side, self.base, self.lid = (self.walls[n] for n in ("side", "base", "lid"))
        #: flags and signs as the compiled kernels take them
        self.owns = np.array([bounds.axis, bounds.side, bounds.base, bounds.lid], dtype=np.bool_)
        self.reflections = np.array([self.side.reflection, self.base.reflection,
                                     self.lid.reflection])
        #: (base, lid, side) flags, the order of the compiled stencil's wall arguments
        self.wall_owns = np.array([bounds.base, bounds.lid, bounds.side], dtype=np.bool_)
        self.owned_walls = [w for w in (self.base, self.lid, self.side) if w.owned]

    def fill(self, P):
        """Apply every ghost rule of this block to padded patch ``P`` in place."""
        fill_ghosts(P, self.owns, self.reflections)
