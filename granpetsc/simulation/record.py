"""The record of a run and the one builder of its outputs (DESIGN §11).

Every model, continuum or particle, ends its run by filling a :class:`RunRecord` and handing it
to :func:`finish`: that writes OUTDIR's result.h5 and result.xdmf from the record's
:class:`ResultFields` and returns the summary.json mapping, built by :func:`summary` alone. The
contract keys (status, model, closure, ranks, steps, grains, cycles_run, periodic_state,
cycle_change, profiles, base, sound_speed_star_mean, energy_budget) therefore mean the same for
every model, and a model that leaves one out fails here, not in a user's sweep table.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Callable

import numpy as np

#: The statuses a run may end with (summary ``status``).
STATUSES = ("steady", "periodic", "end_time", "truncated")
#: Keys every ``profiles`` mapping has (lists of equal length, bottom to top).
PROFILE_KEYS = ("z_star", "T_star", "phi")
#: Keys every ``base`` mapping has (radially averaged wall values at z = 0; None if unmeasured).
BASE_KEYS = ("T_star", "phi", "heat_flux")
#: Energy-budget terms from which the relative imbalance is formed, when all are measured.
BUDGET_TERMS = ("base_input", "wall_loss", "dissipation", "energy_change")
#: Relative energy imbalance above which a run's summary warns.
IMBALANCE_WARNING = 0.01


class RecordError(RuntimeError):
    """A model's run record breaks the summary contract (a bug of the model, not of the input)."""


@dataclasses.dataclass
class ResultFields:
    """What result.h5 holds (rank 0 only): cell-centre coordinates ``r``, ``z`` (in
    ``length_units``), groups {name: {field: (nz, nr) array, "_attrs": {...}}}, 1-D ``series``,
    the model's own root ``attrs`` and optional bin ``r_edges``/``z_edges``; ``writer(f)`` adds
    a model's non-field groups inside the same atomic write (:func:`granpetsc.io.hdf5.write_result`).
    """

    r: Any
    z: Any
    groups: dict
    series: dict | None = None
    attrs: dict = dataclasses.field(default_factory=dict)
    r_edges: Any = None
    z_edges: Any = None
    length_units: str = "m"
    writer: Callable | None = None


@dataclasses.dataclass
class RunRecord:
    """One run, as its Simulation (or a particle model's loop) recorded it (SI unless starred).

    ``grains``: {initial, final, ...}; the builder adds ``relative_drift``. ``energy_budget``:
    per cycle (or per run without a drive) with its ``units``; the builder adds ``imbalance_rel``
    when all of :data:`BUDGET_TERMS` are measured. ``extra``: the model's own summary keys
    (DESIGN §11: "models add their own keys"). ``fields``: result.h5's contents (rank 0; None
    elsewhere). ``failed``: the fields are a failed run's last state (failed_checkpoint.h5).
    """

    model: str
    ranks: int
    status: str
    grains: dict
    profiles: dict
    base: dict
    closure: str | None = None
    steps: int | None = None
    t_end_s: float | None = None
    cycles_run: float | None = None
    periodic_state: bool = False
    cycle_change: float | None = None
    sound_speed_star_mean: float | None = None
    energy_budget: dict | None = None
    grid: list | None = None
    drive: dict | None = None
    extra: dict = dataclasses.field(default_factory=dict)
    warnings: list = dataclasses.field(default_factory=list)
    fields: ResultFields | None = None
    failed: bool = False


def _check(record):
    problems = []
    if record.status not in STATUSES:
        problems.append(f"status {record.status!r} is none of {', '.join(STATUSES)}")
    for key in ("initial", "final"):
        if key not in record.grains:
            problems.append(f"grains lacks {key!r}")
    missing = [k for k in PROFILE_KEYS if k not in record.profiles]
    if missing:
        problems.append(f"profiles lacks {', '.join(missing)}")
    else:
        sizes = {k: len(record.profiles[k]) for k in PROFILE_KEYS}
        if len(set(sizes.values())) > 1:
            problems.append(f"profiles have unequal lengths {sizes}")
    missing = [k for k in BASE_KEYS if k not in record.base]
    if missing:
        problems.append(f"base lacks {', '.join(missing)}")
    clash = sorted(set(record.extra) & {f.name for f in dataclasses.fields(RunRecord)})
    if clash:
        problems.append(f"extra repeats the contract keys {', '.join(clash)}")
    if problems:
        raise RecordError(f"the {record.model} model's run record breaks the summary contract "
                          f"(DESIGN §11): {'; '.join(problems)}.")


def _energy_budget(budget):
    if budget is None:
        return None
    budget = dict(budget)
    if "imbalance_rel" not in budget and all(budget.get(k) is not None for k in BUDGET_TERMS):
        residual = (budget["energy_change"] - budget["base_input"] + budget["wall_loss"]
                    + budget["dissipation"])
        scale = abs(budget["base_input"])
        budget["imbalance_rel"] = abs(residual) / scale if scale else math.nan
    return budget


def summary(record: RunRecord) -> dict:
    """The summary.json mapping of ``record`` (DESIGN §11 keys first, then the model's own)."""
    _check(record)
    grains = dict(record.grains)
    initial, final = grains["initial"], grains["final"]
    grains["relative_drift"] = abs(final - initial) / initial if initial else 0.0
    budget = _energy_budget(record.energy_budget)
    warnings = list(record.warnings)
    imbalance = None if budget is None else budget.get("imbalance_rel")
    if imbalance is not None and imbalance > IMBALANCE_WARNING:
        warnings.append(
            f"the energy budget does not close: imbalance {100 * imbalance:.3g} % of the input "
            f"over the last cycle (> {100 * IMBALANCE_WARNING:g} %): refine numerics.grid or "
            f"tighten -ts_rtol")
    out = {
        "status": record.status,
        "model": record.model,
        "closure": record.closure,
        "ranks": record.ranks,
        "steps": None if record.steps is None else int(record.steps),
        "t_end_s": record.t_end_s,
        "grains": grains,
        "cycles_run": record.cycles_run,
        "periodic_state": bool(record.periodic_state),
        "cycle_change": record.cycle_change,
        "profiles": record.profiles,
        "base": record.base,
        "sound_speed_star_mean": record.sound_speed_star_mean,
        "energy_budget": budget,
        "grid": record.grid,
        "drive": record.drive,
    }
    out.update(record.extra)
    out["warnings"] = warnings
    return out


def write_result_files(record: RunRecord, outdir, output_path) -> str | None:
    """result.h5 (+ result.xdmf) in ``outdir`` from ``record.fields`` under the scene's
    ``output.path`` name, or failed_checkpoint.h5 (no XDMF) for a failed run; rank 0 only
    (where ``record.fields`` is set). Returns the HDF5 path, or None without fields."""
    from granpetsc.io.atomic import synced_together
    from granpetsc.io.hdf5 import edges_from_centres, field_names, write_result, write_xdmf

    f = record.fields
    if f is None:
        return None
    name = "failed_checkpoint" if record.failed else os.path.splitext(output_path)[0]
    h5 = os.path.join(outdir, name + ".h5")
    attrs = {"status": "failed" if record.failed else "complete", "model": record.model,
             "closure": "none" if record.closure is None else record.closure,
             "ranks": record.ranks}
    if record.grid is not None:
        attrs["grid"] = list(record.grid)
    attrs.update(f.attrs)
    r_edges, z_edges = (edges_from_centres(np.asarray(c, dtype=float).ravel()) if e is None else e
                        for c, e in ((f.r, f.r_edges), (f.z, f.z_edges)))
    with synced_together():   # the two files fsync'ed at once
        write_result(h5, f.r, f.z, f.groups, attrs=attrs, series=f.series, r_edges=r_edges,
                     z_edges=z_edges, length_units=f.length_units, writer=f.writer)
        if not record.failed:
            write_xdmf(os.path.join(outdir, name + ".xdmf"), os.path.basename(h5),
                       np.size(f.r), np.size(f.z), r_edges, z_edges, field_names(f.groups))
    return h5


def unsampled_record(model, ranks, scene, t_end_s, extra, steps=None) -> RunRecord:
    """The record of a particle run its wall-time limit stopped before it had sampled: status
    ``truncated``, empty profiles, no base values, no result files (its checkpoint holds the
    state); ``extra``: the model's keys (``truncated_by`` ...); ``steps`` its time steps, if it
    has them."""
    nr, nz = scene.numerics.grid
    return RunRecord(
        model=model, ranks=ranks, status="truncated", t_end_s=t_end_s, steps=steps,
        grains={"initial": scene.grains.count, "final": scene.grains.count},
        profiles={"source": "none (nothing sampled yet)", "z_star": [], "T_star": [], "phi": []},
        base={"T_star": None, "phi": None, "heat_flux": None}, grid=[nr, nz], extra=extra)


def finish(record: RunRecord, outdir, output_path) -> dict:
    """Write the record's result files (rank 0) and return its summary (every rank)."""
    out = summary(record)
    write_result_files(record, outdir, output_path)
    return out
