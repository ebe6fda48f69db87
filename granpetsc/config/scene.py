"""Typed, validated scene (DESIGN §4): the dataclass tree that :func:`granpetsc.config.load_scene` returns.

All values are SI: lengths in m, mass in kg, density in kg/m³, times in s, temperatures per unit mass
in m²/s².  Instances are frozen; the ``params`` and ``petsc`` dicts are plain dicts and must not be
mutated.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

from granpetsc.constants import RANDOM_CLOSE_PACKING

#: Random close packing: the largest mean solid fraction a scene may ask for.
MAX_PACKING = RANDOM_CLOSE_PACKING

#: Wall names of the r–z cell, in the order bottom, side, top.
WALL_NAMES = ("base", "side", "lid")


@dataclass(frozen=True)
class Grains:
    """Monodisperse grains: ``count``, ``diameter`` d [m], ``mass`` m [kg], ``restitution`` e in (0, 1]."""

    count: int
    diameter: float
    mass: float
    restitution: float

    @property
    def density(self) -> float:
        """Solid (particle) density ρ_p = 6 m / (π d³) [kg/m³]."""
        return 6.0 * self.mass / (math.pi * self.diameter**3)

    @property
    def volume(self) -> float:
        """Volume of one grain π d³/6 [m³]."""
        return math.pi * self.diameter**3 / 6.0

    @property
    def solid_volume(self) -> float:
        """Total solid volume count · π d³/6 [m³]."""
        return self.count * self.volume

    def to_dict(self) -> dict:
        """Plain dict (mass, not density)."""
        return {
            "count": self.count,
            "diameter": self.diameter,
            "mass": self.mass,
            "restitution": self.restitution,
        }


@dataclass(frozen=True)
class Cell:
    """Cylindrical cell: ``radius`` R [m] and lid ``height`` H [m] above the base."""

    radius: float
    height: float

    @property
    def volume(self) -> float:
        """π R² H [m³]."""
        return math.pi * self.radius**2 * self.height

    def to_dict(self) -> dict:
        """Plain dict of SI floats."""
        return {"radius": self.radius, "height": self.height}


@dataclass(frozen=True)
class PluginSpec:
    """A plugin choice: ``model`` (registry name, ``"module:Object"`` or a class) and its ``params``."""

    model: object
    params: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The plugin's name as written in a scene file."""
        if isinstance(self.model, str):
            return self.model
        return f"{self.model.__module__}:{self.model.__qualname__}"

    def to_dict(self) -> dict:
        """``{"model": name, **params}``."""
        return {"model": self.name, **copy.deepcopy(self.params)}


@dataclass(frozen=True)
class Numerics:
    """Discretisation and run control.

    ``grid`` (nr, nz) cells; ``cycles`` maximum drive cycles; ``min_cycles`` before a periodic state
    may be declared; ``periodic_tol`` relative cycle-to-cycle change for a periodic state (a scene
    without a drive period is averaged in windows of √(d/g) instead of cycles, runs at most
    10 × ``cycles`` windows and stops at a steady state);
    ``output_phases`` phases per cycle written; ``end_time`` [s] or None (run by cycles);
    ``initial_temperature`` θ0 [m²/s²] or None (model default); ``phi_floor``, ``theta_floor``
    positivity floors (φ dimensionless, θ [m²/s²]); ``petsc`` PETSc options (no leading '-');
    ``periodic_acceleration`` how a driven cell reaches its periodic state: ``anderson``
    (Anderson mixing of the cycle map, the default) or ``none`` (the plain march);
    ``steady_solver`` how a static cell reaches its steady state: ``newton`` (a Newton solve of
    the steady equations with pseudo-transient continuation, the default) or ``march`` (time
    marching until the window change falls below ``periodic_tol``); ``min_cells_per_rank`` the
    fewest grid cells a rank gets: a run launched on more ranks than nr·nz/min_cells_per_rank
    solves on that many and lets the others sleep (small problems are slower on more ranks);
    ``wall_time_limit_s`` wall seconds after which a continuum run stops, checkpointed and
    resumable (status ``truncated``, e.g. inside an allocation's time limit), or None.
    """

    grid: tuple = (16, 64)
    cycles: int = 20
    min_cycles: int = 3
    periodic_tol: float = 1.0e-3
    output_phases: int = 12
    end_time: float | None = None
    initial_temperature: float | None = None
    phi_floor: float = 1.0e-8
    theta_floor: float = 1.0e-8
    petsc: dict = field(default_factory=dict)
    periodic_acceleration: str = "anderson"
    steady_solver: str = "newton"
    min_cells_per_rank: int = 4096
    wall_time_limit_s: float | None = None

    def to_dict(self) -> dict:
        """Plain dict; ``grid`` as a list; ``wall_time_limit_s`` only when set (a run-control
        key that resolved scenes of earlier versions do not have)."""
        out = {
            "grid": list(self.grid),
            "cycles": self.cycles,
            "min_cycles": self.min_cycles,
            "periodic_tol": self.periodic_tol,
            "output_phases": self.output_phases,
            "end_time": self.end_time,
            "initial_temperature": self.initial_temperature,
            "phi_floor": self.phi_floor,
            "theta_floor": self.theta_floor,
            "petsc": dict(self.petsc),
            "periodic_acceleration": self.periodic_acceleration,
            "steady_solver": self.steady_solver,
            "min_cells_per_rank": self.min_cells_per_rank,
        }
        if self.wall_time_limit_s is not None:
            out["wall_time_limit_s"] = self.wall_time_limit_s
        return out


@dataclass(frozen=True)
class Output:
    """Output file ``path`` (relative to the run's output directory), ``every_phase`` writing,
    the default PNGs (``plots``, :mod:`granpetsc.plot`) and ``checkpoint_interval_s``: wall
    seconds between extra checkpoints within a drive cycle (None: a continuum run checkpoints at
    the end of every cycle, and on SIGINT/SIGTERM, only)."""

    path: str = "result.h5"
    every_phase: bool = True
    plots: bool = True
    #: radii r* = r/d of the extra T*(z*), φ(z*) profiles in summary.json (the PEPT figures'
    #: r* = 0.72 and 13.5, thesis Figs. 3.2–3.6)
    profiles_at_r_star: tuple = ()
    checkpoint_interval_s: float | None = None

    def to_dict(self) -> dict:
        """Plain dict (``plots``, ``profiles_at_r_star`` and ``checkpoint_interval_s`` only when
        they differ from their defaults, so that scenes without them resolve as before)."""
        out = {"path": self.path, "every_phase": self.every_phase}
        if not self.plots:
            out["plots"] = False
        if self.profiles_at_r_star:
            out["profiles_at_r_star"] = list(self.profiles_at_r_star)
        if self.checkpoint_interval_s is not None:
            out["checkpoint_interval_s"] = self.checkpoint_interval_s
        return out


@dataclass(frozen=True)
class Scene:
    """A validated scene; ``source_path`` (the YAML file, or None) does not take part in equality.

    The scene of a model with its own layout (:func:`granpetsc.config.validate.scene_layout`,
    e.g. ``scaled_column``) has no cell: ``grains``, ``cell``, ``forcing`` and ``closure`` are
    None, ``walls`` is empty and its settings are plugin sections.
    """

    model: object
    grains: Grains
    cell: Cell
    walls: dict
    forcing: PluginSpec
    closure: PluginSpec
    numerics: Numerics = field(default_factory=Numerics)
    output: Output = field(default_factory=Output)
    #: sections declared by plugins (entry-point group ``granpetsc.sections``), {name: value}
    sections: dict = field(default_factory=dict)
    source_path: Path | None = field(default=None, compare=False)

    def section(self, name: str):
        """The value of the plugin-declared section ``name`` (e.g. ``"dem"``), or None."""
        return self.sections.get(name)

    def input_paths(self) -> list:
        """[(dotted key, path)] of the files the sections read (e.g. ``dem.restart``)."""
        return [(f"{name}.{key}", path) for name, value in self.sections.items()
                for key, path in getattr(value, "input_paths", dict)().items() if path]

    @property
    def model_name(self) -> str:
        """The model's name as written in a scene file."""
        if isinstance(self.model, str):
            return self.model
        return f"{self.model.__module__}:{self.model.__qualname__}"

    @property
    def mean_packing(self) -> float:
        """Mean solid fraction of the cell, count · π d³/6 / (π R² H)."""
        return self.grains.solid_volume / self.cell.volume

    def to_dict(self) -> dict:
        """The fully resolved scene as plain data (defaults filled, SI floats); YAML round-trips."""
        out = {
            "model": self.model_name,
            "grains": self.grains.to_dict() if self.grains is not None else None,
            "cell": self.cell.to_dict() if self.cell is not None else None,
            "walls": {name: spec.to_dict() for name, spec in self.walls.items()},
            "forcing": self.forcing.to_dict() if self.forcing is not None else None,
            "closure": self.closure.to_dict() if self.closure is not None else None,
            "numerics": self.numerics.to_dict(),
            "output": self.output.to_dict(),
        }
        for name, value in self.sections.items():
            out[name] = value.to_dict()
        if self.grains is None:   # a scene without a cell (its own layout)
            if self.numerics == Numerics():  # the r–z numerics mean nothing to it
                del out["numerics"]
            out = {k: v for k, v in out.items() if v not in (None, {})}
        return out

    def to_yaml(self) -> str:
        """:meth:`to_dict` as YAML text."""
        from .yamlio import dump_yaml

        return dump_yaml(self.to_dict())
