"""Checkpoint and resume of kinetic_rz runs: ``OUTDIR/checkpoint.h5`` (issue 10 §2).

What a checkpoint holds (HDF5, written atomically by rank 0 from fields gathered in natural
order, so it does not depend on the rank count of the run that wrote it):

- ``state``: the unknowns (nz, nr, 4) in scaled units at scaled time ``t`` (attribute), with the
  step number ``step``, the time step the stepper proposes next ``dt``, the Newton iterations
  and residual/Jacobian evaluations so far and the segment (drive cycle) the time is in;
- ``tracker``: the whole :class:`~granpetsc.diagnostics.cycles.CycleTracker` (time series, the open
  cycle's running integrals and phase states, the last closed cycle, the cycle changes);
- ``simulation``: the stop criteria's own state (the collapse guard's count of tiny steps);
- ``anderson``: the :class:`~granpetsc.hydro.periodic.PeriodAccelerator` history, if any;
- ``scene_sha256``: a hash of the resolved scene (:func:`scene_hash`), so that ``--resume`` refuses
  the checkpoint of another scene.

Exact resume. TSBDF keeps its history (the previous solutions and step sizes) inside PETSc,
with no interface to read or set it, and SNES's Jacobian lag counter is private too. The Simulation
therefore integrates each drive cycle (each averaging window of a static cell) with a fresh
time stepper that starts from the cycle-start state, its time, step number and proposed step:
a checkpoint at a cycle end holds everything that determines the rest of the run, and a
resumed run repeats the uninterrupted one operation for operation (equal results, not merely
close). A checkpoint taken within a cycle (or when a run is truncated mid-cycle by ``numerics.wall_time_limit_s`` or a PETSc option), at ``output.checkpoint_interval_s`` or on a
signal, holds
the same data at that step; a run resumed from it restarts the BDF history there, a valid
integration that differs from the uninterrupted one at the level of the time-step tolerance.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from granpetsc.config.hashing import check_scene_hash, scene_hash, yaml_scene_hash
from granpetsc.errors import InputError
from granpetsc.petsc_options import PETSc

#: File name of the checkpoint in the output directory (the same as the DEM model's).
CHECKPOINT = "checkpoint.h5"
FORMAT = "granpetsc.kinetic_rz.checkpoint"
#: 2: the tracker's series hold kinetic_energy; 3: the stop criteria's state apart; 4: the scene
#: hash of the scene's canonical JSON (:func:`scene_hash`; before, of its YAML text), a group's
#: attributes in one JSON attribute (:data:`GROUP_ATTRS`), tables (:meth:`Fields.table`) in one
#: dataset: a steady column's checkpoint has 9 objects and 22 attributes instead of 21 and 43
VERSION = 4
#: Versions this granpetsc resumes from (a version-2 tracker's extra attributes are ignored).
READABLE_VERSIONS = (2, 3, 4)
#: The attribute that holds all attributes of a group but the root, as JSON (version ≥ 4).
GROUP_ATTRS = "attributes_json"
ATTRS = ("format", "version", "scene_sha256", "t", "dt", "step", "newton_iterations",
         "function_evaluations", "jacobian_evaluations", "segment", "status")


# ------------------------------------------------------------------ owned <-> natural arrays

def gather(grid, owned):
    """Natural-order (nz, nr, 4) array on rank 0 (None elsewhere) of a rank's owned block."""
    work = grid.da.createGlobalVec()
    with work as a:
        a.reshape(owned.shape)[...] = owned
    fields = grid.gather_fields(work)
    work.destroy()
    return fields


def scatter(grid, natural):
    """This rank's owned (ny, nx, 4) block of the natural-order array ``natural`` (rank 0)."""
    vec = grid.da.createNaturalVec()
    if grid.comm.getRank() == 0:
        flat = np.ascontiguousarray(natural, dtype=float).ravel()
        vec.setValues(np.arange(flat.size, dtype=PETSc.IntType), flat)
    vec.assemblyBegin()
    vec.assemblyEnd()
    out = grid.da.createGlobalVec()
    grid.da.naturalToGlobal(vec, out)
    owned = grid.owned(out).copy()
    vec.destroy()
    out.destroy()
    return owned


class Fields:
    """Collects named owned arrays (gathered to rank 0) and plain values for one checkpoint."""

    def __init__(self, grid):
        self.grid = grid
        self.arrays = {}    # name -> natural array (rank 0) / None
        self.attrs = {}     # group path -> {name: scalar}

    def array(self, name, owned):
        """An owned (ny, nx, 4) block, gathered (collective)."""
        self.arrays[name] = gather(self.grid, owned)

    def plain(self, name, value):
        """A replicated array (identical on every rank): stored from rank 0 as it is."""
        self.arrays[name] = np.asarray(value, dtype=float)

    def table(self, name, columns):
        """Replicated 1-D arrays of one length ({column: values}) as one (columns, length)
        dataset ``name``; the column names go to its parent group's attribute
        ``<leaf>_columns`` (:meth:`Loaded.table` reads it back)."""
        parent, _, leaf = name.rpartition("/")
        self.arrays[name] = np.array([np.asarray(v, dtype=float) for v in columns.values()])
        self.attr(parent or "/", f"{leaf}_columns", list(columns))

    def attr(self, group, name, value):
        """A scalar (or short list) attribute of ``group`` (None is stored as NaN)."""
        self.attrs.setdefault(group, {})[name] = value


class Loaded:
    """The datasets and attributes of a checkpoint, owned blocks scattered to this rank."""

    def __init__(self, grid, arrays, attrs):
        self.grid = grid
        self._arrays = arrays   # name -> array on rank 0 (natural), replicated names everywhere
        self.attrs = attrs      # group -> {name: value}, on every rank

    def group(self, name):
        """The attributes of group ``name`` (the same on every rank; {} if absent)."""
        return dict(self.attrs.get(name, {}))

    def owned(self, name):
        """This rank's block of the natural-order dataset ``name`` (collective)."""
        return scatter(self.grid, self._arrays.get(name))

    def plain(self, name):
        """A replicated dataset (every rank)."""
        return np.array(self._arrays[name], dtype=float)

    def table(self, name, columns):
        """{column: array} of the :meth:`Fields.table` ``name`` (every rank), for the names in
        ``columns``; from a version-3 checkpoint, the datasets ``name/<column>``."""
        if name not in self._arrays:
            return {c: self.plain(f"{name}/{c}") for c in columns}
        parent, _, leaf = name.rpartition("/")
        stored = dict(zip(self.group(parent or "/")[f"{leaf}_columns"], self.plain(name)))
        return {c: stored[c] for c in columns}


# ------------------------------------------------------------------ write / read

def write(path, simulation, X, t, step, dt, newton_iterations, segment, reason):
    """Write the checkpoint of a :class:`~granpetsc.simulation.continuum.ContinuumSimulation`
    with state ``X`` (global Vec) at scaled time ``t``; collective over the model's
    communicator, rank 0 writes ``path`` atomically."""
    model = simulation.model
    grid = model.grid
    fields = Fields(grid)
    fields.array("state", grid.owned(X))
    simulation.save(fields)
    if grid.comm.getRank() != 0:
        return
    import h5py

    from granpetsc.io.atomic import atomic_output, to_builtin
    from granpetsc.io.hdf5 import put_attr, put_dataset

    s = model.scales
    root = {"format": FORMAT, "version": VERSION, "scene_sha256": simulation.scene_sha256,
            "model": model.name, "t": float(t), "dt": float(dt), "step": int(step),
            "newton_iterations": int(newton_iterations),
            "function_evaluations": int(model.disc.function_evaluations),
            "jacobian_evaluations": int(model.disc.jacobian_evaluations),
            "segment": int(segment), "status": "ok", "reason": reason,
            "t_s": float(t * s.time), "ranks": grid.comm.getSize(), "grid": [grid.nr, grid.nz],
            "exact_resume": reason == "cycle_end"}
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for k, v in root.items():
                put_attr(f, k, v)
            for name, a in fields.arrays.items():
                put_dataset(f, name, a)
            for group, values in fields.attrs.items():
                put_attr(f.require_group(group), GROUP_ATTRS,
                         json.dumps(to_builtin(values, nan="keep")))


def group_attrs(obj):
    """The attributes of an h5py group of a checkpoint as plain values (NaN as None), those of
    its :data:`GROUP_ATTRS` JSON included."""
    attrs = {}
    for k, v in obj.attrs.items():
        if k == GROUP_ATTRS:
            attrs.update((key, _plain(value)) for key, value in json.loads(v).items())
        else:
            attrs[k] = _plain(v)
    return attrs


def read_attrs(path):
    """The root attributes of a kinetic_rz checkpoint; InputError (exit 2) if there is none,
    or it cannot be read, or it is not one."""
    import h5py

    fix = ("Start the run afresh (without --resume, with --overwrite to replace OUTDIR's files) "
           "or resume from the output directory of a run of this scene.")
    if not os.path.exists(path):
        raise InputError(f"--resume: there is no checkpoint {str(path)!r} to continue from. {fix}")
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: _plain(v) for k, v in f.attrs.items()}
            missing = [k for k in ATTRS if k not in attrs]
            if "state" not in f:
                missing.append("state dataset")
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"--resume: the checkpoint {str(path)!r} is unreadable (corrupt or not "
                         f"HDF5: {exc}). {fix}") from None
    if attrs.get("format") != FORMAT or missing:
        what = f"lacks {', '.join(missing)}" if missing else f"is a {attrs.get('format')!r} file"
        raise InputError(f"--resume: {str(path)!r} is not a kinetic_rz checkpoint (it {what}). "
                         f"{fix}")
    if int(attrs["version"]) not in READABLE_VERSIONS:
        raise InputError(f"--resume: {str(path)!r} has checkpoint format version "
                         f"{attrs['version']}, this granpetsc reads versions {', '.join(map(str, READABLE_VERSIONS))}. {fix}")
    if attrs["status"] != "ok":
        raise InputError(f"--resume: {str(path)!r} holds the state of a failed run. {fix}")
    return attrs


def check(path, scene):
    """InputError unless ``path`` is a readable checkpoint of ``scene`` (same resolved scene)."""
    attrs = read_attrs(path)
    want = scene_hash(scene) if int(attrs["version"]) >= 4 else yaml_scene_hash(scene)
    check_scene_hash(path, attrs["scene_sha256"], want)
    return attrs


def read(path, model):
    """:class:`Loaded` contents of the checkpoint ``path`` for ``model`` (collective; rank 0
    reads, the other ranks get the attributes and their owned blocks)."""
    comm = model.grid.comm.tompi4py()
    arrays, attrs, problem = {}, None, None
    if comm.rank == 0:
        import h5py

        try:
            check(path, model.scene)
            with h5py.File(path, "r") as f:
                attrs = {"/": group_attrs(f)}

                def visit(name, obj):
                    if isinstance(obj, h5py.Dataset):
                        arrays[name] = obj[()]
                    elif obj.attrs:
                        attrs[name] = group_attrs(obj)

                f.visititems(visit)
            state = arrays["state"]
            grid = model.grid
            if tuple(np.shape(state)) != (grid.nz, grid.nr, 4) or not np.all(np.isfinite(state)):
                raise InputError(f"--resume: the state in {str(path)!r} is not a finite "
                                 f"{grid.nz} x {grid.nr} x 4 array; the checkpoint is corrupt.")
        except InputError as exc:
            problem = exc
        except (OSError, KeyError, ValueError) as exc:
            problem = InputError(f"--resume: cannot read the checkpoint {str(path)!r} ({exc}).")
    problem, attrs = comm.bcast((problem, attrs), root=0)
    if problem is not None:
        raise problem
    replicated = {k: v for k, v in arrays.items() if k.startswith("tracker/series")
                  or k in ("tracker/changes", "anderson/w")}
    replicated = comm.bcast(replicated, root=0)
    if comm.rank != 0:
        arrays = dict(replicated)
    return Loaded(model.grid, arrays, attrs)


def _plain(v):
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and math.isnan(v):
        return None
    return v
