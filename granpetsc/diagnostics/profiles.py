"""Post-processing of gathered (natural-order, rank-0) fields: profiles and derived quantities.

Arrays are (nz, nr) cell-centred fields in scaled units; r are the cell-centre radii.
"""

import math

import numpy as np


def radial_average(field, r):
    """Area-weighted radial average ∫ f 2πr dr / (π R²) of an (nz, nr) field, per height."""
    w = np.asarray(r) / np.sum(r)
    return np.asarray(field) @ w


def west_south_faces(u_face, v_face):
    """(u on the west faces, v on the south faces) of every cell from east-face u and north-face v
    (the axis and base faces are zero)."""
    u_west = np.concatenate([np.zeros_like(u_face[:, :1]), u_face[:, :-1]], axis=1)
    v_south = np.concatenate([np.zeros_like(v_face[:1]), v_face[:-1]], axis=0)
    return u_west, v_south


def face_to_centre(u_face, v_face):
    """Cell-centred (u, v) from east-face u and north-face v (axis and base faces are zero)."""
    u_west, v_south = west_south_faces(u_face, v_face)
    return 0.5 * (u_face + u_west), 0.5 * (v_face + v_south)


def continuum_limit_height(z, phi_profile, T_profile):
    """Height z* above which φ(z) stays below the continuum limit √π/(24 T*) (Martin et al. 2005;
    thesis §4.2a: "varies from 6.2d to 8d during the course of a cycle").

    The top of the highest continuum cell, not the first dilute one from the base, so that a bed
    in flight (a dilute gap under it) or a hot dilute layer inside the bed does not read as a
    continuum of height ~0. Returns the lid height (last z edge) if the top cell is a continuum,
    0 if no cell is.
    """
    phi_profile = np.asarray(phi_profile, dtype=float)
    limit = math.sqrt(math.pi) / (24.0 * np.maximum(T_profile, 1e-300))
    dense = np.nonzero(phi_profile >= limit)[0]
    if dense.size == 0:
        return 0.0
    j = int(dense[-1]) + 1
    if j == len(phi_profile):
        return float(z[-1] + 0.5 * (z[-1] - z[-2]))
    # linear interpolation of φ − limit between the last continuum cell and the first dilute one
    f0, f1 = phi_profile[j - 1] - limit[j - 1], phi_profile[j] - limit[j]
    return float(z[j - 1] + (z[j] - z[j - 1]) * f0 / (f0 - f1))


def dilute_sound_speed(T_profile):
    """Dilute sound speed c* = √(5T*/3) (Huntley et al. 2007), per height."""
    return np.sqrt(5.0 * np.maximum(T_profile, 0.0) / 3.0)


def general_sound_speed(phi_profile, T_profile, compressibility):
    """c*² = T*[Z + φZ' + (2/3)Z²] with Z(φ) = p/(ρθ) from ``compressibility(phi)`` (DESIGN §6)."""
    phi = np.asarray(phi_profile, dtype=float)
    h = 1e-6
    Z = compressibility(phi)
    dZ = (compressibility(phi + h) - compressibility(np.maximum(phi - h, 0.0))) / (
        phi + h - np.maximum(phi - h, 0.0))
    return np.sqrt(np.maximum(T_profile, 0.0) * (Z + phi * dZ + (2.0 / 3.0) * Z ** 2))


def cross_derivatives(u_c, v_c, dr, dz):
    """(∂u/∂z, ∂v/∂r) of cell-centred velocities, centred differences (zero along an axis of one
    cell: a column)."""
    dudz = np.gradient(u_c, dz, axis=0) if u_c.shape[0] > 1 else np.zeros_like(u_c)
    dvdr = np.gradient(v_c, dr, axis=1) if v_c.shape[1] > 1 else np.zeros_like(v_c)
    return dudz, dvdr


def vorticity(u_face, v_face, dr, dz):
    """Cell-centred Ω* = ½(∂u/∂z − ∂v/∂r) from staggered velocities (thesis §4.4)."""
    dudz, dvdr = cross_derivatives(*face_to_centre(u_face, v_face), dr, dz)
    return 0.5 * (dudz - dvdr)


def velocity_gradient_squared(u_face, v_face, r, dr, dz):
    """Cell-centred (∇u)² = (∂u/∂r)² + (∂u/∂z)² + (∂v/∂r)² + (∂v/∂z)² + (u/r)², the squared
    Frobenius norm of the axisymmetric velocity gradient (scaled: g/d), whose cycle average thesis
    Fig. 4.11 plots (the viscous-heating term of Eq. 3.3). ∂u/∂r and ∂v/∂z are the staggered
    differences across each cell, ∂u/∂z and ∂v/∂r centred differences of the cell-centred
    velocities, r the cell-centre radii."""
    u_c, v_c = face_to_centre(u_face, v_face)
    u_west, v_south = west_south_faces(u_face, v_face)
    dudr = (u_face - u_west) / dr
    dvdz = (v_face - v_south) / dz
    dudz, dvdr = cross_derivatives(u_c, v_c, dr, dz)
    return dudr ** 2 + dudz ** 2 + dvdr ** 2 + dvdz ** 2 + (u_c / np.asarray(r)) ** 2


def radial_cumulative_gradient(T, r, rows):
    """∫₀^R |∂T*/∂r*| dr* (scaled) averaged over the heights ``rows`` (a boolean mask over z):
    the total radial variation of the temperature, the quantity of thesis Fig. 4.7."""
    T = np.asarray(T)[rows]
    if T.shape[0] == 0 or T.shape[1] < 2:
        return 0.0
    return float(np.mean(np.sum(np.abs(np.diff(T, axis=1)), axis=1)))


def axis_wall_ratio(T, rows):
    """T* of the axis column over T* of the wall column, each averaged over the heights ``rows``
    (thesis §4.4: ≈ 1.4 at phase π on the 38.2 Hz cell)."""
    T = np.asarray(T)[rows]
    wall = float(np.mean(T[:, -1])) if T.size else 0.0
    return float(np.mean(T[:, 0])) / wall if wall > 0 else float("nan")


def at_radius(field, r, r_star):
    """The (nz,) profile of an (nz, nr) field at radius ``r_star`` (linear in r between cell
    centres, the end cells' values beyond them)."""
    field = np.asarray(field)
    return np.array([np.interp(r_star, r, row) for row in field])
