"""Sweep file -> validated list of points (issue 10 §3).

A sweep file is YAML::

    scene: ../smoke.yaml            # relative to the sweep file (else to the working directory)
    parameters:                     # dotted scene keys -> values
      grains.restitution: [0.6, 0.8]
      forcing.amplitude: {linspace: [1.0e-3, 2.0e-3, 2]}     # or {logspace: [start, stop, num]}
    mode: product                   # (default) every combination; or zip: the lists side by side
    ranks_per_run: 1                # ranks of each run (default 1)
    set: {numerics.cycles: 1}       # optional: overrides applied to every point

``linspace`` is numpy's (``num`` values from ``start`` to ``stop`` inclusive); ``logspace`` takes
the end *values* (not exponents) and spaces ``num`` values geometrically between them.

Every point is the base scene with ``--set key=value`` overrides (the strings ``granpetsc run``
takes), validated with the same checks as ``granpetsc run`` (:func:`validate_points`).  Its
identity is a short hash of its fully resolved scene (:func:`scene_hash`): the name of its OUTDIR
under the sweep directory, so that a rerun finds the points it already ran.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from granpetsc.errors import InputError, shorten

SWEEP_KEYS = ("scene", "parameters", "mode", "ranks_per_run", "set")
MODES = ("product", "zip")
#: Hex digits of the scene hash that name a point's OUTDIR.
HASH_DIGITS = 10
#: The sweep directory's manifest (the points of the last sweep run into it).
MANIFEST = "sweep.json"


@dataclass
class Point:
    """One run of a sweep: ``index`` in the sweep, ``values`` {dotted key: value}, the ``--set``
    strings, and (after validation) the resolved scene's ``hash``."""

    index: int
    values: dict
    overrides: list
    hash: str | None = None

    @property
    def dirname(self) -> str:
        return self.hash

    def label(self) -> str:
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.values.items())


@dataclass
class Sweep:
    """A parsed sweep file."""

    path: Path
    scene: Path
    parameters: dict          # key -> list of values (expanded)
    mode: str = "product"
    ranks_per_run: int = 1
    fixed: list = field(default_factory=list)   # --set strings of ``set:``
    points: list = field(default_factory=list)

    @property
    def shape(self):
        """Lengths of the parameter axes (product), or (number of points,) (zip)."""
        if self.mode == "product":
            return tuple(len(v) for v in self.parameters.values())
        return (len(self.points),)

    def to_manifest(self) -> dict:
        return {
            "format": "granpetsc-sweep", "format_version": 1,
            "sweep_file": str(self.path), "scene": str(self.scene), "mode": self.mode,
            "ranks_per_run": self.ranks_per_run, "set": self.fixed,
            "parameters": {k: list(v) for k, v in self.parameters.items()},
            "points": [{"index": p.index, "values": p.values, "overrides": p.overrides,
                        "hash": p.hash, "dir": p.dirname} for p in self.points],
        }


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def set_string(key: str, value) -> str:
    """``key=value`` with ``value`` written as a YAML flow value (what ``--set`` reads back)."""
    import yaml

    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    if text.endswith("\n..."):
        text = text[: -len("\n...")].strip()
    elif text.endswith("..."):
        text = text[:-3].strip()
    return f"{key}={text}"


def _error(path, key, message, fix):
    where = f"sweep file {str(path)!r}"
    return InputError(f"{where}: {message} {fix}", key=key)


def _spaced(path, key, kind, spec):
    fix = (f"Write {kind} as [start, stop, num], e.g. {{{kind}: [1.0e-3, 2.0e-3, 3]}}.")
    if not (isinstance(spec, list) and len(spec) == 3):
        raise _error(path, key, f"{kind} needs [start, stop, num], got {shorten(spec)}.", fix)
    start, stop, num = spec
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (start, stop))
    if not numbers or not all(math.isfinite(float(v)) for v in (start, stop)):
        raise _error(path, key, f"{kind} start and stop must be finite numbers, got {shorten(spec)}.", fix)
    if not (isinstance(num, int) and not isinstance(num, bool) and num >= 1):
        raise _error(path, key, f"{kind} num must be an integer >= 1, got {shorten(num)}.", fix)
    if num == 1:
        return [float(start)]
    if kind == "linspace":
        values = [start + (stop - start) * i / (num - 1) for i in range(num)]
    else:
        if start <= 0 or stop <= 0:
            raise _error(path, key, f"logspace takes the end values (both > 0), got {shorten(spec)}.", fix)
        a, b = math.log(start), math.log(stop)
        values = [math.exp(a + (b - a) * i / (num - 1)) for i in range(num)]
        values[0], values[-1] = float(start), float(stop)
    return [float(f"{v:.12g}") for v in values]


def _values(path, key, raw):
    fix = ("Give a list of values, e.g. grains.restitution: [0.6, 0.8], or "
           "{linspace: [start, stop, num]} / {logspace: [start, stop, num]}.")
    if isinstance(raw, dict):
        if len(raw) != 1 or next(iter(raw)) not in ("linspace", "logspace"):
            raise _error(path, f"parameters.{key}",
                         f"a mapping value must be {{linspace: ...}} or {{logspace: ...}}, got "
                         f"{shorten(raw)}.", fix)
        kind, spec = next(iter(raw.items()))
        return _spaced(path, f"parameters.{key}", kind, spec)
    if not isinstance(raw, list) or not raw:
        raise _error(path, f"parameters.{key}", f"needs a non-empty list of values, got {shorten(raw)}.", fix)
    return list(raw)


def _resolve_scene(path: Path, scene) -> Path:
    if not isinstance(scene, str) or not scene.strip():
        raise _error(path, "scene", f"'scene' must be the path of a scene file, got {shorten(scene)}.",
                     "Write e.g. scene: configs/smoke.yaml.")
    p = Path(scene)
    if p.is_absolute():
        candidates = [p]
    else:
        candidates = [path.parent / p, Path.cwd() / p]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    raise _error(path, "scene", f"the scene file {scene!r} was found neither beside the sweep file "
                 f"({str(candidates[0])!r}) nor in the working directory.",
                 "Give a path relative to the sweep file or an absolute one.")


def load_sweep(path) -> Sweep:
    """Read and expand the sweep file ``path`` (scenes not yet validated: :func:`validate_points`)."""
    from granpetsc.config.yamlio import load_yaml_file

    path = Path(path)
    raw = load_yaml_file(path, "sweep file")
    if not isinstance(raw, dict):
        raise _error(path, None, f"the top level must be a mapping with {', '.join(SWEEP_KEYS)}, got "
                     f"{shorten(raw)}.", "See `granpetsc sweep --help` for the format.")
    for k in raw:
        if k not in SWEEP_KEYS:
            raise _error(path, str(k), f"unknown key {k!r}.", f"The keys are: {', '.join(SWEEP_KEYS)}.")
    if "parameters" not in raw or "scene" not in raw:
        missing = "scene" if "scene" not in raw else "parameters"
        raise _error(path, missing, f"'{missing}' is required.",
                     "Example: {scene: configs/smoke.yaml, parameters: {grains.restitution: [0.6, 0.8]}}.")
    scene = _resolve_scene(path, raw["scene"])
    params = raw["parameters"]
    if not isinstance(params, dict) or not params:
        raise _error(path, "parameters", f"'parameters' must be a non-empty mapping of dotted scene "
                     f"keys to value lists, got {shorten(params)}.",
                     "Example: parameters: {grains.restitution: [0.6, 0.8]}.")
    parameters = {}
    for key, value in params.items():
        if not isinstance(key, str) or not key.strip() or any(not p for p in key.split(".")):
            raise _error(path, "parameters", f"parameter names are dotted scene keys, got {shorten(key)}.",
                         "Write e.g. walls.base.restitution.")
        parameters[key] = _values(path, key, value)
    mode = raw.get("mode", "product")
    if mode not in MODES:
        raise _error(path, "mode", f"'mode' must be product or zip, got {shorten(mode)}.",
                     "product runs every combination, zip runs the lists side by side.")
    rpr = raw.get("ranks_per_run", 1)
    if not (isinstance(rpr, int) and not isinstance(rpr, bool) and rpr >= 1):
        raise _error(path, "ranks_per_run", f"'ranks_per_run' must be an integer >= 1, got {shorten(rpr)}.",
                     "Write e.g. ranks_per_run: 2.")
    fixed_raw = raw.get("set") or {}
    if not isinstance(fixed_raw, dict):
        raise _error(path, "set", f"'set' must be a mapping of dotted scene keys to values, got "
                     f"{shorten(fixed_raw)}.", "Write e.g. set: {numerics.cycles: 1}.")
    fixed = [set_string(k, v) for k, v in fixed_raw.items()]
    sweep = Sweep(path=path, scene=scene, parameters=parameters, mode=mode, ranks_per_run=rpr,
                  fixed=fixed)
    keys = list(parameters)
    if mode == "zip":
        lengths = {k: len(v) for k, v in parameters.items()}
        if len(set(lengths.values())) > 1:
            raise _error(path, "parameters", f"mode zip needs value lists of one length, got "
                         f"{', '.join(f'{k}: {n}' for k, n in lengths.items())}.",
                         "Make the lists equally long, or use mode: product.")
        combos = zip(*parameters.values())
    else:
        combos = itertools.product(*parameters.values())
    for i, combo in enumerate(combos):
        values = dict(zip(keys, combo))
        sweep.points.append(Point(i, values, fixed + [set_string(k, v) for k, v in values.items()]))
    return sweep


def scene_hash(scene) -> str:
    """Short hash of the fully resolved scene (``Scene.to_dict``), stable across processes.

    ``numerics.wall_time_limit_s`` does not enter it: a point stopped at its wall-time limit is
    the same point when the sweep is rerun with another limit (or none) to continue it."""
    from granpetsc.io.atomic import to_builtin

    d = scene.to_dict()
    if isinstance(d.get("numerics"), dict):
        d["numerics"] = {k: v for k, v in d["numerics"].items() if k != "wall_time_limit_s"}
    text = json.dumps(to_builtin(d, nan="keep"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_DIGITS]


def validate_points(sweep: Sweep, ranks=None) -> None:
    """Load, override and preflight every point (the checks of ``granpetsc run``); set each hash.

    The first bad point raises InputError naming the point, its values and the key at fault.
    PETSc is started only if a check needs it (a PETSc type option, a grid beyond 32-bit indices).
    """
    from granpetsc.config import load_scene
    from granpetsc.config.preflight import preflight

    ranks = sweep.ranks_per_run if ranks is None else ranks
    seen = {}
    for p in sweep.points:
        try:
            scene = load_scene(sweep.scene, p.overrides)
            preflight(scene, (), ranks=ranks, ranks_on_node=ranks)
        except InputError as exc:
            raise InputError(
                f"sweep point {p.index} ({p.label()}) of {str(sweep.path)!r} is invalid: {exc} "
                f"Fix the value list of the parameter named above in the sweep file (or the base "
                f"scene {str(sweep.scene)!r}).", key=exc.key) from None
        p.hash = scene_hash(scene)
        if p.hash in seen:
            q = seen[p.hash]
            raise InputError(
                f"sweep points {q.index} ({q.label()}) and {p.index} ({p.label()}) of "
                f"{str(sweep.path)!r} resolve to the same scene: they would run twice into one "
                "directory. Remove the duplicate values.", key="parameters")
        seen[p.hash] = p
