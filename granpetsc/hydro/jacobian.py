"""Compiled Jacobian of the r–z residual: dF/dX + shift·dF/dẊ as 3×3-stencil blocks.

The stencil part is differenced in colour batches inside one compiled loop (the 36 colours of the
3×3 × dof stencil that PETSc's -snes_fd_color uses): each colour perturbs every ninth cell's
component, re-applies the ghost rules and re-evaluates the compiled stencil. The plugins stay out
of that loop: a closure is pointwise in (φ, θ) and a wall flux pointwise in the wall values, so
their derivatives come from a few extra vectorised plugin calls (or a closure's own
``derivatives()``) and enter the loop as exact linearisations. ∂F/∂Ẋ is diagonal and exact.
"""

import numpy as np
from numba import njit

from granpetsc.hydro.boundaries import fill_ghosts, wall_values
from granpetsc.hydro.stencil import (NCOEF, NTERMS, PHI, T_ENERGY_INERTIA, T_U_INERTIA,
                                     T_V_INERTIA, THETA, U, V, all_terms, combine_residual)

RELATIVE_STEP = 1.5e-8   # ≈ √ε: forward-difference step relative to max(|x|, 1e-2)


@njit(cache=True)
def _linearised_flux(lin, values, n, out):
    """Wall flux J0 + J_φ δφ_w + J_θ δθ_w + J_p δp_w from a wall linearisation (7, n)."""
    for k in range(n):
        out[k] = (lin[0, k] + lin[1, k] * (values[0, k] - lin[4, k])
                  + lin[2, k] * (values[1, k] - lin[5, k]) + lin[3, k] * (values[2, k] - lin[6, k]))


@njit(cache=True)
def coloured_blocks(P0, unknown, origin, K0, dK_dphi, dK_dtheta, walls, owns, reflections, rc, re,
                    dr, dz, phi_floor, frame_acceleration, dufour, first_order, xdot, shift,
                    blocks):
    """Fill ``blocks`` (ny, nx, 4, 9, 4) [row cell, row comp, neighbour, column comp].

    ``P0`` is the padded patch before the ghost rules, ``unknown`` marks its cells that are
    unknowns of this rank (owned or ghost), ``origin`` = (global row, global column) of padded
    cell (0, 0); ``K0`` and its pointwise derivatives are on the ghost-filled patch; ``walls``
    (3, 7, n) holds the base, lid and side linearisations (index WALL_*: base 0, lid 1,
    side 2); ``owns`` = (axis, side, base, lid).
    """
    NY, NX = P0.shape[0], P0.shape[1]
    ny, nx = NY - 2, NX - 2
    wall_owned = np.array([owns[2], owns[3], owns[1]])
    Pf = P0.copy()
    fill_ghosts(Pf, owns, reflections)
    h = np.zeros((NY, NX, 4))
    colour = np.empty((NY, NX), dtype=np.int64)
    used = np.zeros(9, dtype=np.bool_)   # colours with an unknown (a one-cell-wide patch has 3)
    for J in range(NY):
        for I in range(NX):
            colour[J, I] = (origin[1] + I) % 3 + 3 * ((origin[0] + J) % 3)
            if unknown[J, I]:
                used[colour[J, I]] = True
                for c in range(4):
                    h[J, I, c] = RELATIVE_STEP * max(abs(P0[J, I, c]), 1e-2)
    values = np.empty((3, max(nx, ny)))
    fluxes = np.zeros((3, max(nx, ny)))
    sizes = (nx, nx, ny)
    T = np.empty((NTERMS, ny, nx))
    F0 = np.empty((ny, nx, 4))
    Fb = np.empty((ny, nx, 4))
    raw = np.empty((ny, nx, 4))

    def evaluate(P, K, out):
        for w in range(3):
            if wall_owned[w]:
                wall_values(P, K, w, values)
                _linearised_flux(walls[w], values, sizes[w], fluxes[w])
        all_terms(P, K, rc, re, dr, dz, owns[0], phi_floor, frame_acceleration, dufour,
                  first_order, fluxes[0, :nx], fluxes[1, :nx], fluxes[2, :ny], wall_owned, T)
        combine_residual(T, xdot, raw, owns[1], owns[3], out)

    raw[:] = P0[1:-1, 1:-1]
    evaluate(Pf, K0, F0)
    diag = np.ones((ny, nx, 4))
    for j in range(ny):
        for i in range(nx):
            diag[j, i, THETA] = T[T_ENERGY_INERTIA, j, i]
            diag[j, i, U] = T[T_U_INERTIA, j, i]
            diag[j, i, V] = T[T_V_INERTIA, j, i]
    if owns[1]:
        diag[:, nx - 1, U] = 0.0
    if owns[3]:
        diag[ny - 1, :, V] = 0.0
    blocks[:] = 0.0
    K = K0.copy()
    for cc in range(9):
        if not used[cc]:
            continue
        for comp in range(4):
            P = P0.copy()
            for J in range(NY):
                for I in range(NX):
                    if colour[J, I] == cc:
                        P[J, I, comp] += h[J, I, comp]
            raw[:] = P[1:-1, 1:-1]
            fill_ghosts(P, owns, reflections)
            if comp == PHI or comp == THETA:
                for J in range(NY):
                    for I in range(NX):
                        dphi = P[J, I, PHI] - Pf[J, I, PHI]
                        dth = P[J, I, THETA] - Pf[J, I, THETA]
                        for k in range(NCOEF):
                            K[J, I, k] = K0[J, I, k] + dK_dphi[J, I, k] * dphi + dK_dtheta[J, I, k] * dth
                evaluate(P, K, Fb)
            else:
                evaluate(P, K0, Fb)
            for j in range(ny):
                for i in range(nx):
                    J, I = j + 1, i + 1
                    di = (cc % 3 - (origin[1] + I) % 3 + 4) % 3 - 1
                    dj = (cc // 3 - (origin[0] + J) % 3 + 4) % 3 - 1
                    hc = h[J + dj, I + di, comp]
                    if hc > 0.0:
                        nb = (dj + 1) * 3 + di + 1
                        for r in range(4):
                            blocks[j, i, r, nb, comp] = (Fb[j, i, r] - F0[j, i, r]) / hc
    for j in range(ny):
        for i in range(nx):
            for c in range(4):
                blocks[j, i, c, 4, c] += shift * diag[j, i, c]
