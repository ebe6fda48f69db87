"""Build plugin instances from a scene exactly as the model does (and as validation does).

- closure: ``Closure(restitution=grains.restitution, diameter=grains.diameter,
  particle_density=grains.density, **closure.params)``
- forcing: ``Forcing(**forcing.params)``
- wall:    ``Wall(grains=scene.grains, forcing=<forcing instance>, **walls[name].params)``, and
  ``cell=scene.cell`` (the :class:`~granpetsc.config.scene.Cell`: radius, height [m]) and
  ``boundary=name`` (``"base"``, ``"side"`` or ``"lid"``) to a wall whose constructor names them
  (optional: :data:`OPTIONAL_SUPPLIED`; e.g. the Richman base's ``base_pressure: weight`` needs
  the cell radius, Eq. 3.35)

Any problem is an :class:`~granpetsc.errors.InputError` whose key is the scene path at fault.
"""

from __future__ import annotations

import functools
import inspect

from granpetsc import plugins
from granpetsc.contracts import velocity_condition
from granpetsc.errors import InputError, ParameterError, shorten

_POSITIONAL_OR_KW = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def plugin_class(group: str, spec, section: str):
    """The class of ``spec.model`` in ``group``; InputError at ``<section>.model`` if unavailable."""
    try:
        return plugins.load(group, spec.model)
    except InputError as exc:
        raise InputError(str(exc), key=f"{section}.model") from exc.__cause__


@functools.lru_cache(maxsize=None)   # a plugin class's signature, read once per process
def _signature(cls):
    try:
        return inspect.signature(cls)
    except (TypeError, ValueError):
        return None


#: Arguments granpetsc itself passes to the plugins of each section (scene key they come from).
SUPPLIED = {
    "forcing": {},
    "closure": {
        "restitution": "grains.restitution",
        "diameter": "grains.diameter",
        "particle_density": "grains.density",
    },
    "walls": {"grains": "grains", "forcing": "forcing"},
}

#: Arguments granpetsc passes only to plugins whose constructor names them (scene key they come
#: from): a wall may ask for the ``cell`` (scene.cell) and for its ``boundary`` (its name under
#: ``walls``). Like :data:`SUPPLIED`, they are never scene parameters.
OPTIONAL_SUPPLIED = {
    "forcing": {},
    "closure": {},
    "walls": {"cell": "cell", "boundary": "walls.<name>"},
}


def _optional_values(cls, section: str, values: dict) -> tuple[dict, dict]:
    """(supplied keys, values) of :data:`OPTIONAL_SUPPLIED` that ``cls``'s constructor names."""
    sig = _signature(cls)
    optional = OPTIONAL_SUPPLIED[section.split(".")[0]]
    if sig is None:
        return {}, {}
    named = {n for n, p in sig.parameters.items() if p.kind in _POSITIONAL_OR_KW}
    keys = {n: optional[n] for n in optional if n in named}
    return keys, {n: values[n] for n in keys}


def default_params(cls, section: str) -> dict:
    """Keyword defaults of ``cls``'s constructor that are plain YAML scalars (None excluded).

    Filled into the scene so that ``scene.yaml`` records every value a run used.
    """
    sig = _signature(cls)
    if sig is None:
        return {}
    supplied = {**SUPPLIED[section.split(".")[0]], **OPTIONAL_SUPPLIED[section.split(".")[0]]}
    return {
        n: p.default
        for n, p in sig.parameters.items()
        if p.kind in _POSITIONAL_OR_KW
        and n not in supplied
        and isinstance(p.default, (str, bool, int, float))
    }


def check_params(cls, section: str, params: dict, supplied: dict) -> None:
    """Check ``params`` against ``cls``'s constructor, which granpetsc also passes ``supplied``.

    ``supplied`` maps each argument granpetsc fills in itself to the scene key it comes from.
    """
    sig = _signature(cls)
    if sig is None:
        return
    plugin = getattr(cls, "__qualname__", repr(cls))
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values())
    named = {n: p for n, p in sig.parameters.items() if p.kind in _POSITIONAL_OR_KW}
    accepted = [n for n in named if n not in supplied]
    shown = ", ".join(accepted) if accepted else "none"
    for name in params:
        if name in supplied:
            raise InputError(
                f"{name!r} is not a parameter of {section}: granpetsc passes it to the plugin "
                f"from {supplied[name]}; set it there instead. Parameters {plugin} accepts: {shown}.",
                key=f"{section}.{name}",
            )
        if not var_kw and name not in named:
            import difflib

            close = difflib.get_close_matches(name, accepted, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise InputError(
                f"unknown parameter {shorten(name)} for {section} model {plugin}.{hint} "
                f"Parameters it accepts: {shown}.",
                key=f"{section}.{name}",
            )
    for name in supplied:
        if not var_kw and name not in named:
            raise InputError(
                f"the plugin {plugin} does not follow the plugin contract: its constructor has no "
                f"argument {name!r}, which granpetsc passes to every {section.split('.')[0]} plugin. "
                "Fix the plugin or choose another model.",
                key=f"{section}.model",
            )
    for name, value in params.items():
        p = named.get(name)
        if isinstance(value, bool) and p is not None and not isinstance(p.default, bool):
            raise InputError(
                f"expected a value, not {str(value).lower()}: parameter {name!r} of {section} model "
                f"{plugin} is not a true/false switch (only parameters whose default is true or "
                "false take one). Give the number it asks for, or leave it out for its default.",
                key=f"{section}.{name}",
            )
    for name, p in named.items():
        if p.default is inspect.Parameter.empty and name not in supplied and name not in params:
            raise InputError(
                f"missing required parameter {name!r} of {section} model {plugin}. "
                f"Parameters it accepts: {shown}.",
                key=f"{section}.{name}",
            )


def construct(cls, section: str, params: dict, supplied: dict, values: dict):
    """``cls(**values, **params)`` after :func:`check_params`; plugin errors become InputError.

    ``values`` are the arguments granpetsc fills in (keys as in ``supplied``).
    """
    check_params(cls, section, params, supplied)
    plugin = getattr(cls, "__qualname__", repr(cls))
    try:
        return cls(**values, **params)
    except ParameterError as exc:
        name = exc.name
        key = supplied.get(name) or (f"{section}.{name}" if name else section)
        raise InputError(f"{exc} (rejected by {section} model {plugin}).", key=key) from exc
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"{section} model {plugin} rejected its parameters: {exc}.", key=section
        ) from exc


def build_forcing(scene):
    """The forcing instance: ``Forcing(**scene.forcing.params)``."""
    cls = plugin_class("granpetsc.forcing", scene.forcing, "forcing")
    return construct(cls, "forcing", scene.forcing.params, {}, {})


def build_closure(scene):
    """The closure instance, given the grain restitution, diameter and density."""
    cls = plugin_class("granpetsc.closures", scene.closure, "closure")
    supplied = SUPPLIED["closure"]
    values = {
        "restitution": scene.grains.restitution,
        "diameter": scene.grains.diameter,
        "particle_density": scene.grains.density,
    }
    return construct(cls, "closure", scene.closure.params, supplied, values)


def build_wall(scene, name: str, forcing=None):
    """The wall ``name`` (base, side, lid): ``Wall(grains=..., forcing=..., **params)``, plus
    ``cell=scene.cell`` and ``boundary=name`` where the constructor names them.

    ``forcing`` defaults to a fresh :func:`build_forcing` instance.
    """
    if name not in scene.walls:
        raise InputError(f"no wall named {name!r}; walls: {', '.join(scene.walls)}", key=f"walls.{name}")
    if forcing is None:
        forcing = build_forcing(scene)
    spec = scene.walls[name]
    section = f"walls.{name}"
    cls = plugin_class("granpetsc.walls", spec, section)
    optional, extra = _optional_values(cls, section, {"cell": scene.cell, "boundary": name})
    supplied = {**SUPPLIED["walls"], **optional}
    values = {"grains": scene.grains, "forcing": forcing, **extra}
    for key in OPTIONAL_SUPPLIED["walls"]:
        if key in spec.params and key not in optional:
            raise InputError(f"{key!r} is not a wall parameter: granpetsc passes it (from "
                             f"{OPTIONAL_SUPPLIED['walls'][key]}) to the walls that ask for it.",
                             key=f"{section}.{key}")
    wall = construct(cls, section, spec.params, supplied, values)
    velocity_condition(wall, name)
    return wall


def build_walls(scene, forcing=None) -> dict:
    """Every wall of the scene, {name: instance}, sharing one forcing instance."""
    if forcing is None:
        forcing = build_forcing(scene)
    return {name: build_wall(scene, name, forcing) for name in scene.walls}
