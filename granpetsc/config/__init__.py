"""YAML scene -> validated, typed :class:`Scene` (units, defaults, clear errors); DESIGN §4.

>>> scene = load_scene("configs/nmr_38hz.yaml", ["numerics.grid=[8,32]"])   # doctest: +SKIP
>>> closure = build_closure(scene)                                          # doctest: +SKIP
"""

from .build import build_closure, build_forcing, build_wall, build_walls
from .scene import (
    COLUMN_A_FITS, MAX_PACKING, WALL_NAMES, Cell, Column, Grains, Numerics,
    Output, PluginSpec, Scene, column_a,
)
from .units import parse_length
from .validate import apply_overrides, load_scene, scene_from_dict, validate_plugins
from .yamlio import dump_yaml, load_yaml

__all__ = [
    "COLUMN_A_FITS",
    "MAX_PACKING",
    "WALL_NAMES",
    "Cell",
    "Column",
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
    "column_a",
    "dump_yaml",
    "load_scene",
    "load_yaml",
    "parse_length",
    "scene_from_dict",
    "validate_plugins",
]
