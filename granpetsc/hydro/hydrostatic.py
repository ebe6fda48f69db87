"""Discrete hydrostatic column: the exact rest state of the MAC momentum equation.

With u = v = 0 and uniform θ the axial momentum balance on the face between cells j and j+1 is
(p_{j+1} − p_j)/Δz = −½(φ_j + φ_{j+1})(1 + a), a = z_b''/g. Marching it upward from a base value
φ_0 and choosing φ_0 so that the column holds a given solid volume gives the state that the
discretisation keeps at rest to round-off (the well-balanced property, DESIGN §5).

At uniform θ the pressure is a function of φ alone, so one closure call on a dense φ table gives
the march's upward map to ~1e-8; the base value is found on that table, and the column is then
marched once more with the closure itself (a Newton iteration per cell started from the table's
value), its base corrected until the grain count holds to ~1e-14 relative. That costs a few closure
calls per cell instead of hundreds.
"""

import numpy as np

from granpetsc.errors import InputError

PHI_CEILING = 0.6399
TABLE_POINTS = 4097


class _Balance:
    """The face balance p(φ_{j+1}) + hφ_{j+1} = p(φ_j) − hφ_j, h = ½Δz(1 + a), at uniform θ.

    ``pressure(phi, theta)`` is the scaled equation of state; ``table_*`` are its values on
    :data:`TABLE_POINTS` φ in [0, :data:`PHI_CEILING`] (exact at the nodes).
    """

    def __init__(self, theta, dz, pressure, gravity):
        self.theta = theta
        self.half = 0.5 * dz * gravity
        self.pressure = pressure
        self.table_phi = np.linspace(0.0, PHI_CEILING, TABLE_POINTS)
        self.table_p = pressure(self.table_phi, np.full(TABLE_POINTS, theta))
        self.table_lhs = self.table_p + self.half * self.table_phi
        self.table_slope = np.diff(self.table_lhs) / np.diff(self.table_phi)
        if not np.all(self.table_slope > 0.0):
            raise InputError(
                f"the pressure at T* = {theta:.4g} does not increase with φ, so no hydrostatic "
                f"column exists; check the closure or set numerics.initial_temperature higher",
                key="numerics.initial_temperature")

    def lhs(self, phi):
        """p(φ) + hφ with the closure's pressure."""
        return self.pressure(phi, np.full_like(phi, self.theta)) + self.half * phi

    def rhs(self, phi, exact):
        """p(φ) − hφ of the cell below, from the closure or from the table."""
        p = (self.pressure(phi, np.full_like(phi, self.theta)) if exact
             else np.interp(phi, self.table_phi, self.table_p))
        return p - self.half * phi

    def up_table(self, rhs):
        """φ above from the table (linear inverse interpolation; clamped to the table's ends)."""
        return np.interp(rhs, self.table_lhs, self.table_phi)

    def up_exact(self, rhs, guess, iterations=60):
        """φ with lhs(φ) = rhs to round-off: safeguarded Newton from ``guess`` with the table's
        slope (a chord iteration; converges as fast as the table is accurate)."""
        top = self.table_lhs[-1]
        target = np.minimum(rhs, top)
        x = np.clip(guess, 0.0, PHI_CEILING)
        lo, hi = np.zeros_like(x), np.full_like(x, PHI_CEILING)
        for _ in range(iterations):
            f = self.lhs(x) - target
            lo = np.where(f < 0.0, x, lo)
            hi = np.where(f < 0.0, hi, x)
            k = np.clip(np.searchsorted(self.table_phi, x) - 1, 0, TABLE_POINTS - 2)
            newton = x - f / self.table_slope[k]
            inside = (newton >= lo) & (newton <= hi)
            x_new = np.where(inside, newton, 0.5 * (lo + hi))
            if np.all((np.abs(x_new - x) <= 1e-15 * np.abs(x)) | (f == 0.0)):
                return np.where(rhs >= top, PHI_CEILING, x_new)
            x = x_new
        return np.where(rhs >= top, PHI_CEILING, x)

    def march(self, phi_base, nz, exact):
        """Columns φ_j (shape (nz,) + phi_base.shape) from base values; cells above a column's
        top are 0. ``exact``: with the closure (round-off balance), else on the table."""
        phi_base = np.atleast_1d(np.asarray(phi_base, dtype=float))
        columns = np.zeros((nz,) + phi_base.shape)
        columns[0] = phi_base
        floor = self.table_lhs[0]   # lhs(0): nothing above a cell whose rhs is below it
        for j in range(nz - 1):
            below = columns[j]
            rhs = self.rhs(below, exact)
            alive = (rhs > floor) & (below > 0.0)
            if not np.any(alive):
                break
            guess = self.up_table(rhs)
            above = self.up_exact(rhs, guess) if exact else guess
            columns[j + 1] = np.where(alive, above, 0.0)
        return columns


def hydrostatic_column(theta, dz, nz, solid_height, pressure, gravity=1.0):
    """The discrete hydrostatic φ_j (length nz) holding ``solid_height`` = Σ φ_j Δz (scaled)."""
    capacity = PHI_CEILING * dz * nz
    if not 0.0 < solid_height < capacity:
        raise InputError(
            f"the grains need a solid height of {solid_height:.4g} d but the cell holds at most "
            f"{capacity:.4g} d below the lid; raise cell.height or lower grains.count",
            key="cell.height")
    balance = _Balance(theta, dz, pressure, gravity)

    def table_mass(base):
        return balance.march(base, nz, exact=False).sum(axis=0) * dz

    base = _table_base(table_mass, solid_height)
    column = None
    for _ in range(8):   # Newton on the exact column's mass, the slope from the table
        column = balance.march(np.array([base]), nz, exact=True)[:, 0]
        f = column.sum() * dz - solid_height
        if abs(f) <= 1e-14 * solid_height:
            break
        step = 1e-7 * base
        slope = (table_mass(np.array([base + step])) - table_mass(np.array([base - step])))[0]
        slope /= 2.0 * step
        if not slope > 0.0:
            break
        base = float(np.clip(base - f / slope, 0.0, PHI_CEILING))
    held = column.sum() * dz
    if abs(held - solid_height) > 1e-8 * solid_height:
        raise InputError(
            f"no hydrostatic column at T* = {theta:.4g} holds the grains (it holds a solid height "
            f"of {held:.6g} d instead of {solid_height:.6g} d); set numerics.initial_temperature "
            f"higher or raise cell.height", key="numerics.initial_temperature")
    return column


def _table_base(table_mass, solid_height, rounds=3):
    """Base φ_0 whose tabulated column holds ``solid_height``: a bracket from 65 candidates per
    round, then Illinois regula falsi (mass increases with φ_0)."""
    lo, hi = 0.0, PHI_CEILING
    for _ in range(rounds):
        candidates = np.linspace(lo, hi, 65)
        mass = table_mass(candidates)
        k = int(np.clip(np.searchsorted(mass, solid_height), 1, len(candidates) - 1))
        lo, hi = candidates[k - 1], candidates[k]
        f_lo, f_hi = mass[k - 1] - solid_height, mass[k] - solid_height
    side = 0
    base = 0.5 * (lo + hi)
    for _ in range(60):
        base = lo - f_lo * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        f = table_mass(np.array([base]))[0] - solid_height
        if abs(f) <= 1e-15 * solid_height or hi - lo <= 1e-16 * hi:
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
    return base
