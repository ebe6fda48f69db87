"""Post-processing of gathered (natural-order, rank-0) fields: profiles and derived quantities.

Arrays are (nz, nr) cell-centred fields in scaled units; r are the cell-centre radii.
"""

import math

import numpy as np


def radial_average(field, r):
    """Area-weighted radial average ∫ f 2πr dr / (π R²) of an (nz, nr) field, per height."""
    w = np.asarray(r) / np.sum(r)
    return np.asarray(field) @ w


def face_to_centre(u_face, v_face):
    """Cell-centred (u, v) from east-face u and north-face v (axis and base faces are zero)."""
    u_west = np.concatenate([np.zeros_like(u_face[:, :1]), u_face[:, :-1]], axis=1)
    v_south = np.concatenate([np.zeros_like(v_face[:1]), v_face[:-1]], axis=0)
    return 0.5 * (u_face + u_west), 0.5 * (v_face + v_south)


def continuum_limit_height(z, phi_profile, T_profile):
    """Lowest z* where φ(z) drops below the continuum limit √π/(24 T*) (Martin et al. 2005, §4.2).

    Returns the lid height (last z edge) if the whole column stays a continuum.
    """
    limit = math.sqrt(math.pi) / (24.0 * np.maximum(T_profile, 1e-300))
    below = np.nonzero(phi_profile < limit)[0]
    if below.size == 0:
        return float(z[-1] + 0.5 * (z[-1] - z[-2]))
    j = int(below[0])
    if j == 0:
        return 0.0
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


def vorticity(u_face, v_face, dr, dz):
    """Cell-centred Ω* = ½(∂u/∂z − ∂v/∂r) from staggered velocities (thesis §4.4)."""
    u_c, v_c = face_to_centre(u_face, v_face)
    dudz = np.gradient(u_c, dz, axis=0) if u_c.shape[0] > 1 else np.zeros_like(u_c)
    dvdr = np.gradient(v_c, dr, axis=1) if v_c.shape[1] > 1 else np.zeros_like(v_c)   # a column
    return 0.5 * (dudz - dvdr)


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
