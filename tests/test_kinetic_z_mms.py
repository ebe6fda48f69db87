"""Manufactured solution of the 1-D column ``kinetic_z``: 2nd-order solution convergence.

Smooth φ(z), θ(z), v(z) on [0, H] (H = 3 d) with v = 0 on base and lid, the analytic test closure
of tests/test_mms.py with its first-order terms (Dufour μ_φ, ζ_U), and on base and lid the test
wall that returns the exact heat flux plus a Robin term in the extrapolated wall temperature
(tests/test_mms.py). The continuous steady column operators (closures.md §2 with u = 0, ∂/∂r = 0)

    mass      d(φv)/dz
    momentum  φ v v' + p' − d/dz[(4η/3 + λ_b) v'] + φ
    energy    (3/2)φ v θ' + d/dz(−κθ' − μ_φ φ') + p v' − (4η/3 + λ_b) v'² + (3/2)φθ(ζ0 + ζ_U v')

are derived with sympy and handed to the column's discretisation as its source; the discrete
steady problem is solved by SNES from the exact interpolant, the φ row regularised as in
tests/test_mms.py (Ẋ_φ = c(φ − φ_exact)). Runs serially and under mpiexec -n 2.
"""

import math

import numpy as np
import pytest
import sympy as sp

from granpetsc.grid import PHI, THETA, V
from granpetsc.hydro.column import COLUMN_COMPONENTS, ColumnDiscretisation, ColumnGrid
from granpetsc.hydro.scales import Scales
from granpetsc_walls.adiabatic import AdiabaticWall
from test_mms import MMSClosure, ManufacturedFluxWall
from verification_helpers import (DUMMY_GRAINS, UNIT_SCALES, bcast, format_table,
                                  observed_orders, steady_solve)

HEIGHT = 3.0
GRIDS = (24, 48, 96)          # Δz = 1/8, 1/16, 1/32
MIN_ORDER = 1.8


class ManufacturedColumn:
    """Exact fields, steady sources and wall fluxes as functions of (r, z) (r unused)."""

    def __init__(self):
        self.closure = MMSClosure(first_order=True)
        r, z = sp.symbols("r z", positive=True)
        zeta = z / HEIGHT
        phi = 0.25 + 0.05 * sp.cos(sp.pi * zeta) + 0.03 * zeta
        th = 1.1 + 0.3 * zeta ** 2 - 0.15 * zeta ** 3 + 0.05 * sp.sin(2 * zeta)
        v = 1.2 * zeta * (1 - zeta) * (1 + zeta / 2)
        k = self.closure.formulas(phi, th, sp.sqrt)
        d = sp.diff
        stress = (sp.Rational(4, 3) * k["eta"] + k["lambda_b"]) * d(v, z)
        q = -k["kappa"] * d(th, z) - k["mu_phi"] * d(phi, z)
        source = {
            PHI: d(phi * v, z),
            V: phi * v * d(v, z) + d(k["p"], z) - d(stress, z) + phi,
            THETA: (sp.Rational(3, 2) * phi * v * d(th, z) + d(q, z) + k["p"] * d(v, z)
                    - stress * d(v, z)
                    + sp.Rational(3, 2) * phi * th * (k["zeta0"] + k["zeta_U"] * d(v, z))),
        }
        lam = lambda e: sp.lambdify((r, z), e, "numpy")  # noqa: E731
        self.exact = {PHI: lam(phi), THETA: lam(th), V: lam(v)}
        self.source = {c: lam(e) for c, e in source.items()}
        self.wall_flux = {"base": lam(q), "lid": lam(-q)}   # −q·n into the gas
        zs = np.linspace(0.0, HEIGHT, 301)
        self.shift_rate = 1.0 + max(0.0, -float(np.min(lam(d(v, z))(0.0, zs))))

    @staticmethod
    def at(f, z):
        return np.broadcast_to(np.asarray(f(0.0, z), dtype=float), np.shape(z)).copy()

    def owned(self, grid, fields):
        """Owned (ny, 1, 4) array of ``fields`` (exact or source) at the discrete locations; the
        lid's v row is the algebraic v = 0."""
        zc, zn = grid.z_centre[1:-1, None], grid.z_north[1:-1, None]
        out = np.zeros((grid.ny, 1, 4))
        out[..., PHI] = self.at(fields[PHI], zc)
        out[..., THETA] = self.at(fields[THETA], zc)
        out[..., V] = self.at(fields[V], zn)
        if grid.bounds.lid:
            out[-1, :, V] = 0.0
        return out


def solve(comm, mms, nz):
    """Discrete steady column on nz cells; (z centres, z faces, exact, discrete) natural arrays."""
    grid = ColumnGrid(comm, nz, 1.0, HEIGHT)
    walls = {name: ManufacturedFluxWall(grid, name, mms) for name in ("base", "lid")}
    walls["side"] = AdiabaticWall(DUMMY_GRAINS, None, slip=True)   # the column's side wall
    disc = ColumnDiscretisation(grid, Scales(**UNIT_SCALES), mms.closure, walls, lambda t: 0.0)
    exact = mms.owned(grid, mms.exact)
    source = mms.owned(grid, mms.source)
    disc.source = lambda t: source
    X = grid.da.createGlobalVec()
    grid.owned(X, readonly=False)[...] = exact[..., COLUMN_COMPONENTS]
    Xexact = X.copy()

    def residual(x):
        xdot = np.zeros((grid.ny, 1, 4))
        xdot[..., PHI] = mms.shift_rate * (grid.owned(x)[..., 0] - exact[..., PHI])
        return disc.residual_arrays(0.0, x, xdot)[..., COLUMN_COMPONENTS]

    reason, its, fnorm = steady_solve(grid, residual, X)
    assert reason > 0, f"{nz} cells: SNES diverged (reason {reason}, {its} its, |F| {fnorm:.3g})"
    return grid, bcast(grid.gather_fields(Xexact)), bcast(grid.gather_fields(X))


@pytest.fixture(scope="module")
def convergence():
    from petsc4py import PETSc

    mms = ManufacturedColumn()
    h, l2, mx = [], {}, {}
    for nz in GRIDS:
        grid, exact, discrete = solve(PETSc.COMM_WORLD, mms, nz)
        h.append(grid.dz)
        for c, name in ((PHI, "phi"), (THETA, "theta"), (V, "v")):
            e = (discrete[:, 0, c] - exact[:, 0, c])[: -1 if c == V else None]
            l2.setdefault(name, []).append(math.sqrt(np.mean(e ** 2)))
            mx.setdefault(name, []).append(float(np.max(np.abs(e))))
    return h, l2, mx


def test_column_mms_second_order(convergence):
    """φ, θ, v of the discrete steady column converge at 2nd order (L2 and max, walls included)."""
    h, l2, mx = convergence
    table = (f"kinetic_z MMS: dz = {h}\n" + format_table(h, {f"L2 {k}": v for k, v in l2.items()})
             + "\n" + format_table(h, {f"max {k}": v for k, v in mx.items()}))
    print(table)
    for errors in (l2, mx):
        for name, e in errors.items():
            orders = observed_orders(h, e)
            assert np.all(orders >= MIN_ORDER), f"{name}: orders {orders}\n{table}"
