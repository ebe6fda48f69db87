"""Scene file -> validated :class:`~granpetsc.config.scene.Scene` (DESIGN §4).

Every problem raises :class:`~granpetsc.errors.InputError` with ``key`` the dotted scene path at
fault and a message that says what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import math
import numbers
from pathlib import Path

from granpetsc import plugins
from granpetsc.errors import InputError, shorten

from . import build
from .scene import MAX_PACKING, WALL_NAMES, Cell, Grains, Numerics, Output, PluginSpec, Scene
from .units import _show
from .yamlio import check_depth, load_yaml_file, parse_value

#: The core's sections; plugins add theirs (entry-point group ``granpetsc.sections``).
CORE_KEYS = ("model", "grains", "cell", "walls", "forcing", "closure", "numerics", "output")
SECTION_GROUP = "granpetsc.sections"
#: Models whose scenes have their own layout (no cell) declare it here, by model name.
LAYOUT_GROUP = "granpetsc.scene_layouts"
GRAINS_KEYS = ("count", "diameter", "mass", "density", "restitution")
CELL_KEYS = ("radius", "height")
NUMERICS_KEYS = (*Numerics().to_dict(), "wall_time_limit_s")
#: numerics.periodic_acceleration and numerics.steady_solver values (the first is the default)
PERIODIC_ACCELERATIONS = ("anderson", "none")
STEADY_SOLVERS = ("newton", "march")
OUTPUT_KEYS = ("path", "every_phase", "plots", "profiles_at_r_star", "checkpoint_interval_s")

#: The 1-D column of the continuum model: ``numerics.grid`` is [nz], no side wall (adiabatic slip).
COLUMN_Z_MODEL = "kinetic_z"
COLUMN_Z_SIDE_WALL = {"model": "adiabatic", "slip": True}

DEFAULT_MODEL = "kinetic_rz"
DEFAULT_CLOSURE = {"model": "jenkins_richman"}
DEFAULT_WALLS = {"lid": {"model": "adiabatic"}}

#: Plugin parameters that are lengths (accept "8d", "1.5 mm") in every plugin of a section, besides
#: any names a plugin class lists in its ``length_params`` attribute.
LENGTH_PARAMS = {"forcing": ("amplitude",), "walls": (), "closure": ()}

_GROUPS = {"forcing": "granpetsc.forcing", "walls": "granpetsc.walls", "closure": "granpetsc.closures"}


from .fields import MAX_OUTPUT_PHASES, RESERVED_OUTPUT_STEMS
from .fields import boolean as _bool
from .fields import check_keys as _check_keys
from .fields import integer as _integer
from .fields import join as _join
from .fields import length as _length
from .fields import mapping as _mapping
from .fields import number as _number
from .fields import restitution as _restitution
from .fields import string as _string


# ----------------------------------------------------------------------------- sections


def _grains(raw) -> Grains:
    d = _mapping(raw, "grains", "grain properties")
    _check_keys(d, "grains", GRAINS_KEYS, required=("count", "diameter", "restitution"))
    count = _integer(d["count"], "grains.count", "number of grains", minimum=1)
    diameter = _length(d["diameter"], "grains.diameter", "grain diameter d in m")
    restitution = _restitution(d["restitution"], "grains.restitution", "grain-grain restitution")
    if "mass" in d and "density" in d:
        raise InputError(
            "give exactly one of grains.mass [kg] and grains.density [kg/m^3], not both "
            "(mass = density * pi d^3 / 6).",
            key="grains.density",
        )
    volume = math.pi * diameter**3 / 6.0
    if "mass" in d:
        mass = _number(d["mass"], "grains.mass", "mass of one grain in kg", minimum=0.0)
    elif "density" in d:
        density = _number(d["density"], "grains.density", "solid density in kg/m^3", minimum=0.0)
        mass = density * volume
    else:
        raise InputError(
            "missing the grain mass: give grains.mass (kg per grain) or grains.density "
            "(solid density in kg/m^3).",
            key="grains.mass",
        )
    return Grains(count=count, diameter=diameter, mass=mass, restitution=restitution)


def _cell(raw, grains: Grains) -> Cell:
    d = _mapping(raw, "cell", "cell dimensions")
    _check_keys(d, "cell", CELL_KEYS, required=CELL_KEYS)
    dia = grains.diameter
    radius = _length(d["radius"], "cell.radius", "cell radius R", dia)
    height = _length(d["height"], "cell.height", "lid height H above the base", dia)
    if radius <= dia:
        raise InputError(
            f"the cell radius R = {radius:.4g} m must be larger than the grain diameter "
            f"d = {dia:.4g} m (the continuum model needs R >> d); increase cell.radius or reduce "
            "grains.diameter.",
            key="cell.radius",
        )
    if height <= dia:
        raise InputError(
            f"the lid height H = {height:.4g} m must be larger than the grain diameter d = {dia:.4g} m.",
            key="cell.height",
        )
    available = MAX_PACKING * math.pi * radius**2 * height
    if grains.solid_volume >= available:
        h_min = grains.solid_volume / (MAX_PACKING * math.pi * radius**2)
        raise InputError(
            f"the {grains.count} grains do not fit below the lid: their solid volume "
            f"{grains.solid_volume:.4g} m^3 would fill {grains.solid_volume / (available / MAX_PACKING):.3f} "
            f"of the cell, more than random close packing ({MAX_PACKING}). The minimum height for "
            f"this radius is {h_min:.4g} m ({h_min / dia:.3g}d); set cell.height above that (a "
            "fluidized bed needs several times more), or increase cell.radius or reduce grains.count.",
            key="cell.height",
        )
    return Cell(radius=radius, height=height)


def _plugin_spec(raw, section: str, group: str, grains: Grains, default_model=None) -> PluginSpec:
    """Check a plugin section ``{model: name, **params}`` (a bare name is shorthand)."""
    if raw is None and default_model is not None:
        raw = {"model": default_model}
    if isinstance(raw, str) or isinstance(raw, type):
        raw = {"model": raw}
    d = _mapping(raw, section, "a plugin 'model' and its parameters")
    for k in d:
        if not isinstance(k, str):
            raise InputError(f"parameter names must be strings, got {_show(k)}", key=section)
    model = d.get("model", default_model)
    if model is None:
        names = ", ".join(plugins.names(group)) or "(none installed)"
        raise InputError(
            f"missing required key 'model' in '{section}': name the plugin to use. Installed "
            f"{group} plugins: {names}.",
            key=f"{section}.model",
        )
    if not isinstance(model, type):
        model = _string(model, f"{section}.model", f"name of a {group} plugin")
    params = {k: copy.deepcopy(v) for k, v in d.items() if k != "model"}
    cls = build.plugin_class(group, PluginSpec(model=model), section)
    lengths = set(LENGTH_PARAMS[section.split(".")[0]]) | set(getattr(cls, "length_params", ()) or ())
    for name in lengths:
        if name in params and params[name] is not None:
            params[name] = _length(params[name], f"{section}.{name}", f"{name}, a length", grains.diameter)
    if "restitution" in params:
        params["restitution"] = _restitution(params["restitution"], f"{section}.restitution")
    for name, value in build.default_params(cls, section).items():
        params.setdefault(name, value)
    return PluginSpec(model=model, params=params)


def _walls(raw, grains: Grains, column_z: bool = False) -> dict:
    d = dict(DEFAULT_WALLS)
    if column_z:  # a 1-D column has no side wall: the adiabatic slip wall stands for none
        d["side"] = dict(COLUMN_Z_SIDE_WALL)
    if raw is None:
        raw = {}
    user = _mapping(raw, "walls", "wall names (base, side, lid) to wall models")
    _check_keys(user, "walls", WALL_NAMES, required=("base",) if column_z else ("base", "side"))
    d.update(user)
    return {
        name: _plugin_spec(d[name], f"walls.{name}", "granpetsc.walls", grains) for name in WALL_NAMES
    }


def _grid(value, dims: int = 2) -> tuple:
    key = "numerics.grid"
    msg = "grid must be two integers [nr, nz] >= 2 (cells in r and in z), e.g. [16, 64]"
    if dims == 1:
        msg = (f"model {COLUMN_Z_MODEL} is a 1-D column: grid must be one integer [nz] >= 2 "
               f"(cells in z), e.g. [120]")
    if not isinstance(value, (list, tuple)) or len(value) != dims:
        raise InputError(f"{msg}; got {_show(value) if not isinstance(value, list) else value}.", key=key)
    out = []
    for n in value:
        if isinstance(n, float) and n.is_integer():
            n = int(n)
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
            raise InputError(f"{msg}; got {list(value)}.", key=key)
        out.append(int(n))
    return tuple(out)


def _petsc(value) -> dict:
    key = "numerics.petsc"
    d = _mapping(value if value is not None else {}, key, "PETSc option names to values")
    out = {}
    for k, v in d.items():
        if not isinstance(k, str) or not k.strip("-").strip():
            raise InputError(f"PETSc option names must be non-empty strings, got {_show(k)}.", key=key)
        name = k.strip().lstrip("-")
        if isinstance(v, (dict, list)):
            raise InputError(
                f"the value of PETSc option {name!r} must be a scalar (string, number, true/false or "
                f"null for a flag), got {_show(v)}; write options flat, e.g. snes_rtol: 1e-8.",
                key=_join(key, k),
            )
        out[name] = v
    return out


def _numerics(raw, grid_dims: int = 2) -> Numerics:
    d = _mapping(raw if raw is not None else {}, "numerics", "numerical settings")
    _check_keys(d, "numerics", NUMERICS_KEYS)
    base = Numerics().to_dict()
    if grid_dims == 1:
        base["grid"] = base["grid"][1:]   # the default grid's nz
    base.update(d)
    k = "numerics."
    cycles = _integer(base["cycles"], k + "cycles", "maximum number of drive cycles", minimum=1)
    min_cycles = _integer(base["min_cycles"], k + "min_cycles", "cycles before periodicity", minimum=1)
    if min_cycles > cycles:
        raise InputError(
            f"min_cycles ({min_cycles}) must not exceed cycles ({cycles}).", key=k + "min_cycles"
        )
    return Numerics(
        grid=_grid(base["grid"], grid_dims),
        cycles=cycles,
        min_cycles=min_cycles,
        periodic_tol=_number(
            base["periodic_tol"], k + "periodic_tol", "relative cycle-to-cycle change", minimum=0.0
        ),
        output_phases=_output_phases(base["output_phases"]),
        end_time=_number(base["end_time"], k + "end_time", "end time in s", minimum=0.0, null=True),
        initial_temperature=_number(
            base["initial_temperature"],
            k + "initial_temperature",
            "initial granular temperature in m^2/s^2",
            minimum=0.0,
            null=True,
        ),
        phi_floor=_number(
            base["phi_floor"], k + "phi_floor", "packing-fraction floor", minimum=0.0, maximum=0.1
        ),
        theta_floor=_number(base["theta_floor"], k + "theta_floor", "temperature floor in m^2/s^2", minimum=0.0),
        petsc=_petsc(base["petsc"]),
        periodic_acceleration=_choice(base["periodic_acceleration"], k + "periodic_acceleration",
                                      PERIODIC_ACCELERATIONS),
        steady_solver=_choice(base["steady_solver"], k + "steady_solver", STEADY_SOLVERS),
        min_cells_per_rank=_integer(base["min_cells_per_rank"], k + "min_cells_per_rank",
                                    "fewest grid cells per rank", minimum=1),
        wall_time_limit_s=_number(base.get("wall_time_limit_s"), k + "wall_time_limit_s",
                                  "wall seconds before the run stops resumably", minimum=0.0,
                                  null=True),
    )


def _output_phases(value) -> int:
    key = "numerics.output_phases"
    n = _integer(value, key, "phases per cycle", minimum=1)
    if n > MAX_OUTPUT_PHASES:
        raise InputError(
            f"must be at most {MAX_OUTPUT_PHASES} phases per cycle (each phase keeps a copy of the "
            f"fields and is a time the solver must hit), got {n}. The thesis uses 6 or 12.", key=key)
    return n


def _output_name(value) -> str:
    """``output.path``: a plain file name inside OUTDIR, ``<stem>.h5`` (XDMF beside it)."""
    key = "output.path"
    name = _string(value, key, "HDF5 file name inside the output directory")
    fix = ("Give a plain file name such as result.h5: the file is always written inside the output "
           "directory (-o OUTDIR); choose the directory with -o.")
    if "/" in name or "\\" in name or "\0" in name or name in (".", ".."):
        raise InputError(f"{shorten(name)} is not a plain file name. {fix}", key=key)
    stem, dot, suffix = name.rpartition(".")
    if not dot:
        stem, suffix = name, "h5"
    if suffix != "h5" or not stem or stem.startswith("."):
        raise InputError(
            f"{shorten(name)} must be a visible file name ending in .h5 (the XDMF index is written "
            f"beside it as <name>.xdmf). {fix}", key=key)
    if stem in RESERVED_OUTPUT_STEMS:
        raise InputError(
            f"{shorten(name)} is a name the run writes itself ({', '.join(RESERVED_OUTPUT_STEMS)}"
            " .h5/.json/.yaml/.log); the result would overwrite it or be overwritten. Choose another "
            "name, e.g. result.h5.", key=key)
    return f"{stem}.h5"


def _choice(value, key: str, choices) -> str:
    """One of the strings ``choices``; InputError naming the key and the choices otherwise."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"must be one of {', '.join(choices)}, got {_show(value)}.", key=key)
    return value


def _output(raw) -> Output:
    d = _mapping(raw if raw is not None else {}, "output", "output settings")
    _check_keys(d, "output", OUTPUT_KEYS)
    base = Output().to_dict()
    base.update(d)
    return Output(
        path=_output_name(base["path"]),
        every_phase=_bool(base["every_phase"], "output.every_phase", "write every output phase"),
        plots=_bool(base.get("plots", True), "output.plots", "write the default PNGs into OUTDIR"),
        profiles_at_r_star=_radii(base.get("profiles_at_r_star", ())),
        checkpoint_interval_s=_number(base.get("checkpoint_interval_s"), "output.checkpoint_interval_s",
                                      "wall seconds between checkpoints", minimum=0.0, null=True),
    )


def _radii(value) -> tuple:
    """``output.profiles_at_r_star``: a list of radii r/d ≥ 0 (checked against the cell later)."""
    key = "output.profiles_at_r_star"
    if not isinstance(value, (list, tuple)):
        raise InputError(f"expected a list of radii r* = r/d, e.g. [0.72, 13.5], got "
                         f"{_show(value)}.", key=key)
    return tuple(_number(v, key, "radius r* = r/d", minimum=0.0, exclusive=False) for v in value)


def _top_keys() -> tuple:
    """The sections a scene may have: the core's and those plugins declare (by name only: a
    plugin's module is imported only when its section is present)."""
    return CORE_KEYS + tuple(n for n in plugins.available(SECTION_GROUP) if n not in CORE_KEYS)


def _plugin_sections(d, grains) -> dict:
    """{name: value} of the plugin-declared sections present in scene mapping ``d``, each
    validated by its plugin's ``parse(raw, grains)`` (entry point ``granpetsc.sections``)."""
    return {name: plugins.load(SECTION_GROUP, name)(d[name], grains)
            for name in plugins.available(SECTION_GROUP) if d.get(name) is not None}


def scene_layout(model):
    """The scene layout a model plugin declares (entry point group ``granpetsc.scene_layouts``,
    by the model's name; a model class may carry it as ``scene_layout``), or None for a cell
    scene. A layout names the ``core_sections`` its scenes have besides ``model``, its own
    ``sections`` {name: parse(raw, grains=None)}, what to say of an ``absent`` section, and
    ``describe(scene)`` for ``granpetsc check``."""
    if not isinstance(model, str):
        return getattr(model, "scene_layout", None)
    if model in plugins.available(LAYOUT_GROUP):
        return plugins.load(LAYOUT_GROUP, model)
    return None


def _layout_scene(d, model, layout, source_path) -> Scene:
    """A scene of a model with its own ``layout``: the core sections it names and its own
    sections; no grains, cell, walls, forcing or closure."""
    allowed = ("model", *layout.core_sections, *layout.sections)
    name = model if isinstance(model, str) else getattr(model, "name", model)
    for section in d:
        if section not in allowed:
            raise InputError(f"model {name} has no '{section}' section: {layout.absent}. Remove "
                             "it.", key=section)
    core = {"numerics": _numerics, "output": _output}
    given = {k: core[k](d.get(k)) for k in layout.core_sections}
    return Scene(model=model, grains=None, cell=None, walls={}, forcing=None, closure=None,
                 sections={k: parse(d.get(k), None) for k, parse in layout.sections.items()},
                 source_path=Path(source_path) if source_path is not None else None, **given)


def _model(raw):
    if raw is None:
        raw = DEFAULT_MODEL
    if isinstance(raw, type):
        return raw
    name = _string(raw, "model", "name of a granpetsc.models plugin")
    if ":" in name:
        plugins.refuse_import_path("granpetsc.models", name, key="model")
    eps = plugins.available("granpetsc.models")
    if name not in eps:
        close = difflib.get_close_matches(name, list(eps), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise InputError(
            f"unknown model {shorten(name)}.{hint} Installed granpetsc.models plugins: "
            f"{', '.join(eps) or '(none installed)'}.",
            key="model",
        )
    return name


def _is_column_z(model) -> bool:
    """True for the 1-D column model (by name, or a model class named so)."""
    return (model if isinstance(model, str) else getattr(model, "name", None)) == COLUMN_Z_MODEL


def check_column_z_side_wall(side: PluginSpec) -> None:
    """A 1-D column stands for a laterally uniform cell: refuse a side wall it would ignore."""
    if side.model != COLUMN_Z_SIDE_WALL["model"] or side.params.get("slip") is not True:
        raise InputError(
            f"model {COLUMN_Z_MODEL} is a laterally uniform 1-D column: it has no side wall (no "
            f"side losses, no wall friction), so walls.side must be left out or be {{model: "
            f"adiabatic, slip: true}} (--set walls.side=adiabatic --set walls.side.slip=true); "
            f"got {side.to_dict()}. Use model kinetic_rz for a cell whose side wall matters.",
            key="walls.side")


# ----------------------------------------------------------------------------- public API


def scene_from_dict(d, source_path=None, *, check_plugins: bool = True) -> Scene:
    """Validate the raw scene mapping ``d`` and return a :class:`Scene`.

    With ``check_plugins`` (the default) the forcing, walls and closure are built once, exactly as
    the model builds them, so that their parameter errors are reported here.
    """
    top_keys = _top_keys()
    d = _mapping(d, "", f"sections ({', '.join(top_keys)})")
    _check_keys(d, "", top_keys)
    model = _model(d.get("model"))
    layout = scene_layout(model)
    if layout is not None:
        return _layout_scene(d, model, layout, source_path)
    _check_keys(d, "", top_keys, required=("grains", "cell", "walls", "forcing"))
    grains = _grains(d["grains"])
    cell = _cell(d["cell"], grains)
    forcing = _plugin_spec(d["forcing"], "forcing", "granpetsc.forcing", grains)
    column_z = _is_column_z(model)
    walls = _walls(d["walls"], grains, column_z)
    if column_z:
        check_column_z_side_wall(walls["side"])
    closure = _plugin_spec(
        d.get("closure"), "closure", "granpetsc.closures", grains, default_model=DEFAULT_CLOSURE["model"]
    )
    scene = Scene(
        model=model,
        grains=grains,
        cell=cell,
        walls=walls,
        forcing=forcing,
        closure=closure,
        numerics=_numerics(d.get("numerics"), 1 if column_z else 2),
        output=_output(d.get("output")),
        sections=_plugin_sections(d, grains),
        source_path=Path(source_path) if source_path is not None else None,
    )
    r_max = cell.radius / grains.diameter
    for r_star in scene.output.profiles_at_r_star:
        if r_star > r_max:
            raise InputError(f"r* = {r_star:g} is outside the cell (R/d = {r_max:.4g}); give "
                             "radii between 0 and R/d.", key="output.profiles_at_r_star")
    if check_plugins:
        validate_plugins(scene)
    return scene


def validate_plugins(scene: Scene) -> None:
    """Build the forcing, every wall and the closure once; InputError naming the key on failure."""
    forcing = build.build_forcing(scene)
    build.build_walls(scene, forcing)
    build.build_closure(scene)


def apply_overrides(d: dict, overrides=()) -> dict:
    """Apply ``--set key.path=value`` strings to the raw scene mapping ``d`` (in place; returned).

    The value is read as YAML (``0.7``, ``8d``, ``[8, 32]``, ``null``); missing intermediate mappings
    are created; the result is validated later, so an unknown key is reported with its path.
    """
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise InputError(
                f"--set expects key.path=value (e.g. --set walls.base.restitution=0.7), got {shorten(item)}.",
                key=None,
            )
        path, _, text = item.partition("=")
        path = path.strip()
        parts = path.split(".")
        if not path or any(not p.strip() for p in parts):
            raise InputError(
                f"bad --set key path {shorten(path)}: use dotted scene keys such as numerics.grid.",
                key=path or None,
            )
        value = parse_value(text, path)
        node = d
        for i, part in enumerate(parts[:-1]):
            here = ".".join(parts[: i + 1])
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif isinstance(child, (str, type)) and (
                here in ("forcing", "closure") or (len(parts) > 2 and parts[0] == "walls" and i == 1)
            ):
                child = node[part] = {"model": child}  # plugin shorthand 'lid: adiabatic'
            elif not isinstance(child, dict):
                raise InputError(
                    f"cannot apply --set {path}: '{here}' is {_show(child)}, not a mapping.",
                    key=path,
                )
            node = child
        node[parts[-1]] = value
    return d


def load_scene(path, overrides=()) -> Scene:
    """Read, override (``--set`` strings) and validate the YAML scene file ``path``."""
    path = Path(path)
    raw = load_yaml_file(path, "scene file")
    if not isinstance(raw, dict):
        raise InputError(
            f"the top level of scene file {str(path)!r} must be a mapping of sections "
            f"({', '.join(_top_keys())}), got {_show(raw)}.",
        )
    apply_overrides(raw, overrides)
    check_depth(raw, "the scene with its --set overrides")
    return scene_from_dict(raw, source_path=path)
