"""Analytic Jacobian of the r–z residual: dF/dX + shift·dF/dẊ as 3×3-stencil blocks.

Each term group of :mod:`granpetsc.hydro.stencil` is differentiated by hand, on the ghost-filled
patch, in the function named after it here (mass, radial and axial momentum, conduction with the
Dufour term and the wall flux rows, energy advection, viscous heating, collisional cooling,
pressure work). The plugins enter as exact pointwise linearisations: a closure is pointwise in
(φ, θ), so its ∂K/∂φ, ∂K/∂θ come from its ``derivatives()`` or from two extra vectorised closure
calls (:meth:`RZDiscretisation.linearised_coefficients`); a wall flux is pointwise in the wall
values (φ_w, θ_w, p_w), linearised by :meth:`Wall.linearisation`. Derivatives with respect to a
closure coefficient are collected per cell and turned into derivatives with respect to that
cell's φ, θ; those with respect to ghost values are then taken back through the ghost rules of
:mod:`granpetsc.hydro.boundaries` in reverse order (the chain rule of ``fill_ghosts``), which
leaves every entry on the row cell's 3×3 neighbours. ∂F/∂Ẋ is diagonal.

Where a term is not differentiable (the donor switch of :func:`~granpetsc.hydro.stencil.
donor_capped` at u = 0, the clips and limiters at their kinks) the derivative of the branch the
state is on is taken. tests/test_jacobian.py checks the assembled matrix against differences of
the residual, entry by entry and on 2 ranks.
"""

import numpy as np
from numba import njit

from granpetsc.hydro.boundaries import fill_ghosts
from granpetsc.hydro.stencil import (K_DUFOUR, K_ETA, K_KAPPA, K_LAMBDA, K_P, K_PHI, K_THETA,
                                     K_ZETA0, K_ZETA_U, NCOEF, NSTRAIN, PHI, S_DIV, S_DUDR,
                                     S_DVDZ, S_ETA_K, S_SHEAR, S_UOR, THETA, U, V, donor_capped,
                                     mass_fluxes, strain_rates)

RELATIVE_STEP = 1.5e-8   # ≈ √ε: forward-difference step of a plugin without derivatives

# A row cell's window: its 3×3 neighbours, offsets −1..1 (index _C + offset). Every term reaches
# them only, and every ghost rule a term's ghost value goes back through reads inside them too.
_C = 1


# ------------------------------------------------------------------ shared derivatives
@njit(cache=True)
def _capped_gradient(left, right, velocity):
    """(∂/∂φ_L, ∂/∂φ_R) of :func:`~granpetsc.hydro.stencil.donor_capped` max(0, min(c, 2φ_d)),
    c = ½(φ_L + φ_R): right derivatives (an increase of each value), the side φ ≥ 0 moves to, so
    an empty donor (φ_d = 0) still has its outflow derivative 2; the donor switch at velocity 0 is
    not differentiated."""
    centre = 0.5 * (left + right)
    donor_is_left = velocity >= 0.0
    donor = left if donor_is_left else right
    if centre <= 2.0 * donor:
        if centre < 0.0:
            return 0.0, 0.0
        other = 0.5 if centre < 2.0 * donor else 0.0
        return (0.5, other) if donor_is_left else (other, 0.5)
    if donor < 0.0:
        return 0.0, 0.0
    return (2.0, 0.0) if donor_is_left else (0.0, 2.0)


@njit(cache=True)
def _radial_mass_flux(W, row, weight, a, b, P, re, J, I):
    """weight · d(r_e φ_e u) of the east face of cell (J+a, I+b) into window row ``row``."""
    JJ, II = J + a, I + b
    u = P[JJ, II, U]
    left, right = P[JJ, II, PHI], P[JJ, II + 1, PHI]
    d_left, d_right = _capped_gradient(left, right, u)
    w = weight * re[II]
    W[row, _C + a, _C + b, PHI] += w * u * d_left
    W[row, _C + a, _C + b + 1, PHI] += w * u * d_right
    W[row, _C + a, _C + b, U] += w * donor_capped(left, right, u)


@njit(cache=True)
def _axial_mass_flux(W, row, weight, a, b, P, J, I):
    """weight · d(φ_n v) of the north face of cell (J+a, I+b) into window row ``row``."""
    JJ, II = J + a, I + b
    v = P[JJ, II, V]
    lower, upper = P[JJ, II, PHI], P[JJ + 1, II, PHI]
    d_lower, d_upper = _capped_gradient(lower, upper, v)
    W[row, _C + a, _C + b, PHI] += weight * v * d_lower
    W[row, _C + a + 1, _C + b, PHI] += weight * v * d_upper
    W[row, _C + a, _C + b, V] += weight * donor_capped(lower, upper, v)


@njit(cache=True)
def _centre_strain(W, row, a, b, g_dudr, g_uor, g_dvdz, irc_cell, idr, idz):
    """Chain rule of the cell-centred ∂u/∂r, u/r, ∂v/∂z of cell (a, b) with the gradients
    ``g_*`` of a term with respect to them."""
    ca, cb = _C + a, _C + b
    half_irc = 0.5 * irc_cell
    W[row, ca, cb, U] += g_dudr * idr + g_uor * half_irc
    W[row, ca, cb - 1, U] += -g_dudr * idr + g_uor * half_irc
    W[row, ca, cb, V] += g_dvdz * idz
    W[row, ca - 1, cb, V] -= g_dvdz * idz


@njit(cache=True)
def _corner_shear(W, WK, row, a, b, g_gamma, g_eta_k, on_axis, idr, idz):
    """Chain rule of the corner shear rate γ = ∂_z u + ∂_r v (0 on the axis) and the corner
    viscosity η_k (mean of the four cells) of corner (a, b)."""
    ca, cb = _C + a, _C + b
    if not on_axis:
        W[row, ca + 1, cb, U] += g_gamma * idz
        W[row, ca, cb, U] -= g_gamma * idz
        W[row, ca, cb + 1, V] += g_gamma * idr
        W[row, ca, cb, V] -= g_gamma * idr
    quarter = 0.25 * g_eta_k
    for da in range(2):
        for db in range(2):
            WK[row, ca + da, cb + db, K_ETA] += quarter


@njit(cache=True)
def _normal_stresses(W, WK, row, a, b, w_rr, w_tt, w_zz, S, K, J, I, irc, idr, idz):
    """weight · d(τ_rr, τ_θθ, τ_zz) of cell (a, b), τ_xx = 2η s_x + (λ_b − ⅔η)∇·u."""
    JJ, II = J + a, I + b
    eta, lam = K[JJ, II, K_ETA], K[JJ, II, K_LAMBDA]
    total = w_rr + w_tt + w_zz
    bulk = total * (lam - (2.0 / 3.0) * eta)
    _centre_strain(W, row, a, b, 2.0 * eta * w_rr + bulk, 2.0 * eta * w_tt + bulk,
                   2.0 * eta * w_zz + bulk, irc[II], idr, idz)
    div = S[S_DIV, JJ, II]
    WK[row, _C + a, _C + b, K_ETA] += (2.0 * (w_rr * S[S_DUDR, JJ, II] + w_tt * S[S_UOR, JJ, II]
                                              + w_zz * S[S_DVDZ, JJ, II])
                                       - (2.0 / 3.0) * total * div)
    WK[row, _C + a, _C + b, K_LAMBDA] += total * div


@njit(cache=True)
def _corner_stress(W, WK, row, weight, a, b, S, axis, J, I, idr, idz):
    """weight · dτ_rz of corner (a, b), τ_rz = η_k γ."""
    JJ, II = J + a, I + b
    _corner_shear(W, WK, row, a, b, weight * S[S_ETA_K, JJ, II], weight * S[S_SHEAR, JJ, II],
                  axis and II == 0, idr, idz)


# ------------------------------------------------------------------ term groups
@njit(cache=True)
def mass(W, P, re, irc, idr, idz, lateral, J, I):
    """Row φ: d[(1/r)∂(rφu)/∂r + ∂(φv)/∂z] (Eq. 3.1); the radial flux only if ``lateral``."""
    if lateral:
        c_r = irc[I] * idr
        _radial_mass_flux(W, PHI, c_r, 0, 0, P, re, J, I)
        _radial_mass_flux(W, PHI, -c_r, 0, -1, P, re, J, I)
    _axial_mass_flux(W, PHI, idz, 0, 0, P, J, I)
    _axial_mass_flux(W, PHI, -idz, -1, 0, P, J, I)


@njit(cache=True)
def radial_momentum(W, WK, P, K, S, xdot_u, rc, irc, ire, idr, idz, axis, phi_floor, J, I):
    """Row u: d[φ_e(∂u/∂t + u·∇u) + ∂p/∂r − (1/r)∂(rτ_rr)/∂r − ∂τ_rz/∂z + τ_θθ/r] (Eq. 3.2)."""
    phi_e = 0.5 * (P[J, I, PHI] + P[J, I + 1, PHI])
    inertia = max(phi_e, phi_floor)
    u0 = P[J, I, U]
    du_r = P[J, I + 1, U] - P[J, I - 1, U]
    du_z = P[J + 1, I, U] - P[J - 1, I, U]
    vbar = 0.25 * (P[J, I, V] + P[J, I + 1, V] + P[J - 1, I, V] + P[J - 1, I + 1, V])
    advection = u0 * du_r * (0.5 * idr) + vbar * du_z * (0.5 * idz)
    if phi_e > phi_floor:
        g = 0.5 * (xdot_u + advection)
        W[U, _C, _C, PHI] += g
        W[U, _C, _C + 1, PHI] += g
    W[U, _C, _C, U] += inertia * du_r * (0.5 * idr)
    W[U, _C, _C + 1, U] += inertia * u0 * (0.5 * idr)
    W[U, _C, _C - 1, U] -= inertia * u0 * (0.5 * idr)
    W[U, _C + 1, _C, U] += inertia * vbar * (0.5 * idz)
    W[U, _C - 1, _C, U] -= inertia * vbar * (0.5 * idz)
    g_v = inertia * 0.25 * du_z * (0.5 * idz)
    W[U, _C, _C, V] += g_v
    W[U, _C, _C + 1, V] += g_v
    W[U, _C - 1, _C, V] += g_v
    W[U, _C - 1, _C + 1, V] += g_v
    WK[U, _C, _C + 1, K_P] += idr
    WK[U, _C, _C, K_P] -= idr
    _normal_stresses(W, WK, U, 0, 1, -rc[I + 1] * ire[I] * idr, 0.5 * ire[I], 0.0, S, K, J, I,
                     irc, idr, idz)
    _normal_stresses(W, WK, U, 0, 0, rc[I] * ire[I] * idr, 0.5 * ire[I], 0.0, S, K, J, I,
                     irc, idr, idz)
    _corner_stress(W, WK, U, -idz, 0, 0, S, axis, J, I, idr, idz)
    _corner_stress(W, WK, U, idz, -1, 0, S, axis, J, I, idr, idz)
    return inertia


@njit(cache=True)
def axial_momentum(W, WK, P, K, S, xdot_v, re, irc, idr, idz, axis, phi_floor,
                   frame_acceleration, lateral, J, I):
    """Row v: d[φ_n(∂v/∂t + u·∇v) + ∂p/∂z − (1/r)∂(rτ_rz)/∂r − ∂τ_zz/∂z + φ_n(1 + z_b''/g)]
    (Eq. 3.2); the radial advection and τ_rz only if ``lateral``."""
    phi_n = 0.5 * (P[J, I, PHI] + P[J + 1, I, PHI])
    inertia = max(phi_n, phi_floor)
    v0 = P[J, I, V]
    dv_r = P[J, I + 1, V] - P[J, I - 1, V]
    dv_z = P[J + 1, I, V] - P[J - 1, I, V]
    ubar = 0.25 * (P[J, I, U] + P[J + 1, I, U] + P[J, I - 1, U] + P[J + 1, I - 1, U])
    advection = ubar * dv_r * (0.5 * idr) + v0 * dv_z * (0.5 * idz)
    g = 0.5 * (1.0 + frame_acceleration)
    if phi_n > phi_floor:
        g += 0.5 * (xdot_v + advection)
    W[V, _C, _C, PHI] += g
    W[V, _C + 1, _C, PHI] += g
    W[V, _C, _C, V] += inertia * dv_z * (0.5 * idz)
    W[V, _C + 1, _C, V] += inertia * v0 * (0.5 * idz)
    W[V, _C - 1, _C, V] -= inertia * v0 * (0.5 * idz)
    WK[V, _C + 1, _C, K_P] += idz
    WK[V, _C, _C, K_P] -= idz
    if lateral:
        W[V, _C, _C + 1, V] += inertia * ubar * (0.5 * idr)
        W[V, _C, _C - 1, V] -= inertia * ubar * (0.5 * idr)
        g_u = inertia * 0.25 * dv_r * (0.5 * idr)
        W[V, _C, _C, U] += g_u
        W[V, _C + 1, _C, U] += g_u
        W[V, _C, _C - 1, U] += g_u
        W[V, _C + 1, _C - 1, U] += g_u
        _corner_stress(W, WK, V, -re[I] * irc[I] * idr, 0, 0, S, axis, J, I, idr, idz)
        _corner_stress(W, WK, V, re[I - 1] * irc[I] * idr, 0, -1, S, axis, J, I, idr, idz)
    _normal_stresses(W, WK, V, 1, 0, 0.0, 0.0, -idz, S, K, J, I, irc, idr, idz)
    _normal_stresses(W, WK, V, 0, 0, 0.0, 0.0, idz, S, K, J, I, irc, idr, idz)
    return inertia


@njit(cache=True)
def _gradient_face(W, WK, weight, a0, b0, a1, b1, inverse_spacing, P, K, dufour, J, I):
    """Row θ: weight · d of the face flux q = −κ̄ Δθ/h − (φμ_φ)‾ Δln φ/h between cells
    (a0, b0) and (a1, b1) (conduction and the Dufour term, Eq. 3.3)."""
    J0, I0, J1, I1 = J + a0, I + b0, J + a1, I + b1
    c0a, c0b, c1a, c1b = _C + a0, _C + b0, _C + a1, _C + b1
    w = weight * inverse_spacing
    kappa = 0.5 * (K[J0, I0, K_KAPPA] + K[J1, I1, K_KAPPA])
    jump = P[J1, I1, THETA] - P[J0, I0, THETA]
    WK[THETA, c0a, c0b, K_KAPPA] -= 0.5 * w * jump
    WK[THETA, c1a, c1b, K_KAPPA] -= 0.5 * w * jump
    W[THETA, c1a, c1b, THETA] -= w * kappa
    W[THETA, c0a, c0b, THETA] += w * kappa
    if dufour:
        mobility = 0.5 * (K[J0, I0, K_DUFOUR] + K[J1, I1, K_DUFOUR])
        log_jump = np.log(K[J1, I1, K_PHI]) - np.log(K[J0, I0, K_PHI])
        WK[THETA, c0a, c0b, K_DUFOUR] -= 0.5 * w * log_jump
        WK[THETA, c1a, c1b, K_DUFOUR] -= 0.5 * w * log_jump
        WK[THETA, c1a, c1b, K_PHI] -= w * mobility / K[J1, I1, K_PHI]
        WK[THETA, c0a, c0b, K_PHI] += w * mobility / K[J0, I0, K_PHI]


@njit(cache=True)
def _wall_value(W, WK, weight, a1, b1, a2, b2, P, K, J, I, component, coefficient):
    """weight · d of the extrapolated wall value (3/2)f_1 − (1/2)min(f_2, 2f_1) of P component
    ``component`` (or of p = K_P when ``coefficient``) from cells 1 = (a1, b1), 2 = (a2, b2)."""
    J1, I1, J2, I2 = J + a1, I + b1, J + a2, I + b2
    if coefficient:
        f1, f2 = K[J1, I1, K_P], K[J2, I2, K_P]
    else:
        f1, f2 = P[J1, I1, component], P[J2, I2, component]
    if f2 < 2.0 * f1:         # right derivatives at the limiter's kink f_2 = 2f_1
        d1, d2 = 1.5, -0.5
    else:
        d1, d2 = (1.5, 0.0) if f2 == 2.0 * f1 else (0.5, 0.0)
    if coefficient:
        WK[THETA, _C + a1, _C + b1, K_P] += weight * d1
        WK[THETA, _C + a2, _C + b2, K_P] += weight * d2
    else:
        W[THETA, _C + a1, _C + b1, component] += weight * d1
        W[THETA, _C + a2, _C + b2, component] += weight * d2


@njit(cache=True)
def _wall_flux(W, WK, weight, lin, k, a2, b2, P, K, J, I):
    """Row θ: weight · d of a wall's heat flux J(φ_w, θ_w, p_w) at wall point ``k`` from its
    linearisation ``lin`` (7, n) (rows 1–3: ∂J/∂φ_w, ∂J/∂θ_w, ∂J/∂p_w); the wall values are
    extrapolated from the row cell and the cell (a2, b2) behind it."""
    _wall_value(W, WK, weight * lin[1, k], 0, 0, a2, b2, P, K, J, I, PHI, False)
    _wall_value(W, WK, weight * lin[2, k], 0, 0, a2, b2, P, K, J, I, THETA, False)
    _wall_value(W, WK, weight * lin[3, k], 0, 0, a2, b2, P, K, J, I, 0, True)


@njit(cache=True)
def heat_conduction(W, WK, P, K, walls, wall_owns, re, irc, idr, idz, dufour, lateral, j, i, ny,
                    nx, J, I):
    """Row θ: d∇·q on the annulus volume, q from :func:`_gradient_face` or, on a wall face the
    block owns (``wall_owns`` = base, lid, side), the wall plugin's flux (Eq. 3.3, 4.1–4.2,
    3.34); the radial faces only if ``lateral``."""
    if lateral:
        east = re[I] * irc[I] * idr
        if wall_owns[2] and i == nx - 1:
            _wall_flux(W, WK, -east, walls[2], j, 0, -1, P, K, J, I)
        else:
            _gradient_face(W, WK, east, 0, 0, 0, 1, idr, P, K, dufour, J, I)
        _gradient_face(W, WK, -re[I - 1] * irc[I] * idr, 0, -1, 0, 0, idr, P, K, dufour, J, I)
    if wall_owns[1] and j == ny - 1:
        _wall_flux(W, WK, -idz, walls[1], i, -1, 0, P, K, J, I)
    else:
        _gradient_face(W, WK, idz, 0, 0, 1, 0, idz, P, K, dufour, J, I)
    if wall_owns[0] and j == 0:
        _wall_flux(W, WK, -idz, walls[0], i, 1, 0, P, K, J, I)
    else:
        _gradient_face(W, WK, -idz, -1, 0, 0, 0, idz, P, K, dufour, J, I)


@njit(cache=True)
def energy_advection(W, P, rflux, zflux, re, irc, idr, idz, lateral, J, I):
    """Row θ: d of (3/2)φu·∇θ in the flux form of
    :func:`granpetsc.hydro.stencil.energy_advection`; the radial part only if ``lateral``."""
    c_r = 0.75 * irc[I] * idr
    c_z = 0.75 * idz
    th = P[J, I, THETA]
    north, south = P[J + 1, I, THETA] - th, th - P[J - 1, I, THETA]
    fe, fw, fn, fs = rflux[J, I], rflux[J, I - 1], zflux[J, I], zflux[J - 1, I]
    if lateral:
        east, west = P[J, I + 1, THETA] - th, th - P[J, I - 1, THETA]
        _radial_mass_flux(W, THETA, c_r * east, 0, 0, P, re, J, I)
        _radial_mass_flux(W, THETA, c_r * west, 0, -1, P, re, J, I)
    _axial_mass_flux(W, THETA, c_z * north, 0, 0, P, J, I)
    _axial_mass_flux(W, THETA, c_z * south, -1, 0, P, J, I)
    if lateral:
        W[THETA, _C, _C + 1, THETA] += c_r * fe
        W[THETA, _C, _C - 1, THETA] -= c_r * fw
    W[THETA, _C + 1, _C, THETA] += c_z * fn
    W[THETA, _C - 1, _C, THETA] -= c_z * fs
    W[THETA, _C, _C, THETA] += (c_r * (fw - fe) if lateral else 0.0) + c_z * (fs - fn)


@njit(cache=True)
def energy_sources(W, WK, K, S, re, irc, idr, idz, axis, first_order, lateral, J, I):
    """Row θ: d of the pressure work p∇·u, minus the viscous heating Φ_v (centre part and the
    annulus-weighted corner shear heating, only if ``lateral``), plus the collisional cooling
    (3/2)φθ(ζ0 + ζ_U∇·u) (Eq. 3.3, 3.9)."""
    eta, lam, p = K[J, I, K_ETA], K[J, I, K_LAMBDA], K[J, I, K_P]
    dudr, uor, dvdz, div = S[S_DUDR, J, I], S[S_UOR, J, I], S[S_DVDZ, J, I], S[S_DIV, J, I]
    common = p + (4.0 / 3.0) * eta * div - 2.0 * lam * div
    phi_theta = 1.5 * K[J, I, K_PHI] * K[J, I, K_THETA]
    rate = K[J, I, K_ZETA0]
    if first_order:
        rate += K[J, I, K_ZETA_U] * div
        common += phi_theta * K[J, I, K_ZETA_U]
        WK[THETA, _C, _C, K_ZETA_U] += phi_theta * div
    _centre_strain(W, THETA, 0, 0, common - 4.0 * eta * dudr, common - 4.0 * eta * uor,
                   common - 4.0 * eta * dvdz, irc[I], idr, idz)
    WK[THETA, _C, _C, K_P] += div
    WK[THETA, _C, _C, K_ETA] -= 2.0 * (dudr * dudr + uor * uor + dvdz * dvdz - div * div / 3.0)
    WK[THETA, _C, _C, K_LAMBDA] -= div * div
    WK[THETA, _C, _C, K_PHI] += 1.5 * K[J, I, K_THETA] * rate
    WK[THETA, _C, _C, K_THETA] += 1.5 * K[J, I, K_PHI] * rate
    WK[THETA, _C, _C, K_ZETA0] += phi_theta
    if not lateral:
        return
    for dj in range(2):
        for di in range(2):
            JJ, II = J - dj, I - di
            w = -0.25 * irc[I] * re[II]
            gamma, eta_k = S[S_SHEAR, JJ, II], S[S_ETA_K, JJ, II]
            _corner_shear(W, WK, THETA, -dj, -di, 2.0 * w * eta_k * gamma, w * gamma * gamma,
                          axis and II == 0, idr, idz)


# ------------------------------------------------------------------ ghost rules in reverse
@njit(cache=True)
def _extrapolation_slopes(f1, f2):
    """(∂/∂f_1, ∂/∂f_2) of the ghost 2f_1 − min(f_2, 2f_1) (right derivatives at the kink
    f_2 = 2f_1: 2 for f_1, 0 for f_2)."""
    return (2.0 if f2 <= 2.0 * f1 else 0.0), (-1.0 if f2 < 2.0 * f1 else 0.0)


@njit(cache=True)
def _reverse_extrapolation(W, a, b, a1, b1, a2, b2, component, f1, f2):
    """Chain rule of the ghost 2f_1 − min(f_2, 2f_1) at window cell (a, b) from cells 1, 2
    (:func:`_extrapolation_slopes`)."""
    d1, d2 = _extrapolation_slopes(f1, f2)
    for row in range(4):
        g = W[row, a, b, component]
        if g != 0.0:
            W[row, a1, b1, component] += d1 * g
            W[row, a2, b2, component] += d2 * g
            W[row, a, b, component] = 0.0


@njit(cache=True)
def _reverse_copy(W, a, b, a1, b1, component, factor):
    """Chain rule of the ghost factor·f_1 (factor 0: a value set to zero)."""
    for row in range(4):
        if factor != 0.0:
            W[row, a1, b1, component] += factor * W[row, a, b, component]
        W[row, a, b, component] = 0.0


@njit(cache=True)
def _reverse_wall_ghost(W, a, b, da, db, normal, tangential, reflection, first, second):
    """Chain rule of a wall's ghost cell (a, b) whose inward neighbours are (a + da, b + db) and
    (a + 2da, b + 2db), with filled values ``first``, ``second`` (4,): tangential velocity the
    first cell's times ``reflection``, φ and θ extrapolated, normal velocity zero."""
    _reverse_copy(W, a, b, a + da, b + db, tangential, reflection)
    for c in (THETA, PHI):
        _reverse_extrapolation(W, a, b, a + da, b + db, a + 2 * da, b + 2 * db, c, first[c],
                               second[c])
    _reverse_copy(W, a, b, a, b, normal, 0.0)


@njit(cache=True)
def _fold_column(W, Pf, reflection, J):
    """The side and axis rules in reverse on a patch of one radial cell (window column 1 the
    cell, 0 the axis ghost, 2 the side-wall ghost): the axis ghost is the cell (φ, θ, v; u = 0),
    the side ghost's φ, θ are 2f − min(f_axis, 2f) with f_axis = f, so ∂/∂f = d₁ + d₂ of
    :func:`_extrapolation_slopes` (1 for f > 0), its v is the cell's times ``reflection``, and u
    is zero on the side face (the cell's own u) and beyond."""
    NY = Pf.shape[0]
    for a in range(W.shape[1]):
        JJ = J - _C + a
        if JJ < 0 or JJ >= NY:
            continue
        for c in (THETA, PHI):
            d1, d2 = _extrapolation_slopes(Pf[JJ, 1, c], Pf[JJ, 1, c])
            slope = d1 + d2
            for row in range(4):
                W[row, a, 1, c] += W[row, a, 0, c] + slope * W[row, a, 2, c]
        for row in range(4):
            W[row, a, 1, V] += W[row, a, 0, V] + reflection * W[row, a, 2, V]
            for b in (0, 2):
                for c in range(4):
                    W[row, a, b, c] = 0.0
            W[row, a, 1, U] = 0.0


@njit(cache=True)
def reverse_ghost_rules(W, Pf, owns, reflections, J, I, column):
    """Take the window ``W`` (rows, 3, 3, 4) of derivatives with respect to the ghost-filled
    patch ``Pf`` around padded cell (J, I) back through :func:`fill_ghosts` (lid, base, side,
    axis: the reverse of their order), so that it holds derivatives with respect to the values
    the rules read. ``owns`` = (axis, side, base, lid), ``reflections`` = (side, base, lid).
    With ``column`` (one radial cell between the axis and the side wall) the side and axis
    rules are taken back together by :func:`_fold_column`."""
    NY, NX = Pf.shape[0], Pf.shape[1]
    size = W.shape[1]
    for side in (3, 2, 1, 0):
        if not owns[side]:
            continue
        if column and side <= 1:
            _fold_column(W, Pf, reflections[0], J)
            break
        if side >= 2:                    # lid, base: the window rows on the ghost rows
            first, last = (NY - 2, NY - 1) if side == 3 else (0, 0)
            for JJ in range(max(first, J - _C), min(last, J + _C) + 1):
                a = JJ - J + _C
                for b in range(size):
                    II = I - _C + b
                    if II < 0 or II >= NX:
                        continue
                    if side == 3:        # lid: ghost row NY − 1, v = 0 on the lid face NY − 2
                        if JJ == NY - 1:
                            _reverse_wall_ghost(W, a, b, -1, 0, V, U, reflections[2],
                                                Pf[JJ - 1, II], Pf[JJ - 2, II])
                        else:
                            _reverse_copy(W, a, b, a, b, V, 0.0)
                    else:                # base: ghost row 0 (its v is the base face's)
                        _reverse_wall_ghost(W, a, b, 1, 0, V, U, reflections[1], Pf[JJ + 1, II],
                                            Pf[JJ + 2, II])
            continue
        first, last = (NX - 2, NX - 1) if side == 1 else (0, 0)
        for II in range(max(first, I - _C), min(last, I + _C) + 1):   # the ghost columns
            b = II - I + _C
            for a in range(size):
                JJ = J - _C + a
                if JJ < 0 or JJ >= NY:
                    continue
                if side == 1:            # side wall: ghost column NX − 1, u = 0 on its face NX − 2
                    if II == NX - 1:
                        _reverse_wall_ghost(W, a, b, 0, -1, U, V, reflections[0], Pf[JJ, II - 1],
                                            Pf[JJ, II - 2])
                    else:
                        _reverse_copy(W, a, b, a, b, U, 0.0)
                else:                    # axis: φ, θ, v even, u = 0
                    _reverse_copy(W, a, b, a, b + 1, V, 1.0)
                    _reverse_copy(W, a, b, a, b + 1, THETA, 1.0)
                    _reverse_copy(W, a, b, a, b + 1, PHI, 1.0)
                    _reverse_copy(W, a, b, a, b, U, 0.0)


# ------------------------------------------------------------------ assembly
@njit(cache=True)
def analytic_blocks(P0, unknown, K, dK_dphi, dK_dtheta, walls, owns, reflections, rc, re, dr,
                    dz, phi_floor, frame_acceleration, dufour, first_order, xdot, shift, radial,
                    blocks):
    """Fill ``blocks`` (ny, nx, 4, 9, 4) [row cell, row comp, neighbour, column comp].

    ``P0`` is the padded patch before the ghost rules, ``unknown`` marks its cells that are
    unknowns of this rank (owned or ghost); ``K`` (NY, NX, NCOEF) and its pointwise derivatives
    are on the ghost-filled patch; every entry of ``blocks`` is written; ``walls`` (3, 7, n) holds the base, lid and side
    linearisations (:meth:`~granpetsc.hydro.boundaries.Wall.linearisation`); ``owns`` = (axis,
    side, base, lid). Neighbour nb = 3(dj + 1) + (di + 1). Without ``radial`` (a 1-D column,
    whose u is no unknown) the u rows are the identity and the radial momentum equation is not
    differentiated (the other rows do not read it). On a column (no ``radial``, one radial cell
    between the axis and the side wall) the radial parts of the other rows are left out too: u
    is zero and, by the axis and slip side rules, v and φ, θ ≥ 0 are the same in the ghost
    columns as in the cell (a side ghost of φ or θ < 0 is 0), so each of them is multiplied by
    u = 0, a zero radial difference or the zero side-wall flux, and their derivatives sum to
    zero through the ghost rules (the ∂/∂u entries are dropped with the u column).
    """
    NY, NX = P0.shape[0], P0.shape[1]
    ny, nx = NY - 2, NX - 2
    axis = owns[0]
    column = not radial and nx == 1 and owns[0] and owns[1]
    lateral = not column
    b_first, b_last = (_C, _C + 1) if column else (0, 2 * _C + 1)   # window columns with WK
    wall_owns = np.array([owns[2], owns[3], owns[1]])
    P = P0.copy()
    fill_ghosts(P, owns, reflections)
    irc, ire, idr, idz = 1.0 / rc, 1.0 / re, 1.0 / dr, 1.0 / dz
    geo = (rc, re, irc, ire, idr, idz)
    S = np.zeros((NSTRAIN, NY, NX))
    strain_rates(P, K, geo, axis, S)
    rflux = np.empty((NY, NX - 1))
    zflux = np.empty((NY - 1, NX))
    mass_fluxes(P, geo, rflux, zflux)
    size = 2 * _C + 1
    W = np.empty((4, size, size, 4))
    WK = np.empty((4, size, size, NCOEF))
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            W[:] = 0.0
            WK[:] = 0.0
            mass(W, P, re, irc, idr, idz, lateral, J, I)
            u_inertia = 0.0
            if radial:
                u_inertia = radial_momentum(W, WK, P, K, S, xdot[j, i, U], rc, irc, ire, idr,
                                            idz, axis, phi_floor, J, I)
            v_inertia = axial_momentum(W, WK, P, K, S, xdot[j, i, V], re, irc, idr, idz, axis,
                                       phi_floor, frame_acceleration, lateral, J, I)
            if P[J, I, PHI] > phi_floor:
                W[THETA, _C, _C, PHI] += 1.5 * xdot[j, i, THETA]
            heat_conduction(W, WK, P, K, walls, wall_owns, re, irc, idr, idz, dufour, lateral, j,
                            i, ny, nx, J, I)
            energy_advection(W, P, rflux, zflux, re, irc, idr, idz, lateral, J, I)
            energy_sources(W, WK, K, S, re, irc, idr, idz, axis, first_order, lateral, J, I)
            for a in range(size):
                for b in range(b_first, b_last):
                    JJ, II = J - _C + a, I - _C + b
                    if JJ < 0 or JJ >= NY or II < 0 or II >= NX:
                        continue
                    for row in range(4):
                        gp, gt = 0.0, 0.0
                        for k in range(NCOEF):
                            g = WK[row, a, b, k]
                            if g != 0.0:
                                gp += g * dK_dphi[JJ, II, k]
                                gt += g * dK_dtheta[JJ, II, k]
                        W[row, a, b, PHI] += gp
                        W[row, a, b, THETA] += gt
            if J <= 1 or J >= NY - 3 or I <= 1 or I >= NX - 3:   # a ghost rule reaches here
                reverse_ghost_rules(W, P, owns, reflections, J, I, column)
            for dj in range(3):
                for di in range(3):
                    nb = 3 * dj + di
                    known = unknown[J + dj - 1, I + di - 1]
                    for row in range(4):
                        for c in range(4):
                            blocks[j, i, row, nb, c] = (W[row, _C + dj - 1, _C + di - 1, c]
                                                        if known else 0.0)
            diag = (1.0, 1.5 * max(P[J, I, PHI], phi_floor), u_inertia, v_inertia)
            if not radial or owns[1] and i == nx - 1:   # u = 0: an algebraic row
                blocks[j, i, U] = 0.0
                blocks[j, i, U, 4, U] = 1.0
                diag = (diag[0], diag[1], 0.0, diag[3])
            if owns[3] and j == ny - 1:   # the lid's v: an algebraic row v = 0
                blocks[j, i, V] = 0.0
                blocks[j, i, V, 4, V] = 1.0
                diag = (diag[0], diag[1], diag[2], 0.0)
            for c in range(4):
                blocks[j, i, c, 4, c] += shift * diag[c]
