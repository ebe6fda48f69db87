"""Discrete hydrostatic column: the exact rest state of the MAC momentum equation.

With u = v = 0 and uniform θ the axial momentum balance on the face between cells j and j+1 is
(p_{j+1} − p_j)/Δz = −½(φ_j + φ_{j+1})(1 + a), a = z_b''/g. Marching it upward from a base value
φ_0 and choosing φ_0 so that the column holds a given solid volume gives the state that the
discretisation keeps at rest to round-off (the well-balanced property, DESIGN §5).

At uniform θ the pressure is a function of φ alone, so one closure call on a dense φ table gives
the march's upward map to ~1e-8 (a compiled march); the base value is found on that table. The
tabulated column is then the start of a Newton iteration on the whole column at once, the face
balances and the grain count together (a lower-bidiagonal system bordered by the mass row), one
closure call per iteration, until the balance holds to round-off and the grain count to ~1e-14.
"""

import logging

import numpy as np
from numba import njit

from granpetsc.errors import InputError

log = logging.getLogger("granpetsc.hydro")

PHI_CEILING = 0.6399
#: φ nodes of the march's table (exact at the nodes; 1025 nodes were too coarse for cold, dense
#: beds, tests/test_hydrostatic.py::test_cold_dense_column_balances)
TABLE_POINTS = 4097
#: base values tried to bracket the one that holds the grains (see :func:`_table_base`): 17
#: against 65, at most 7 marches after the bracket instead of 6 on the hydrodynamic scenes of
#: configs/, the same columns to 1.4e-16 (12 of the 16 bitwise), an initial state in 0.26-0.36
#: ms instead of 0.27-0.55 ms (0.84 against 0.93 with Garzó-Dufty; fastest of 30)
BRACKET_CANDIDATES = 17
#: relative step of the pressure's forward difference in the column's Newton iteration
SLOPE_STEP = 1e-7
#: Newton iterations of the whole column before :func:`hydrostatic_column` reports it unconverged
NEWTON_ITERATIONS = 40
EPS = np.finfo(float).eps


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
        self.floor = self.table_lhs[0]   # lhs(0): nothing above a cell whose rhs is below it
        if not np.all(np.diff(self.table_lhs) > 0.0):
            raise InputError(
                f"the pressure at T* = {theta:.4g} does not increase with φ, so no hydrostatic "
                f"column exists; check the closure or set numerics.initial_temperature higher",
                key="numerics.initial_temperature")

    def table_march(self, phi_base, nz):
        """Columns φ_j (shape (nz, k)) from k base values on the table; 0 above a column's top."""
        return _table_march(np.atleast_1d(np.asarray(phi_base, dtype=float)), nz,
                            self.table_phi, self.table_p, self.table_lhs, self.half)

    def up_table(self, rhs):
        """φ above from the table (linear inverse interpolation; clamped to the table's ends)."""
        return np.interp(rhs, self.table_lhs, self.table_phi)

    def pressure_and_slope(self, phi):
        """p(φ) and dp/dφ (forward difference, step :data:`SLOPE_STEP` φ) in one closure call."""
        step = SLOPE_STEP * np.maximum(phi, 1e-300)
        both = self.pressure(np.concatenate((phi, phi + step)), np.full(2 * phi.size, self.theta))
        p = both[:phi.size]
        return p, (both[phi.size:] - p) / step


@njit(cache=True)
def _interp(x, xp, fp):
    """np.interp(x, xp, fp) of one x on increasing xp (clamped to the ends), by bisection."""
    if x <= xp[0]:
        return fp[0]
    if x >= xp[-1]:
        return fp[-1]
    lo, hi = 0, xp.size - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - xp[lo]) / (xp[hi] - xp[lo])
    return fp[lo] + w * (fp[hi] - fp[lo])


@njit(cache=True)
def _table_march(phi_base, nz, table_phi, table_p, table_lhs, half):
    """φ_{j+1} = lhs⁻¹(rhs(φ_j)) on the table (linear interpolation), column by column; p(φ)
    read off the uniform φ nodes directly."""
    columns = np.zeros((nz, phi_base.size))
    floor = table_lhs[0]
    last = table_phi.size - 1
    spacing = table_phi[last] / last
    for k in range(phi_base.size):
        below = phi_base[k]
        columns[0, k] = below
        for j in range(nz - 1):
            i = min(max(int(below / spacing), 0), last - 1)
            w = min(max((below - table_phi[i]) / spacing, 0.0), 1.0)
            rhs = table_p[i] + w * (table_p[i + 1] - table_p[i]) - half * below
            if not (rhs > floor and below > 0.0):
                break
            below = _interp(rhs, table_lhs, table_phi)
            columns[j + 1, k] = below
    return columns


@njit(cache=True)
def _bordered_step(residual, lhs_slope, rhs_slope):
    """The face balances' Newton step lhs'_{j+1} δ_{j+1} − rhs'_j δ_j = −R_j (j < m − 1,
    m = lhs_slope.size) as δ = a + δ_0 b, by forward substitution (a_0 = 0, b_0 = 1)."""
    m = lhs_slope.size
    a, b = np.zeros(m), np.zeros(m)
    b[0] = 1.0
    for j in range(m - 1):
        a[j + 1] = (-residual[j] + rhs_slope[j] * a[j]) / lhs_slope[j + 1]
        b[j + 1] = rhs_slope[j] * b[j] / lhs_slope[j + 1]
    return a, b


def _top(balance, column, p):
    """Number of rows the march keeps nonzero above row 0 of ``column`` (pressures ``p``): the
    first row whose rhs p − hφ is not above lhs(0), or whose φ is not positive, is the top."""
    rhs = p - balance.half * column
    dead = ~((rhs > balance.floor) & (column > 0.0))
    return int(np.argmax(dead)) + 1 if dead.any() else column.size + 1


def face_imbalance(column, theta, dz, pressure, gravity=1.0):
    """Largest relative residual of the face balances p_{j+1} + hφ_{j+1} = p_j − hφ_j,
    h = ½Δz·gravity, over the faces below the top of ``column`` (0 for fewer than two rows)."""
    top = int(np.count_nonzero(column))
    if top < 2:
        return 0.0
    phi = column[:top]
    p = pressure(phi, np.full(top, theta))
    half = 0.5 * dz * gravity
    lhs, rhs = p[1:] + half * phi[1:], p[:-1] - half * phi[:-1]
    return float(np.max(np.abs(lhs - rhs) / (lhs + p[:-1] + half * phi[:-1])))


def hydrostatic_column(theta, dz, nz, solid_height, pressure, gravity=1.0, report=True):
    """The discrete hydrostatic φ_j (length nz) holding ``solid_height`` = Σ φ_j Δz (scaled).

    A column whose Newton iteration did not reach round-off in :data:`NEWTON_ITERATIONS` is
    still returned (it holds the grains; the solver balances it), with a warning giving its
    face imbalance (:func:`face_imbalance`) if ``report`` (False on all ranks but one)."""
    capacity = PHI_CEILING * dz * nz
    if not 0.0 < solid_height < capacity:
        raise InputError(
            f"the grains need a solid height of {solid_height:.4g} d but the cell holds at most "
            f"{capacity:.4g} d below the lid; raise cell.height or lower grains.count",
            key="cell.height")
    balance = _Balance(theta, dz, pressure, gravity)

    def table_mass(base):
        return balance.table_march(base, nz).sum(axis=0) * dz

    column = balance.table_march(_table_base(table_mass, solid_height), nz)[:, 0]
    converged = _newton_column(balance, column, dz, solid_height)
    held = column.sum() * dz
    if abs(held - solid_height) > 1e-8 * solid_height:
        raise InputError(
            f"no hydrostatic column at T* = {theta:.4g} holds the grains (it holds a solid height "
            f"of {held:.6g} d instead of {solid_height:.6g} d); set numerics.initial_temperature "
            f"higher or raise cell.height", key="numerics.initial_temperature")
    if not converged and report:
        log.warning(
            "the hydrostatic initial column at T* = %.4g did not converge in %d Newton "
            "iterations: its face balances hold to %.2g (relative) instead of round-off, so it "
            "is not exactly at rest; the run starts from it (a steady solve or the first steps "
            "balance it). A higher numerics.initial_temperature gives a less stiff column.",
            theta, NEWTON_ITERATIONS, face_imbalance(column, theta, dz, pressure, gravity))
    return column


def _newton_column(balance, column, dz, solid_height):
    """Newton on the whole ``column`` (in place, from the tabulated one): the face balances of
    its rows 0..m−1 and the mass row Δz Σ φ_j = ``solid_height``, one closure call per iteration;
    the top (rows above it 0) moved as the march would put it. The base stays in
    [0, :data:`PHI_CEILING`]: where no base there holds the grains, the column is the one at
    that end (the caller's mass check refuses it). Returns False when
    :data:`NEWTON_ITERATIONS` iterations end without a step below round-off."""
    nz = column.size
    m = int(np.count_nonzero(column)) or 1        # rows 0..m−1 hold grains
    for _ in range(NEWTON_ITERATIONS):
        phi = column[:m]
        p, slope = balance.pressure_and_slope(phi)
        top = min(_top(balance, phi, p), nz)
        if top < m:                   # the march stops below row m: clear the rows above
            column[top:] = 0.0
            m = top
            continue
        if top > m:                   # row m holds grains: start it and those above on the table
            above = balance.up_table(p[-1] - balance.half * phi[-1])
            column[m:] = balance.table_march(above, nz - m)[:, 0]
            m += int(np.count_nonzero(column[m:]))
            continue
        weight = balance.half * phi
        lhs, rhs, lhs_slope = p + weight, p - weight, slope + balance.half
        a, b = _bordered_step(lhs[1:] - rhs[:-1], lhs_slope, slope - balance.half)
        if not b.sum() > 0.0:         # the grain count does not grow with the base value:
            return False               # no Newton step (the caller's mass check decides)
        base_step = (solid_height / dz - phi.sum() - a.sum()) / b.sum()   # Δz Σ(φ + δ) = H
        base_step = min(max(phi[0] + base_step, 0.0), PHI_CEILING) - phi[0]
        step = a + base_step * b
        phi += step
        np.clip(phi, 0.0, PHI_CEILING, out=phi)
        # converged when every step is below the round-off of the face balance it solves
        noise = 1e-15 * phi
        noise[1:] += 4.0 * EPS * (lhs[1:] + p[:-1] + weight[:-1]) / lhs_slope[1:]
        if np.all(np.abs(step) <= noise):
            return True
    return False


def _table_base(table_mass, solid_height, rounds=1):
    """Base φ_0 whose tabulated column holds ``solid_height``: a bracket from
    :data:`BRACKET_CANDIDATES` candidates per round, then Illinois regula falsi (mass increases
    with φ_0)."""
    lo, hi = 0.0, PHI_CEILING
    for _ in range(rounds):
        candidates = np.linspace(lo, hi, BRACKET_CANDIDATES)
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
