"""Every check ``granpetsc run`` makes before it writes anything; ``granpetsc check`` makes the same.

:func:`preflight` (after :func:`~granpetsc.config.load_scene`):

1. the model is a registered ``granpetsc.models`` plugin with a ``run`` method;
2. the run-control keys the model honours (:func:`check_run_control`) and the model's own checks:
   ``Model.validate(scene, ranks=...)`` if it has one (the DEM checks its
   time step, initial lattice and restart file there);
3. the PETSc option values of ``numerics.petsc`` and the command line
   (:func:`granpetsc.petsc_options.validate_options`);
4. resources: the memory the run needs, ``Model.memory_estimate(scene, ranks)`` -> (bytes per
   rank, what[, scene key at fault, the fix]) if the model has one, else :func:`grid_memory_estimate` (a model solving on
   ``numerics.grid`` with PETSc), against what this process may use; and, for grid models, PETSc's
   32-bit indices (:func:`index_problems`).

Every problem is an :class:`~granpetsc.errors.InputError` (exit 2).
"""

from __future__ import annotations

import math
import resource

from granpetsc import plugins
from granpetsc.errors import InputError

#: Nonzeros per row of the Jacobian: BOX stencil of width 1 (9 points) × dof 4.
NONZEROS_PER_ROW = 36
#: Work vectors of the time integrator, Newton and Krylov solvers (BDF keeps a few states).
WORK_VECTORS = 40
#: Refuse when the estimate exceeds this fraction of the memory this process may use.
MEMORY_FRACTION = 0.9
INDEX_MAX = 2**31 - 1


def model_class(scene):
    """The scene's model class; InputError at ``model`` unless it is a usable model plugin."""
    try:
        cls = plugins.load("granpetsc.models", scene.model)
    except InputError as exc:
        raise InputError(str(exc), key="model") from exc.__cause__
    if not callable(cls) or not callable(getattr(cls, "run", None)):
        raise InputError(
            f"the plugin {scene.model_name!r} is not a model: a granpetsc.models plugin is a class "
            "Model(scene, comm) with a method run(outdir). Choose another model.", key="model")
    return cls


def lu_fill(cells: int) -> float:
    """Nonzeros of the LU factors per Jacobian nonzero under nested dissection, fitted on DMDA
    BOX grids from 16×64 to 128×512 (4.1 at 10³ cells, 8.9 at 6.6·10⁴: ≈ 0.8 log2(cells) − 3.8)."""
    return max(1.0, 0.8 * math.log2(max(cells, 2)) - 3.8)


def grid_memory_estimate(scene, ranks=1):
    """(bytes per rank, what) of a continuum run on ``numerics.grid``: the Jacobian (12 B a
    nonzero), its LU factors, the solver's work vectors and the stored output phases.
    An estimate, not a bound."""
    nr, nz = scene.numerics.grid
    cells = nr * nz
    unknowns = 4 * cells
    nonzeros = unknowns * NONZEROS_PER_ROW
    fill = lu_fill(cells)
    total = (nonzeros * 12.0 * (1.0 + fill)
             + unknowns * 8.0 * (WORK_VECTORS + scene.numerics.output_phases + 2))
    what = (f"the grid {nr} × {nz} has {unknowns:,} unknowns, whose Jacobian ({NONZEROS_PER_ROW} "
            f"nonzeros a row), LU factors (about {fill:.0f}× the Jacobian) and work vectors")
    return total / max(ranks, 1), what


def index_problems(scene, ranks=1):
    """What exceeds PETSc's 32-bit indices (a list of sentences) for a grid model.  PETSc is
    asked for its index size only when a count exceeds the 32-bit bound."""
    nr, nz = scene.numerics.grid
    unknowns = 4 * nr * nz
    out = []
    if unknowns > INDEX_MAX:
        out.append(f"{unknowns:,} unknowns exceed the {INDEX_MAX:,} a 32-bit PETSc index can count")
    per_rank = unknowns * NONZEROS_PER_ROW / max(ranks, 1)
    if per_rank > INDEX_MAX:
        out.append(f"{per_rank:,.0f} Jacobian nonzeros per rank exceed the {INDEX_MAX:,} a 32-bit "
                   "PETSc index can count (use more ranks or a PETSc built with --with-64-bit-indices)")
    if out:
        import numpy as np

        from granpetsc.petsc_options import petsc

        if np.dtype(petsc().IntType).itemsize >= 8:
            return []
    return out


def memory_limit(ranks_on_node=1):
    """(bytes this process may still allocate, where the limit comes from), or (None, None)."""
    limits = []
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limits.append((soft - _status_kb("VmSize") * 1024, "the address-space limit (ulimit -v)"))
    available = _meminfo_kb("MemAvailable")
    if available:
        share = available * 1024 / max(ranks_on_node, 1)
        where = "the memory available on this machine"
        if ranks_on_node > 1:
            where += f", shared by {ranks_on_node} ranks"
        limits.append((share, where))
    if not limits:
        return None, None
    return min(limits)


def _status_kb(field):
    return _proc_kb("/proc/self/status", field)


def _meminfo_kb(field):
    return _proc_kb("/proc/meminfo", field)


def _proc_kb(path, field):
    try:
        with open(path, encoding="ascii") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _gb(nbytes):
    return f"{nbytes / 1e9:.3g} GB" if nbytes >= 1e8 else f"{nbytes / 1e6:.3g} MB"


def check_resources(scene, model_cls, ranks=1, ranks_on_node=1):
    """InputError at ``numerics.grid`` (or ``grains.count``) if the run cannot fit."""
    estimate = getattr(model_cls, "memory_estimate", None)
    grid_model = estimate is None
    need, what, *advice = (grid_memory_estimate(scene, ranks) if grid_model
                           else estimate(scene, ranks=ranks))
    problems = []
    have, where = memory_limit(ranks_on_node)
    if have is not None and need > MEMORY_FRACTION * have:
        problems.append(f"the run would be out of memory: {what} need about {_gb(need)} per "
                        f"rank (an estimate), more than {_gb(have)}, {where}")
    if grid_model:
        problems += index_problems(scene, ranks)
    if problems:
        key, fix = advice if advice else (
            "numerics.grid", "Use a coarser numerics.grid, more ranks or a machine with more memory.")
        raise InputError("; ".join(problems) + ". " + fix, key=key)


def check_run_control(scene, cls):
    """InputError unless the model honours the scene's run-control keys: a model whose class
    does not set ``wall_time_limit = True`` (the continuum models, whose Simulation has it as a
    stop criterion, and the dem and edmd models) would silently ignore
    ``numerics.wall_time_limit_s``, one without ``checkpoint_interval = True`` (the same
    models) ``output.checkpoint_interval_s``."""
    if scene.numerics.wall_time_limit_s is not None and not getattr(cls, "wall_time_limit", False):
        raise InputError(
            f"model {scene.model_name} does not stop at a wall-clock limit (its class does not "
            "declare wall_time_limit = True): remove numerics.wall_time_limit_s, and bound the "
            "run by its own length settings instead.", key="numerics.wall_time_limit_s")
    if (scene.output.checkpoint_interval_s is not None
            and not getattr(cls, "checkpoint_interval", False)):
        raise InputError(
            f"model {scene.model_name} writes no checkpoints at a wall-clock interval (its class "
            "does not declare checkpoint_interval = True): remove output.checkpoint_interval_s.",
            key="output.checkpoint_interval_s")


def preflight(scene, petsc_args=(), ranks=1, ranks_on_node=1):
    """Run every check of the list above; returns the model class."""
    from granpetsc.petsc_options import validate_options

    cls = model_class(scene)
    check_run_control(scene, cls)
    validate = getattr(cls, "validate", None)
    if callable(validate):
        validate(scene, ranks=ranks)
    validate_options(scene.numerics.petsc, petsc_args)
    check_resources(scene, cls, ranks=ranks, ranks_on_node=ranks_on_node)
    return cls
