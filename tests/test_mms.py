"""Manufactured solutions for the r–z discretisation (DESIGN §10): 2nd-order solution convergence.

Smooth manufactured fields φ, θ, u, v on [0, R] × [0, H] (R = 2, H = 3 in units of d) that satisfy
the discrete boundary conditions — u = 0 on the axis and side wall, v = 0 on base and lid, φ, θ, v
even in r at the axis; no-slip walls: u = 0 on base and lid, v = 0 on the side; stress-free (slip)
walls: ∂u/∂z = 0 on base and lid, ∂v/∂r = 0 on the side; adiabatic walls: zero normal derivative
of θ; otherwise a test wall plugin that returns the exact heat flux plus a Robin term in the wall
temperature.  The profiles are deliberately not odd/even about the walls, so the reflected ghost
values are only approximate and the boundary closures are really exercised.

The continuous steady operators in cylindrical coordinates (closures.md §2) are derived with
sympy, evaluated at the discrete locations (cell centres for the φ and θ rows, east faces for u,
north faces for v) and handed to :class:`RZDiscretisation` through its ``source`` hook.  The
discrete steady problem is solved with SNES (newtonls + bt, DMDA-coloured FD Jacobian, LU) from the
exact interpolant.  The steady mass equation alone fixes the flow but not the grain count (its
rows sum to zero with u·n = 0 on the walls, so the Jacobian is singular), so the φ row is given the
rate Ẋ_φ = c(φ − φ_exact) (one backward-Euler step of length 1/c from the exact state).  This makes
the Jacobian regular and leaves the truncation error, hence the observed order, unchanged; c is
1 + the strongest compression max(−∇·u) of the manufactured flow, so that the regularised mass
equation c φ + ∇·(φu) = … decays along every streamline (with c < −∇·u at a converging
stagnation corner the continuous problem itself amplifies errors there and the max-norm order of φ
drops to ~1.4 at that corner, whatever the scheme).
"""

import math
import time

import numpy as np
import pytest
import sympy as sp

from granpetsc.grid import PHI, THETA, U, V, Grid
from granpetsc.hydro.discretisation import RZDiscretisation
from granpetsc.hydro.scales import Scales
from granpetsc_walls.adiabatic import AdiabaticWall

from verification_helpers import (DUMMY_GRAINS, UNIT_SCALES, format_table, gathered,
                                  observed_orders, owned_locations, set_owned, steady_solve)

R_CELL, H_CELL = 2.0, 3.0
GRIDS = ((16, 24), (32, 48), (64, 96))   # Δr = Δz = 1/8, 1/16, 1/32
MIN_ORDER = 1.8


# ------------------------------------------------------------------------------ test closure
class MMSClosure:
    """Smooth analytic test closure (SI == scaled with unit scales).

    p = φθ(1 + 2φ), η = (½ + φ)√θ, λ_b = 0.3φ√θ, κ = (1 + φ)√θ, ζ0 = 0.2φ√θ and, unless
    ``first_order=False``, μ_φ = 0.1θ and ζ_U = 0.05.
    """

    name = "mms_test_closure"

    def __init__(self, first_order=True):
        self.first_order = bool(first_order)
        self.zero_terms = frozenset() if first_order else frozenset({"mu_phi", "zeta_U"})

    def formulas(self, phi, th, sqrt):
        out = {"p": phi * th * (1 + 2 * phi), "eta": (0.5 + phi) * sqrt(th),
               "lambda_b": 0.3 * phi * sqrt(th), "kappa": (1 + phi) * sqrt(th),
               "zeta0": 0.2 * phi * sqrt(th)}
        out["mu_phi"] = 0.1 * th if self.first_order else 0 * th
        out["zeta_U"] = 0.05 + 0 * th if self.first_order else 0 * th
        return out

    def coefficients(self, phi, theta):
        phi, theta = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float))
        out = self.formulas(phi, theta, np.sqrt)
        return {k: np.array(np.broadcast_to(v, phi.shape), dtype=float) for k, v in out.items()}


# ------------------------------------------------------------------------ manufactured fields
def _fields(case, r, z):
    """Symbolic φ, θ, u, v of one case as functions of r, z."""
    rho, zeta = r / R_CELL, z / H_CELL
    A = rho ** 2 * (1 - rho ** 2 / 2)           # even in r, A'(R) = 0
    B = 3 * zeta ** 2 - 2 * zeta ** 3             # B'(0) = B'(H) = 0
    theta_adiabatic = 1 + sp.Rational(3, 10) * A * (1 + B) + sp.Rational(1, 5) * B
    if case == "noslip_adiabatic":
        phi = 0.25 + 0.06 * rho ** 2 * (1 - zeta / 2) + 0.04 * sp.cos(sp.pi * zeta) * (1 - 0.3 * rho ** 2)
        theta = theta_adiabatic
        u = 2.0 * rho * (1 - rho ** 2) * zeta * (1 - zeta) * (1 + zeta ** 2)
        v = 1.5 * (1 - rho ** 4) * zeta * (1 - zeta) * (1 + zeta / 2)
    elif case == "noslip_flux_first_order":
        phi = 0.3 - 0.08 * rho ** 2 * zeta + 0.05 * sp.sin(sp.pi * zeta / 2) * (1 + rho ** 2)
        theta = 1.2 + 0.25 * rho ** 2 * (1 - 0.4 * zeta) + 0.2 * zeta ** 2 - 0.1 * rho ** 4 * zeta
        u = -1.8 * rho * (1 - rho ** 2) * (1 + rho ** 2 / 2) * zeta * (1 - zeta) * (1 + zeta ** 2)
        v = 1.2 * (1 - rho ** 2) * (1 + 0.5 * rho ** 2) * zeta * (1 - zeta) * (1 + zeta ** 2 / 2)
    elif case == "slip_adiabatic":
        phi = 0.22 + 0.05 * rho ** 2 * (1 + zeta) + 0.03 * sp.cos(sp.pi * zeta / 2)
        theta = theta_adiabatic
        u = (1.6 * rho * (1 - rho ** 2) * (1 + 0.3 * rho ** 2)
             * (1 + zeta ** 2 - sp.Rational(2, 3) * zeta ** 3))    # ∂u/∂z = 0 on base and lid
        v = 1.2 * (1 + rho ** 2 - rho ** 4 / 2) * zeta * (1 - zeta) * (1 + zeta / 2)
    else:
        raise ValueError(case)
    return phi, theta, u, v


CASES = {
    # case: (first-order closure terms (μ_φ, ζ_U)?, wall kind, velocity condition)
    "noslip_adiabatic": (False, "adiabatic", "no_slip"),
    "noslip_flux_first_order": (True, "flux", "no_slip"),
    "slip_adiabatic": (False, "adiabatic", "slip"),
}


class Manufactured:
    """Exact fields, steady sources (residual layout of RZDiscretisation) and wall fluxes."""

    def __init__(self, case):
        first_order, self.wall_kind, self.velocity_condition = CASES[case]
        self.closure = MMSClosure(first_order=first_order)
        r, z = sp.symbols("r z", positive=True)
        phi, th, u, v = _fields(case, r, z)
        k = self.closure.formulas(phi, th, sp.sqrt)
        p, eta, lam, kap, mu = k["p"], k["eta"], k["lambda_b"], k["kappa"], k["mu_phi"]
        zeta0, zetaU = k["zeta0"], k["zeta_U"]
        d = sp.diff
        div = d(u, r) + u / r + d(v, z)
        trr = 2 * eta * (d(u, r) - div / 3) + lam * div
        ttt = 2 * eta * (u / r - div / 3) + lam * div
        tzz = 2 * eta * (d(v, z) - div / 3) + lam * div
        trz = eta * (d(u, z) + d(v, r))
        divtau_r = d(r * trr, r) / r + d(trz, z) - ttt / r
        divtau_z = d(r * trz, r) / r + d(tzz, z)
        qr = -kap * d(th, r) - mu * d(phi, r)
        qz = -kap * d(th, z) - mu * d(phi, z)
        divq = d(r * qr, r) / r + d(qz, z)
        visc = (2 * eta * (d(u, r) ** 2 + (u / r) ** 2 + d(v, z) ** 2
                           + (d(u, z) + d(v, r)) ** 2 / 2 - div ** 2 / 3) + lam * div ** 2)
        frame = 0  # static cell: z_b'' = 0
        source = {
            PHI: d(r * phi * u, r) / r + d(phi * v, z),
            U: phi * (u * d(u, r) + v * d(u, z)) + d(p, r) - divtau_r,
            V: phi * (u * d(v, r) + v * d(v, z)) + d(p, z) - divtau_z + phi * (1 + frame),
            THETA: (sp.Rational(3, 2) * phi * (u * d(th, r) + v * d(th, z)) + divq + p * div - visc
                    + sp.Rational(3, 2) * phi * th * (zeta0 + zetaU * div)),
        }
        lam_ = lambda e: sp.lambdify((r, z), e, "numpy", cse=True)  # noqa: E731
        self.exact = {PHI: lam_(phi), THETA: lam_(th), U: lam_(u), V: lam_(v)}
        self.source = {c: lam_(e) for c, e in source.items()}
        # energy flux into the gas, −q·n with n the outward normal of the gas
        self.wall_flux = {"base": lam_(qz), "lid": lam_(-qz), "side": lam_(-qr)}
        # individual discrete terms of RZDiscretisation.terms (operator-level checks)
        term_exprs = {
            "div": (div, "centre"),
            "mass": (source[PHI], "centre"),
            "u_advection": (u * d(u, r) + v * d(u, z), "east"),
            "u_momentum": (d(p, r) - divtau_r, "east"),
            "v_advection": (u * d(v, r) + v * d(v, z), "north"),
            "v_momentum": (d(p, z) - divtau_z, "north"),
            "heat_conduction": (divq, "centre"),
            "energy_advection": (sp.Rational(3, 2) * phi * (u * d(th, r) + v * d(th, z)), "centre"),
            "viscous_heating": (visc, "centre"),
            "pressure_work": (p * div, "centre"),
            "dissipation": (sp.Rational(3, 2) * phi * th * (zeta0 + zetaU * div), "centre"),
        }
        self.terms = {name: (lam_(e), where) for name, (e, where) in term_exprs.items()}
        # rate of the φ-row regularisation: 1 + the strongest compression −∇·u of the flow, so that
        # the regularised steady mass equation decays along every streamline (module docstring)
        rs, zs = np.meshgrid(np.linspace(1e-6, R_CELL, 201), np.linspace(0.0, H_CELL, 301))
        min_div = float(np.min(self._eval(self.terms["div"][0], rs, zs)))
        self.shift_rate = 1.0 + max(0.0, -min_div)

    @staticmethod
    def _eval(f, r, z):
        return np.broadcast_to(np.asarray(f(r, z), dtype=float), np.shape(r)).copy()

    def owned_exact(self, grid):
        """Exact interpolant of the owned block: (ny, nx, 4)."""
        (rc, zc), (re, ze), (rn, zn) = owned_locations(grid)
        X = np.empty((grid.ny, grid.nx, 4))
        X[..., PHI] = self._eval(self.exact[PHI], rc, zc)
        X[..., THETA] = self._eval(self.exact[THETA], rc, zc)
        X[..., U] = self._eval(self.exact[U], re, ze)
        X[..., V] = self._eval(self.exact[V], rn, zn)
        if grid.bounds.side:
            X[:, -1, U] = 0.0   # the side-wall face (exact value zero, up to rounding)
        if grid.bounds.lid:
            X[-1, :, V] = 0.0   # the lid face
        return X

    def owned_source(self, grid):
        """Steady continuous residual at the discrete locations of the owned block."""
        (rc, zc), (re, ze), (rn, zn) = owned_locations(grid)
        S = np.empty((grid.ny, grid.nx, 4))
        S[..., PHI] = self._eval(self.source[PHI], rc, zc)
        S[..., THETA] = self._eval(self.source[THETA], rc, zc)
        S[..., U] = self._eval(self.source[U], re, ze)
        S[..., V] = self._eval(self.source[V], rn, zn)
        if grid.bounds.side:
            S[:, -1, U] = 0.0   # algebraic row u = 0
        if grid.bounds.lid:
            S[-1, :, V] = 0.0   # algebraic row v = 0
        return S


class ManufacturedFluxWall:
    """Test wall: exact manufactured heat flux plus a Robin term β(θ_exact − θ_wall).

    The Robin term vanishes for the exact solution but makes the flux depend on the discretisation's
    extrapolated wall temperature, so a wrong extrapolation shows up in the observed order.
    """

    def __init__(self, grid, name, mms, velocity_condition="no_slip", beta=0.5):
        self.grid, self.name, self.mms, self.beta = grid, name, mms, beta
        self.velocity_condition = velocity_condition

    def _positions(self):
        g = self.grid
        if self.name == "base":
            r = g.r_centre[1:-1]
            return r, np.zeros_like(r)
        if self.name == "lid":
            r = g.r_centre[1:-1]
            return r, np.full_like(r, g.height)
        z = g.z_centre[1:-1]
        return np.full_like(z, g.radius), z

    def heat_flux(self, phi, theta, p, t):
        r, z = self._positions()
        exact = Manufactured._eval(self.mms.wall_flux[self.name], r, z)
        theta_exact = Manufactured._eval(self.mms.exact[THETA], r, z)
        return exact + self.beta * (theta_exact - np.asarray(theta, dtype=float))


# ------------------------------------------------------------------------------- machinery
_MMS_CACHE = {}


def manufactured(case):
    if case not in _MMS_CACHE:
        _MMS_CACHE[case] = Manufactured(case)
    return _MMS_CACHE[case]


def build(comm, mms, nr, nz):
    grid = Grid(comm, nr, nz, R_CELL, H_CELL)
    if mms.wall_kind == "adiabatic":
        slip = mms.velocity_condition == "slip"
        walls = {name: AdiabaticWall(DUMMY_GRAINS, None, slip=slip) for name in ("base", "side", "lid")}
    else:
        walls = {name: ManufacturedFluxWall(grid, name, mms, mms.velocity_condition)
                 for name in ("base", "side", "lid")}
    disc = RZDiscretisation(grid, Scales(**UNIT_SCALES), mms.closure, walls, lambda t: 0.0)
    return grid, disc


def solve_case(comm, case, nr, nz):
    """Discrete steady solution of one manufactured case on an nr × nz grid.

    Returns (grid, X, exact natural array (nz, nr, 4), discrete natural array), arrays on all ranks.
    """
    mms = manufactured(case)
    grid, disc = build(comm, mms, nr, nz)
    exact_owned = mms.owned_exact(grid)
    source = mms.owned_source(grid)
    disc.source = lambda t: source
    X = grid.da.createGlobalVec()
    set_owned(grid, X, *(exact_owned[..., c] for c in (PHI, THETA, U, V)))
    Xexact = X.copy()

    def residual(x):
        xdot = np.zeros((grid.ny, grid.nx, 4))
        xdot[..., PHI] = mms.shift_rate * (grid.owned(x)[..., PHI] - exact_owned[..., PHI])
        return disc.residual_arrays(0.0, x, xdot)

    reason, its, fnorm = steady_solve(grid, residual, X)
    assert reason > 0, f"{case} {nr}x{nz}: SNES diverged (reason {reason}, {its} its, |F| {fnorm:.3g})"
    return grid, X, gathered(grid, Xexact), gathered(grid, X)


def error_norms(grid, exact, discrete):
    """r-weighted L2 and max norms of the error of each unknown (side-wall u, lid v excluded)."""
    rc = grid.global_r()
    re = (np.arange(grid.nr) + 1.0) * grid.dr
    weight = {PHI: rc, THETA: rc, U: re, V: rc}
    norms = {}
    for c, name in zip((PHI, THETA, U, V), ("phi", "theta", "u", "v")):
        e = discrete[..., c] - exact[..., c]
        w = np.broadcast_to(weight[c][None, :], e.shape)
        if c == U:
            e, w = e[:, :-1], w[:, :-1]
        if c == V:
            e, w = e[:-1, :], w[:-1, :]
        norms[name] = (math.sqrt(np.sum(w * e ** 2) / np.sum(w)), float(np.max(np.abs(e))))
    return norms


def convergence(comm, case):
    """Errors of the discrete steady solutions on GRIDS; also where the finest-grid maxima sit."""
    h, l2, mx, where = [], {}, {}, {}
    for nr, nz in GRIDS:
        grid, X, exact, discrete = solve_case(comm, case, nr, nz)
        h.append(grid.dr)
        for name, (e2, emax) in error_norms(grid, exact, discrete).items():
            l2.setdefault(name, []).append(e2)
            mx.setdefault(name, []).append(emax)
        for c, name in zip((PHI, THETA, U, V), ("phi", "theta", "u", "v")):
            e = np.abs(discrete[..., c] - exact[..., c])
            j, i = np.unravel_index(np.argmax(e), e.shape)
            where[name] = f"cell (i={i}, j={j}) of {nr}x{nz}"
        X.destroy()
    return h, l2, mx, where


#: Terms whose truncation error is O(h²) up to and including the wall cells (everything that is
#: not a wall-normal derivative of a Dirichlet/Neumann-closed quantity).
SECOND_ORDER_AT_WALLS = ("div", "mass", "u_advection", "v_advection", "energy_advection",
                         "pressure_work", "dissipation")
OPERATOR_GRIDS = ((32, 48), (64, 96), (128, 192))
WALL_MARGIN = 0.25   # "interior": at least this far (in d) from base, lid and side; axis included


def operator_truncation(comm, case):
    """Truncation error of every discrete term of RZDiscretisation.terms at the exact interpolant.

    Returns h and {term: {norm: [error per grid]}} for the r-weighted L2 norm and the max norm
    over the interior, the max over the two columns next to the axis (interior rows; the 1/r terms
    are largest there) and the max over all cells (walls included).
    Collective; every rank gets the same numbers.
    """
    from mpi4py import MPI

    mpi = comm.tompi4py()
    mms = manufactured(case)
    h, table = [], {}
    for nr, nz in OPERATOR_GRIDS:
        grid, disc = build(comm, mms, nr, nz)
        h.append(grid.dr)
        X = grid.da.createGlobalVec()
        ex = mms.owned_exact(grid)
        set_owned(grid, X, *(ex[..., c] for c in (PHI, THETA, U, V)))
        terms = disc.terms(0.0, X)
        centre, east, north = owned_locations(grid)
        loc = {"centre": centre, "east": east, "north": north}
        for name, (f, where) in mms.terms.items():
            r, z = loc[where]
            e = np.abs(terms[name] - Manufactured._eval(f, r, z))
            keep = np.ones(e.shape, bool)      # drop the algebraic wall rows (u at R, v at H)
            if where == "east":
                keep &= r < grid.radius - 0.5 * grid.dr
            if where == "north":
                keep &= z < grid.height - 0.5 * grid.dz
            inner = keep & (r <= grid.radius - WALL_MARGIN) & (z >= WALL_MARGIN) & (
                z <= grid.height - WALL_MARGIN)
            column = np.broadcast_to(grid.xs + np.arange(grid.nx), e.shape)
            axis = inner & (column < 2)
            s2 = mpi.allreduce(float(np.sum(r[inner] * e[inner] ** 2)))
            w = mpi.allreduce(float(np.sum(r[inner])))
            vals = {
                "L2 interior": math.sqrt(s2 / w),
                "max interior": mpi.allreduce(float(e[inner].max(initial=0.0)), op=MPI.MAX),
                "max next to axis": mpi.allreduce(float(e[axis].max(initial=0.0)), op=MPI.MAX),
                "max all": mpi.allreduce(float(e[keep].max(initial=0.0)), op=MPI.MAX),
            }
            for norm, val in vals.items():
                table.setdefault(name, {}).setdefault(norm, []).append(val)
        X.destroy()
    return h, table


# ---------------------------------------------------------------------------------- tests
@pytest.fixture
def comm():
    from petsc4py import PETSc

    return PETSc.COMM_WORLD


@pytest.mark.parametrize("case", list(CASES))
def test_mms_second_order_convergence(comm, case):
    """Discrete steady solutions converge at 2nd order in φ, θ, u, v (L2 and max, walls and axis)."""
    t0 = time.perf_counter()
    h, l2, mx, where = convergence(comm, case)
    table = (f"{case}: h = {h}\n" + format_table(h, {f"L2 {k}": v for k, v in l2.items()})
             + "\n" + format_table(h, {f"max {k}": v for k, v in mx.items()})
             + f"\nfinest-grid max error at {where}"
             + f"\nwall time {time.perf_counter() - t0:.1f} s")
    print(table)
    for norm, errs in (("L2", l2), ("max", mx)):
        for name, e in errs.items():
            orders = observed_orders(h, e)
            assert np.all(np.isfinite(orders)), table
            assert orders[-1] >= MIN_ORDER, f"{norm} {name}: orders {orders}\n{table}"
            assert orders.min() >= MIN_ORDER - 0.2, f"{norm} {name}: orders {orders}\n{table}"


@pytest.mark.parametrize("case", list(CASES))
def test_operator_truncation(comm, case):
    """Every discrete term (divergence, mass flux, advection, stress divergence with the hoop term,
    conduction, viscous heating, pressure work, dissipation) is a 2nd-order approximation of its
    continuous operator away from the walls (≥ 0.25 d), including the cells next to the axis where
    the 1/r terms live.  Terms without a wall-normal derivative stay 2nd order in the wall cells
    too; the others stay bounded there (no-slip stresses O(1), conduction and viscous heating O(h)
    in the wall cells: the usual ghost/flux closures, which still give 2nd-order solutions).
    """
    h, table = operator_truncation(comm, case)
    text = f"{case}: h = {h}\n" + "\n".join(
        format_table(h, {f"{name} {norm}": errs for norm, errs in norms.items()})
        for name, norms in table.items())
    print(text)
    for name, norms in table.items():
        for norm, errs in norms.items():
            if max(errs) < 1e-13:          # exact (the dissipation is a pointwise product)
                continue
            orders = observed_orders(h, errs)
            if norm != "max all" or name in SECOND_ORDER_AT_WALLS:
                assert orders[-1] >= MIN_ORDER, f"{name} {norm}: orders {orders}\n{text}"
            else:
                assert orders[-1] >= -0.1, f"{name} {norm} grows under refinement: {orders}\n{text}"
