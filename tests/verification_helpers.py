"""Shared helpers of the verification tests (manufactured solutions, hydrostatic, Haff).

Everything here works serially and under ``mpiexec -n 2``: every rank calls the same functions,
reductions are collective and results that tests assert on are broadcast from rank 0, so that all
ranks assert the same thing.
"""

import contextlib
import math
from types import SimpleNamespace

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from granpetsc.grid import PHI, THETA, U, V

#: Unit scales: with d = ρ_p = g = 1 SI values are the solver's scaled values.
UNIT_SCALES = dict(diameter=1.0, particle_density=1.0, gravity=1.0)

#: Stand-in for ``scene.grains`` where a wall plugin wants one (adiabatic walls never read it).
DUMMY_GRAINS = SimpleNamespace(count=1, diameter=1.0, mass=math.pi / 6.0, density=1.0,
                               restitution=1.0)


# ------------------------------------------------------------------------------------- MPI
def world():
    """mpi4py COMM_WORLD (PETSc.COMM_WORLD is the same communicator)."""
    return PETSc.COMM_WORLD.tompi4py()


def bcast(value, root=0):
    """``value`` of rank ``root`` on every rank."""
    return world().bcast(value, root=root)


def gathered(grid, X):
    """grid.gather_fields(X) on rank 0, broadcast to every rank: (nz, nr, 4) natural array."""
    return bcast(grid.gather_fields(X))


# -------------------------------------------------------------------------- PETSc options
@contextlib.contextmanager
def petsc_options(values=None):
    """Set PETSc options ``values`` (names without '-') for the ``with`` body, then restore the
    whole options database as it was.

    Restoring everything also drops the defaults a model writes into the database while it runs
    (KineticRZModel.set_default_options fills unset options, e.g. a scene-dependent
    ``ts_adapt_dt_max``, which would otherwise stick for every later model in the process).
    """
    opts = PETSc.Options()
    before = opts.getAll()
    for name, value in (values or {}).items():
        opts.setValue(name, "" if value is True else str(value))
    try:
        yield opts
    finally:
        after = opts.getAll()
        for name, value in after.items():
            if name not in before:
                opts.delValue(name)
            elif before[name] != value:
                opts.setValue(name, "" if before[name] is None else before[name])
        for name, value in before.items():
            if name not in after:
                opts.setValue(name, "" if value is None else value)


# ---------------------------------------------------------------------------- convergence
def observed_orders(h, errors):
    """Observed orders log(e_k/e_{k+1}) / log(h_k/h_{k+1}) between successive grids."""
    h = np.asarray(h, dtype=float)
    e = np.asarray(errors, dtype=float)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


def format_table(h, table):
    """Readable convergence table: table maps a label to a list of errors (one per grid)."""
    lines = []
    for label, errs in table.items():
        orders = observed_orders(h, errs)
        e = "  ".join(f"{x:.3e}" for x in errs)
        o = "  ".join(f"{x:5.2f}" for x in orders)
        lines.append(f"{label:>12}: {e}   orders {o}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- SNES solve
def steady_solve(grid, residual, X, prefix="verif_", rtol=1e-12, atol=1e-10, max_it=30):
    """Solve residual(X) = 0 in place by Newton (newtonls + bt, DMDA-coloured FD Jacobian, LU).

    ``residual(X) -> (ny, nx, 4)`` owned array.  Options live under ``prefix`` and are removed
    afterwards.  Returns (converged reason, iterations, final function norm).
    """
    def function(snes, x, f):
        Fa = residual(x)
        with f as fa:
            fa.reshape(Fa.shape)[...] = Fa

    options = {
        f"{prefix}snes_type": "newtonls", f"{prefix}snes_linesearch_type": "bt",
        f"{prefix}snes_fd_color": True, f"{prefix}snes_rtol": rtol, f"{prefix}snes_atol": atol,
        f"{prefix}snes_stol": 1e-16, f"{prefix}snes_max_it": max_it,
        f"{prefix}ksp_type": "preonly", f"{prefix}pc_type": "lu",
        f"{prefix}pc_factor_mat_solver_type": "mumps",
    }
    with petsc_options(options):
        snes = PETSc.SNES().create(grid.comm)
        snes.setOptionsPrefix(prefix)
        snes.setDM(grid.da)
        F = grid.da.createGlobalVec()
        snes.setFunction(function, F)
        snes.setFromOptions()
        snes.solve(None, X)
        reason, its = snes.getConvergedReason(), snes.getIterationNumber()
        fnorm = snes.getFunctionNorm()
        snes.destroy()
        F.destroy()
    return reason, its, fnorm


# ------------------------------------------------------------------------- state vectors
def set_owned(grid, X, phi, theta, u, v):
    """Fill the owned block of global ``X`` from four (ny, nx) arrays (or scalars)."""
    with X as a:
        x = a.reshape(grid.ny, grid.nx, 4)
        x[..., PHI] = phi
        x[..., THETA] = theta
        x[..., U] = u
        x[..., V] = v


def owned_locations(grid):
    """Owned (r, z) meshes of the four unknowns: centres (φ, θ), east faces (u), north faces (v)."""
    rc, re = grid.r_centre[1:-1], grid.r_east[1:-1]
    zc, zn = grid.z_centre[1:-1], grid.z_north[1:-1]
    centre = np.meshgrid(rc, zc)
    east = np.meshgrid(re, zc)
    north = np.meshgrid(rc, zn)
    return centre, east, north


def grain_volume(grid, X):
    """Total solid volume Σ φ 2πr Δr Δz over the whole grid (collective)."""
    phi = grid.owned(X)[..., PHI]
    return grid.sum(np.sum(phi * grid.cell_volumes()))


def max_abs(grid, X, component):
    """Global max |X[component]| (collective)."""
    local = float(np.max(np.abs(grid.owned(X)[..., component]))) if grid.nx * grid.ny else 0.0
    return world().allreduce(local, op=MPI.MAX)


# ------------------------------------------------------------------------------- scenes
#: Grain size and solid density of the verification scenes (SI); any values would do.
D_GRAIN = 1.0e-3
RHO_GRAIN = 2500.0
G_SI = 9.81


def still_cell_scene(*, count, radius_d, height_d, theta_star, grid, restitution=1.0,
                     forcing="none", g0="carnahan_starling", phi_floor=1e-8,
                     closure="jenkins_richman"):
    """Scene dict of a closed cell with adiabatic no-slip walls (Jenkins–Richman by default).

    Lengths in grain diameters, ``theta_star`` = θ/(g d) the initial (uniform) temperature.
    ``forcing`` is a registry name or a forcing class.
    """
    return {
        "model": "kinetic_rz",
        "grains": {"count": int(count), "diameter": D_GRAIN, "density": RHO_GRAIN,
                   "restitution": restitution},
        "cell": {"radius": f"{radius_d}d", "height": f"{height_d}d"},
        "walls": {name: {"model": "adiabatic"} for name in ("base", "side", "lid")},
        "forcing": {"model": forcing},
        "closure": {"model": closure, "g0": g0},
        "numerics": {"grid": list(grid), "initial_temperature": theta_star * G_SI * D_GRAIN,
                     "phi_floor": phi_floor},
    }


def build_model(scene_dict, comm=None):
    """KineticRZModel of a scene dict (validated exactly as the CLI does)."""
    from granpetsc.config import scene_from_dict
    from granpetsc.hydro.model import KineticRZModel

    return KineticRZModel(scene_from_dict(scene_dict), comm=comm)
