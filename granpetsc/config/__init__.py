"""YAML scene -> validated, typed :class:`Scene` (units, defaults, clear errors); DESIGN §4.

>>> scene = load_scene("configs/nmr_38hz.yaml", ["numerics.grid=[8,32]"])   # doctest: +SKIP
>>> closure = build_closure(scene)                                          # doctest: +SKIP
"""

from .build import build_closure, build_forcing, build_wall, build_walls
from .scene import MAX_PACKING, WALL_NAMES, Cell, Grains, Numerics, Output, PluginSpec, Scene
from .units import parse_length
from .validate import (
    apply_overrides, load_scene, scene_from_dict, scene_layout, validate_plugins,
)
from .yamlio import dump_yaml, load_yaml

__all__ = [
    "MAX_PACKING",
    "WALL_NAMES",
    "Cell",
    "Grains",
    "Numerics",
    "Output",
    "PluginSpec",
    "Scene",
    "apply_overrides",
    "build_closure",
    "build_forcing",
    "build_wall",
    "build_walls",
    "dump_yaml",
    "load_scene",
    "load_yaml",
    "parse_length",
    "scene_from_dict",
    "scene_layout",
    "validate_plugins",
]
