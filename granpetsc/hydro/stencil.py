"""Compiled (numba) stencil of the axisymmetric granular Navier–Stokes equations, one function per term.

Scaled units (:mod:`granpetsc.hydro.scales`), ρ = φ, frame of the shaking cell (closures.md §2,
thesis Eq. 3.1–3.3 with the 3/2 factor restored):

    ∂φ/∂t + (1/r)∂(rφu)/∂r + ∂(φv)/∂z = 0                                           (mass)
    φ(∂u/∂t + u·∇u) = −∂p/∂r + (1/r)∂(rτ_rr)/∂r + ∂τ_rz/∂z − τ_θθ/r                 (radial momentum)
    φ(∂v/∂t + u·∇v) = −∂p/∂z + (1/r)∂(rτ_rz)/∂r + ∂τ_zz/∂z − φ(1 + z_b''/g)         (axial momentum)
    (3/2)φ(∂θ/∂t + u·∇θ) = −∇·q − p∇·u + Φ_v − (3/2)φθ(ζ0 + ζ_U∇·u)                (energy)

with τ = 2ηS̊ + λ_b(∇·u)I, q = −κ∇θ − μ_φ∇φ (conduction + Dufour term) and
Φ_v = 2η[(∂_r u)² + (u/r)² + (∂_z v)² + ½(∂_z u + ∂_r v)² − ⅓(∇·u)²] + λ_b(∇·u)².

Arrays: a *padded patch* ``P`` (NY, NX, 4) = owned block plus one neighbour layer, boundary ghosts
already filled (:mod:`granpetsc.hydro.boundaries`); closure coefficients ``K`` (NY, NX, NCOEF) on the
same cells (indices ``K_*``); owned terms ``T`` (NTERMS, ny, nx) (indices ``T_*``). Padded cell (J, I)
is owned cell (J − 1, I − 1); a face quantity sits at the face stored with its cell (u east, v north).
Geometry ``geo`` = (r_centre, r_east, 1/r_centre, 1/r_east, 1/Δr, 1/Δz) of the padded columns
(products by inverses: divisions are the slow part of a stencil).

The discrete energy budget is consistent by construction: the MAC gradient is the negative
adjoint of the divergence (pressure work), the corner shear heating is shared with the annulus
weights of the momentum stencil (viscous work = viscous heating), and internal-energy advection
uses the mass fluxes. Every function here is pure arithmetic on its arrays and never indexes
outside them.
"""

import numpy as np
from numba import njit

PHI, THETA, U, V = 0, 1, 2, 3

# closure coefficients on the padded patch (scaled units)
K_P, K_ETA, K_LAMBDA, K_KAPPA, K_ZETA0, K_DUFOUR, K_ZETA_U, K_PHI, K_THETA = range(9)
NCOEF = 9

# owned terms
(T_MASS, T_U_ADVECTION, T_U_MOMENTUM, T_U_INERTIA, T_PHI_EAST, T_V_ADVECTION, T_V_MOMENTUM,
 T_V_INERTIA, T_PHI_NORTH, T_BODY_FORCE, T_HEAT_CONDUCTION, T_ENERGY_ADVECTION, T_VISCOUS_HEATING,
 T_DISSIPATION, T_PRESSURE_WORK, T_ENERGY_INERTIA, T_DIV, T_P) = range(18)
NTERMS = 18
TERM_NAMES = ("mass", "u_advection", "u_momentum", "u_inertia_coeff", "phi_east", "v_advection",
              "v_momentum", "v_inertia_coeff", "phi_north", "body_force", "heat_conduction",
              "energy_advection", "viscous_heating", "dissipation", "pressure_work",
              "energy_inertia_coeff", "div", "p")

# strain-rate work array (NSTRAIN, NY, NX)
S_DUDR, S_UOR, S_DVDZ, S_DIV, S_TRR, S_TTT, S_TZZ, S_SHEAR, S_ETA_K, S_TRZ = range(10)
NSTRAIN = 10


@njit(cache=True)
def strain_rates(P, K, geo, axis, S):
    """Cell-centred strain rates and normal stresses, and corner shear stress τ_rz = η_k γ_k.

    Centres (J, I ≥ 1): ∂u/∂r, u/r, ∂v/∂z, ∇·u, τ_rr = 2η∂_r u + (λ_b − ⅔η)∇·u, τ_θθ, τ_zz.
    Corners (r_east[I], z_north[J]), J ≤ NY−2, I ≤ NX−2: γ = ∂_z u + ∂_r v (0 on the axis),
    η_k the mean of the four surrounding cells.
    """
    rc, re, irc, ire, idr, idz = geo
    NY, NX = P.shape[0], P.shape[1]
    S[:] = 0.0
    for J in range(1, NY):
        for I in range(1, NX):
            dudr = (P[J, I, U] - P[J, I - 1, U]) * idr
            uor = 0.5 * (P[J, I, U] + P[J, I - 1, U]) * irc[I]
            dvdz = (P[J, I, V] - P[J - 1, I, V]) * idz
            div = dudr + uor + dvdz
            eta = K[J, I, K_ETA]
            bulk = (K[J, I, K_LAMBDA] - (2.0 / 3.0) * eta) * div
            S[S_DUDR, J, I] = dudr
            S[S_UOR, J, I] = uor
            S[S_DVDZ, J, I] = dvdz
            S[S_DIV, J, I] = div
            S[S_TRR, J, I] = 2.0 * eta * dudr + bulk
            S[S_TTT, J, I] = 2.0 * eta * uor + bulk
            S[S_TZZ, J, I] = 2.0 * eta * dvdz + bulk
    for J in range(NY - 1):
        for I in range(NX - 1):
            shear = (P[J + 1, I, U] - P[J, I, U]) * idz + (P[J, I + 1, V] - P[J, I, V]) * idr
            if axis and I == 0:
                shear = 0.0
            eta_k = 0.25 * (K[J, I, K_ETA] + K[J + 1, I, K_ETA] + K[J, I + 1, K_ETA]
                            + K[J + 1, I + 1, K_ETA])
            S[S_SHEAR, J, I] = shear
            S[S_ETA_K, J, I] = eta_k
            S[S_TRZ, J, I] = eta_k * shear


@njit(cache=True, inline="always")
def donor_capped(left, right, velocity):
    """Face φ of a mass flux: the central value ½(φ_L + φ_R), clipped to [0, 2φ_donor], the
    donor being the cell the flux leaves. An outflow then vanishes with its donor's content and
    a cell with φ ≤ 0 only receives, so the semi-discrete mass balance keeps φ ≥ 0 (issue 9:
    dilute tops went negative); where neighbours differ by less than a factor 3, as in any
    resolved smooth field, the clip is inactive and the flux stays the second-order central
    one."""
    centre = 0.5 * (left + right)
    if not centre == centre:          # NaN stays NaN: the residual's domain check sees it
        return centre
    donor = left if velocity >= 0.0 else right
    return max(0.0, min(centre, 2.0 * donor))


@njit(cache=True)
def mass_fluxes(P, geo, rflux, zflux):
    """Face mass fluxes r_e φ_e u (east faces), φ_n v (north faces), face φ by
    :func:`donor_capped`."""
    rc, re, irc, ire, idr, idz = geo
    NY, NX = P.shape[0], P.shape[1]
    for J in range(NY):
        for I in range(NX - 1):
            u = P[J, I, U]
            rflux[J, I] = re[I] * donor_capped(P[J, I, PHI], P[J, I + 1, PHI], u) * u
    for J in range(NY - 1):
        for I in range(NX):
            v = P[J, I, V]
            zflux[J, I] = donor_capped(P[J, I, PHI], P[J + 1, I, PHI], v) * v


@njit(cache=True)
def cylindrical_divergence(r_flux, z_flux, row, col, geo, out):
    """Owned (1/r)∂(r f_r)/∂r + ∂f_z/∂z on annulus volumes from r-weighted radial face fluxes
    ``r_flux`` (east face of cell (j, i) at [j + row[0], i + col[0]]) and axial face fluxes
    ``z_flux`` (north face at [j + row[1], i + col[1]])."""
    rc, re, irc, ire, idr, idz = geo
    ny, nx = out.shape
    for j in range(ny):
        for i in range(nx):
            jr, ir, jz, iz = j + row[0], i + col[0], j + row[1], i + col[1]
            out[j, i] = ((r_flux[jr, ir] - r_flux[jr, ir - 1]) * (irc[i + 1] * idr)
                         + (z_flux[jz, iz] - z_flux[jz - 1, iz]) * idz)


@njit(cache=True)
def mass_balance(rflux, zflux, geo, T):
    """∇·(φu) = (1/r)∂(rφu)/∂r + ∂(φv)/∂z in conservative form on annulus volumes (Eq. 3.1)."""
    cylindrical_divergence(rflux, zflux, (1, 1), (1, 1), geo, T[T_MASS])


@njit(cache=True)
def radial_momentum(P, K, S, geo, phi_floor, T):
    """Radial momentum on east faces (Eq. 3.2, r): inertia coefficient φ_e, advection u·∇u and
    ∂p/∂r − (1/r)∂(rτ_rr)/∂r − ∂τ_rz/∂z + τ_θθ/r."""
    rc, re, irc, ire, idr, idz = geo
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            phi_e = 0.5 * (P[J, I, PHI] + P[J, I + 1, PHI])
            vbar = 0.25 * (P[J, I, V] + P[J, I + 1, V] + P[J - 1, I, V] + P[J - 1, I + 1, V])
            T[T_PHI_EAST, j, i] = phi_e
            T[T_U_INERTIA, j, i] = max(phi_e, phi_floor)
            T[T_U_ADVECTION, j, i] = (P[J, I, U] * (P[J, I + 1, U] - P[J, I - 1, U]) * (0.5 * idr)
                                      + vbar * (P[J + 1, I, U] - P[J - 1, I, U]) * (0.5 * idz))
            T[T_U_MOMENTUM, j, i] = (
                (K[J, I + 1, K_P] - K[J, I, K_P]) * idr
                - (rc[I + 1] * S[S_TRR, J, I + 1] - rc[I] * S[S_TRR, J, I]) * (ire[I] * idr)
                - (S[S_TRZ, J, I] - S[S_TRZ, J - 1, I]) * idz
                + 0.5 * (S[S_TTT, J, I] + S[S_TTT, J, I + 1]) * ire[I])


@njit(cache=True)
def axial_momentum(P, K, S, geo, phi_floor, frame_acceleration, T):
    """Axial momentum on north faces (Eq. 3.2, z): inertia coefficient φ_n, advection u·∇v,
    ∂p/∂z − (1/r)∂(rτ_rz)/∂r − ∂τ_zz/∂z and the shaking-frame weight φ_n(1 + z_b''/g)."""
    rc, re, irc, ire, idr, idz = geo
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            phi_n = 0.5 * (P[J, I, PHI] + P[J + 1, I, PHI])
            ubar = 0.25 * (P[J, I, U] + P[J + 1, I, U] + P[J, I - 1, U] + P[J + 1, I - 1, U])
            T[T_PHI_NORTH, j, i] = phi_n
            T[T_V_INERTIA, j, i] = max(phi_n, phi_floor)
            T[T_V_ADVECTION, j, i] = (ubar * (P[J, I + 1, V] - P[J, I - 1, V]) * (0.5 * idr)
                                      + P[J, I, V] * (P[J + 1, I, V] - P[J - 1, I, V]) * (0.5 * idz))
            T[T_BODY_FORCE, j, i] = phi_n * (1.0 + frame_acceleration)
            T[T_V_MOMENTUM, j, i] = (
                (K[J + 1, I, K_P] - K[J, I, K_P]) * idz
                - (re[I] * S[S_TRZ, J, I] - re[I - 1] * S[S_TRZ, J, I - 1]) * (irc[I] * idr)
                - (S[S_TZZ, J + 1, I] - S[S_TZZ, J, I]) * idz)


@njit(cache=True)
def add_gradient_flux(coefficient, field, geo, qr, qz):
    """qr, qz −= c_face ∇f on the faces of the owned cells (c_face the mean of the two cells).

    qr (ny, nx+1): radial faces of owned rows; qz (ny+1, nx): axial faces of owned columns;
    ``coefficient`` and ``field`` on the padded cells.
    """
    rc, re, irc, ire, idr, idz = geo
    ny, nxf = qr.shape
    for j in range(ny):
        for f in range(nxf):
            c = 0.5 * (coefficient[j + 1, f] + coefficient[j + 1, f + 1])
            qr[j, f] -= c * (field[j + 1, f + 1] - field[j + 1, f]) * idr
    nyf, nx = qz.shape
    for f in range(nyf):
        for i in range(nx):
            c = 0.5 * (coefficient[f, i + 1] + coefficient[f + 1, i + 1])
            qz[f, i] -= c * (field[f + 1, i + 1] - field[f, i + 1]) * idz


@njit(cache=True)
def conduction_fluxes(P, K, geo, qr, qz):
    """Fourier heat flux q = −κ∇θ (Eq. 3.3/3.8) on the faces of the owned cells (sets qr, qz)."""
    qr[:] = 0.0
    qz[:] = 0.0
    add_gradient_flux(K[:, :, K_KAPPA], P[:, :, THETA], geo, qr, qz)


@njit(cache=True)
def dufour_fluxes(K, geo, qr, qz):
    """Dufour-like flux −μ_φ∇φ written as −(φμ_φ)∇ln φ (closures.md §2), added to qr, qz:
    φμ_φ = θκ0μ* stays finite as φ → 0."""
    add_gradient_flux(K[:, :, K_DUFOUR], np.log(K[:, :, K_PHI]), geo, qr, qz)


@njit(cache=True)
def heat_conduction(qr, qz, geo, T):
    """∇·q = (1/r)∂(r q_r)/∂r + ∂q_z/∂z on annulus volumes (wall faces carry the wall fluxes);
    ``qr`` is weighted by r in place."""
    rc, re, irc, ire, idr, idz = geo
    for j in range(qr.shape[0]):
        for f in range(qr.shape[1]):
            qr[j, f] *= re[f]
    cylindrical_divergence(qr, qz, (0, 1), (1, 0), geo, T[T_HEAT_CONDUCTION])


@njit(cache=True)
def energy_advection(P, rflux, zflux, geo, T):
    """(3/2)φu·∇θ in flux form with the mass fluxes: Σ(3/2)θ∂φ/∂t + this term telescopes, so
    advection neither creates nor destroys internal energy."""
    rc, re, irc, ire, idr, idz = geo
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            th = P[J, I, THETA]
            T[T_ENERGY_ADVECTION, j, i] = 0.75 * (
                (rflux[J, I] * (P[J, I + 1, THETA] - th) + rflux[J, I - 1] * (th - P[J, I - 1, THETA]))
                * (irc[I] * idr)
                + (zflux[J, I] * (P[J + 1, I, THETA] - th) + zflux[J - 1, I] * (th - P[J - 1, I, THETA]))
                * idz)


@njit(cache=True)
def viscous_heating(K, S, geo, T):
    """Φ_v = 2η[(∂_r u)² + (u/r)² + (∂_z v)² − ⅓(∇·u)²] + λ_b(∇·u)² + corner shear heating
    η_kγ_k², each corner's share weighted by its annulus radius so that ΣΦ_v dV is the discrete
    viscous work exactly (closures.md §2)."""
    rc, re, irc, ire, idr, idz = geo
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            corner = 0.0
            for dj in (0, 1):
                for di in (0, 1):
                    gam = S[S_SHEAR, J - dj, I - di]
                    corner += S[S_ETA_K, J - dj, I - di] * gam * gam * re[I - di]
            corner *= 0.25 * irc[I]
            div = S[S_DIV, J, I]
            T[T_VISCOUS_HEATING, j, i] = (
                2.0 * K[J, I, K_ETA] * (S[S_DUDR, J, I] ** 2 + S[S_UOR, J, I] ** 2
                                        + S[S_DVDZ, J, I] ** 2 - div * div / 3.0)
                + corner + K[J, I, K_LAMBDA] * div * div)


@njit(cache=True)
def collisional_cooling(K, S, first_order, T):
    """Collisional dissipation (3/2)φθ(ζ0 + ζ_U∇·u) (Eq. 3.9; ζ_U of the revised Enskog theory)."""
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            rate = K[J, I, K_ZETA0]
            if first_order:
                rate += K[J, I, K_ZETA_U] * S[S_DIV, J, I]
            T[T_DISSIPATION, j, i] = 1.5 * K[J, I, K_PHI] * K[J, I, K_THETA] * rate


@njit(cache=True)
def pressure_work(P, K, S, phi_floor, T):
    """Pressure work p∇·u, the energy-equation inertia coefficient (3/2)φ, ∇·u and p (owned)."""
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            J, I = j + 1, i + 1
            p = K[J, I, K_P]
            T[T_P, j, i] = p
            T[T_DIV, j, i] = S[S_DIV, J, I]
            T[T_PRESSURE_WORK, j, i] = p * S[S_DIV, J, I]
            T[T_ENERGY_INERTIA, j, i] = 1.5 * max(P[J, I, PHI], phi_floor)


@njit(cache=True)
def all_terms(P, K, rc, re, dr, dz, axis, phi_floor, frame_acceleration, dufour, first_order,
              base_flux, lid_flux, side_flux, owns, T):
    """Every owned term ``T`` of the patch; ``owns`` = (base, lid, side) flags of this block, whose
    wall heat fluxes into the gas (``*_flux``) replace the conduction flux on the wall faces."""
    NY, NX = P.shape[0], P.shape[1]
    ny, nx = NY - 2, NX - 2
    geo = (rc, re, 1.0 / rc, 1.0 / re, 1.0 / dr, 1.0 / dz)
    S = np.empty((NSTRAIN, NY, NX))
    strain_rates(P, K, geo, axis, S)
    rflux = np.empty((NY, NX - 1))
    zflux = np.empty((NY - 1, NX))
    mass_fluxes(P, geo, rflux, zflux)
    mass_balance(rflux, zflux, geo, T)
    radial_momentum(P, K, S, geo, phi_floor, T)
    axial_momentum(P, K, S, geo, phi_floor, frame_acceleration, T)
    qr = np.empty((ny, nx + 1))
    qz = np.empty((ny + 1, nx))
    conduction_fluxes(P, K, geo, qr, qz)
    if dufour:
        dufour_fluxes(K, geo, qr, qz)
    if owns[0]:
        qz[0, :] = base_flux          # q_z = +J on the base (J into the gas, +z inward)
    if owns[1]:
        qz[ny, :] = -lid_flux
    if owns[2]:
        qr[:, nx] = -side_flux
    heat_conduction(qr, qz, geo, T)
    energy_advection(P, rflux, zflux, geo, T)
    viscous_heating(K, S, geo, T)
    collisional_cooling(K, S, first_order, T)
    pressure_work(P, K, S, phi_floor, T)


@njit(cache=True)
def positive_step(x, y, volume, mass):
    """Newton step ``y`` (x ← x − y) made positive per cell, in place: φ that would fall below 0
    is set to 0, θ that would fall below θ/10 to θ/10. ``mass`` (3,) receives this block's
    Σ V φ_new over the cells not clipped, the φ mass the clipping added, and whether any φ
    was clipped (see :func:`rescale_phi_step`)."""
    ny, nx = x.shape[0], x.shape[1]
    mass[:] = 0.0
    for j in range(ny):
        for i in range(nx):
            new = x[j, i, PHI] - y[j, i, PHI]
            if new < 0.0:
                y[j, i, PHI] = x[j, i, PHI]
                mass[1] -= new * volume[j, i]
                mass[2] = 1.0
            else:
                mass[0] += new * volume[j, i]
            if x[j, i, THETA] - y[j, i, THETA] < 0.1 * x[j, i, THETA]:
                y[j, i, THETA] = 0.9 * x[j, i, THETA]


@njit(cache=True)
def rescale_phi_step(x, y, factor):
    """Scale every positive new φ (x − y) by ``factor`` (in place): the clipping's added mass
    taken back from the cells that kept theirs, so the step conserves the grains."""
    ny, nx = x.shape[0], x.shape[1]
    for j in range(ny):
        for i in range(nx):
            new = x[j, i, PHI] - y[j, i, PHI]
            if new > 0.0:
                y[j, i, PHI] = x[j, i, PHI] - factor * new


@njit(cache=True)
def combine_residual(T, xdot, raw, side, lid, F):
    """F(t, X, Ẋ) of the four equations from the terms (implicit form F = 0); on the side wall
    (u) and the lid (v) the stored face velocities are algebraic unknowns held at zero."""
    ny, nx = T.shape[1], T.shape[2]
    for j in range(ny):
        for i in range(nx):
            F[j, i, PHI] = xdot[j, i, PHI] + T[T_MASS, j, i]
            F[j, i, U] = (T[T_U_INERTIA, j, i] * (xdot[j, i, U] + T[T_U_ADVECTION, j, i])
                          + T[T_U_MOMENTUM, j, i])
            F[j, i, V] = (T[T_V_INERTIA, j, i] * (xdot[j, i, V] + T[T_V_ADVECTION, j, i])
                          + T[T_V_MOMENTUM, j, i] + T[T_BODY_FORCE, j, i])
            F[j, i, THETA] = (T[T_ENERGY_INERTIA, j, i] * xdot[j, i, THETA]
                              + T[T_ENERGY_ADVECTION, j, i] + T[T_HEAT_CONDUCTION, j, i]
                              + T[T_PRESSURE_WORK, j, i] - T[T_VISCOUS_HEATING, j, i]
                              + T[T_DISSIPATION, j, i])
    if side:
        for j in range(ny):
            F[j, nx - 1, U] = raw[j, nx - 1, U]
    if lid:
        for i in range(nx):
            F[ny - 1, i, V] = raw[ny - 1, i, V]


def new_terms(P):
    """An owned terms array for padded patch ``P``."""
    return np.empty((NTERMS, P.shape[0] - 2, P.shape[1] - 2))


@njit(cache=True)
def closure_inputs(P, phi_floor, phi_ceiling, theta_floor, theta_scale, phi, theta_si):
    """The closure's arguments on the padded patch: φ clipped to [floor, ceiling] and θ ≥ floor
    converted to SI (m²/s²) by ``theta_scale``."""
    NY, NX = P.shape[0], P.shape[1]
    for J in range(NY):
        for I in range(NX):
            phi[J, I] = min(max(P[J, I, PHI], phi_floor), phi_ceiling)
            theta_si[J, I] = max(P[J, I, THETA], theta_floor) * theta_scale


@njit(cache=True)
def pack_coefficients(p, eta, lambda_b, kappa, zeta0, mu_phi, zeta_u, phi, theta_si, scale, K):
    """Closure output (SI) → scaled coefficient array ``K`` (..., NCOEF).

    ``scale`` = (pressure, viscosity, rate, heat flux × length, θ) scales; ``mu_phi`` and
    ``zeta_u`` may be empty (the closure has no such term): their entries are then 0. The
    Dufour entry is φμ_φ (closures.md §2).
    """
    n = p.size
    Kf = K.reshape(n, NCOEF)
    pf, ef, lf, kf, zf = p.ravel(), eta.ravel(), lambda_b.ravel(), kappa.ravel(), zeta0.ravel()
    phif, thf = phi.ravel(), theta_si.ravel()
    muf, zuf = mu_phi.ravel(), zeta_u.ravel()
    for k in range(n):
        Kf[k, K_P] = pf[k] / scale[0]
        Kf[k, K_ETA] = ef[k] / scale[1]
        Kf[k, K_LAMBDA] = lf[k] / scale[1]
        Kf[k, K_KAPPA] = kf[k] / scale[1]
        Kf[k, K_ZETA0] = zf[k] / scale[2]
        Kf[k, K_DUFOUR] = phif[k] * muf[k] / scale[3] if muf.size else 0.0
        Kf[k, K_ZETA_U] = zuf[k] if zuf.size else 0.0
        Kf[k, K_PHI] = phif[k]
        Kf[k, K_THETA] = thf[k] / scale[4]


@njit(cache=True)
def pack_derivatives(columns, d_phi_si, d_theta_si, units, phi, theta, phi_floor, phi_ceiling,
                     theta_floor, theta_scale, K, d_phi, d_theta):
    """A closure's declared derivatives (SI) → scaled ∂K/∂φ, ∂K/∂θ (..., NCOEF) with the floors'
    chain rule (0 where a floor or the ceiling holds φ or θ); K columns without a derivative 0.

    ``d_*_si[m]`` is the derivative of K column ``columns[m]``, whose scale is ``units[m]``, on
    the floored arguments (φ, θ [m²/s²] of ``K``); ``phi``, ``theta`` are the unfloored scaled
    values. The Dufour column holds φμ_φ: its derivatives take the product rule.
    """
    n = phi.size
    Kf = K.reshape(n, NCOEF)
    dpf, dtf = d_phi.reshape(n, NCOEF), d_theta.reshape(n, NCOEF)
    phif, thf = phi.ravel(), theta.ravel()
    dps, dts = d_phi_si.reshape(columns.size, n), d_theta_si.reshape(columns.size, n)
    for k in range(n):
        free_phi = 1.0 if phi_floor < phif[k] < phi_ceiling else 0.0
        free_theta = 1.0 if thf[k] > theta_floor else 0.0
        for c in range(NCOEF):
            dpf[k, c] = 0.0
            dtf[k, c] = 0.0
        dpf[k, K_PHI] = free_phi
        dtf[k, K_THETA] = free_theta
        phic = Kf[k, K_PHI]
        for m in range(columns.size):
            c = columns[m]
            dp, dt = dps[m, k], dts[m, k]
            if c == K_DUFOUR:   # d(φμ_φ) = μ_φ dφ + φ dμ_φ, μ_φ in SI
                dp = Kf[k, K_DUFOUR] * units[m] / phic + phic * dp
                dt = phic * dt
            dpf[k, c] = dp * (free_phi / units[m])
            dtf[k, c] = dt * (free_theta * (theta_scale / units[m]))


@njit(cache=True)
def residual_from_terms(T, xdot, raw, owns, phi_max, F):
    """Residual ``F`` of the owned terms ``T`` (:func:`combine_residual`); ``owns`` = (base, lid,
    side). Returns False (and F = NaN) when the state is outside the closure's domain
    (φ ≥ ``phi_max``) or F is not finite, so that SNES/TS reject the step and retry."""
    combine_residual(T, xdot, raw, owns[2], owns[1], F)
    ok = True
    for j in range(raw.shape[0]):
        for i in range(raw.shape[1]):
            if raw[j, i, PHI] >= phi_max:
                ok = False
            for c in range(4):
                if not np.isfinite(F[j, i, c]):
                    ok = False
    if not ok:
        F[:] = np.nan
    return ok
