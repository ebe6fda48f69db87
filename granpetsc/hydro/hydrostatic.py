"""Discrete hydrostatic column: the exact rest state of the MAC momentum equation.

With u = v = 0 and uniform θ the axial momentum balance on the face between cells j and j+1 is
(p_{j+1} − p_j)/Δz = −½(φ_j + φ_{j+1})(1 + a), a = z_b''/g. Marching it upward from a base value
φ_0 and choosing φ_0 so that the column holds a given solid volume gives the state that the
discretisation keeps at rest to round-off (the well-balanced property, DESIGN §5).
"""

import numpy as np

from granpetsc.errors import InputError

PHI_CEILING = 0.6399


def _solve_monotone(fun, target, lo, hi, guess, iterations=60):
    """Vectorised safeguarded Newton for fun(x) = target, fun increasing on [lo, hi], from
    ``guess`` (clipped into the interval).

    Targets outside [fun(lo), fun(hi)] give the nearer end of the interval.
    """
    lo = np.full_like(target, lo)
    hi = np.full_like(target, hi)
    f_lo, f_hi = fun(lo), fun(hi)
    target = np.clip(target, f_lo, f_hi)
    x = np.clip(guess, lo, hi)
    for _ in range(iterations):
        f = fun(x) - target
        lo = np.where(f < 0.0, x, lo)
        hi = np.where(f < 0.0, hi, x)
        step = 1e-7 * np.maximum(x, 1e-6)
        slope = (fun(x + step) - target - f) / step
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - f / slope
        inside = np.isfinite(newton) & (newton >= lo) & (newton <= hi)
        x_new = np.where(inside, newton, 0.5 * (lo + hi))
        if np.all((np.abs(x_new - x) <= 1e-15 * np.abs(x)) | (f == 0.0)):
            return x_new
        x = x_new
    return x


def march(phi_base, theta, dz, nz, pressure, gravity=1.0):
    """Columns φ_j (shape (nz,) + phi_base.shape) from base values by the discrete balance.

    ``pressure(phi, theta)`` is the scaled equation of state; cells above a column's top are 0.
    """
    phi_base = np.atleast_1d(np.asarray(phi_base, dtype=float))
    columns = np.zeros((nz,) + phi_base.shape)
    columns[0] = phi_base
    half = 0.5 * dz * gravity
    theta_arr = np.full_like(phi_base, theta)

    def lhs(x):
        return pressure(x, theta_arr) + half * x

    for j in range(nz - 1):
        rhs = pressure(columns[j], theta_arr) - half * columns[j]
        positive = rhs > lhs(np.zeros_like(rhs))
        # the cell below is a close guess: Newton then needs a few iterations, not a bisection
        nxt = _solve_monotone(lhs, rhs, 0.0, PHI_CEILING, guess=columns[j])
        columns[j + 1] = np.where(positive & (columns[j] > 0), nxt, 0.0)
    return columns


def hydrostatic_column(theta, dz, nz, solid_height, pressure, gravity=1.0, rounds=2):
    """The discrete hydrostatic φ_j (length nz) holding ``solid_height`` = Σ φ_j Δz (scaled)."""
    capacity = PHI_CEILING * dz * nz
    if not 0.0 < solid_height < capacity:
        raise InputError(
            f"the grains need a solid height of {solid_height:.4g} d but the cell holds at most "
            f"{capacity:.4g} d below the lid; raise cell.height or lower grains.count",
            key="cell.height")
    lo, hi = 0.0, PHI_CEILING
    for _ in range(rounds):
        candidates = np.linspace(lo, hi, 65)
        mass = march(candidates, theta, dz, nz, pressure, gravity).sum(axis=0) * dz
        k = int(np.clip(np.searchsorted(mass, solid_height), 1, len(candidates) - 1))
        lo, hi = candidates[k - 1], candidates[k]
        mass_lo, mass_hi = mass[k - 1], mass[k]
    # Illinois regula falsi on the base value: the mass to ~1e-14 relative even when dilute
    f_lo, f_hi = mass_lo - solid_height, mass_hi - solid_height
    side = 0
    column = None
    for _ in range(40):
        base = lo - f_lo * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        column = march(np.array([base]), theta, dz, nz, pressure, gravity)[:, 0]
        f = column.sum() * dz - solid_height
        if abs(f) <= 1e-14 * solid_height or hi - lo <= 1e-16 * hi:
            break
        if (f < 0.0) == (f_lo < 0.0):
            lo, f_lo = base, f
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = base, f
            if side == 1:
                f_lo *= 0.5
            side = 1
    held = column.sum() * dz
    if abs(held - solid_height) > 1e-8 * solid_height:
        raise InputError(
            f"no hydrostatic column at T* = {theta:.4g} holds the grains (it holds a solid height "
            f"of {held:.6g} d instead of {solid_height:.6g} d); set numerics.initial_temperature "
            f"higher or raise cell.height", key="numerics.initial_temperature")
    return column
