"""The ``scaled_column`` model's scene: section ``column`` and its layout (no cell).

The core knows no chapter-7 setting. A ``scaled_column`` scene has the core sections ``model``,
``numerics`` and ``output`` and this plugin's ``column`` section, and no grains, cell, walls,
forcing or closure: :class:`ColumnScene` (entry point ``granpetsc.scene_layouts``) says so, and
:func:`column_section` (entry point ``granpetsc.sections``) validates the section; the core keeps
the returned :class:`Column` in ``scene.section("column")``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from granpetsc.config import fields
from granpetsc.config.units import _show
from granpetsc.errors import InputError

#: the model that reads the section
MODEL = "scaled_column"


#: The thesis's fits of a in C_φ = 1 + aηχ (§7.8, Figs. 7.16–7.18), by restitution e.
COLUMN_A_FITS = {0.70: 4.14, 0.85: 5.31, 0.98: 5.97}


def column_a(restitution: float):
    """a of C_φ for ``restitution``: the thesis's fit at e = 0.70, 0.85, 0.98, piecewise-linear
    between them; None outside [0.70, 0.98]."""
    es = sorted(COLUMN_A_FITS)
    if not es[0] <= restitution <= es[-1]:
        return None
    for lo, hi in zip(es, es[1:]):
        if restitution <= hi:
            t = (restitution - lo) / (hi - lo)
            return COLUMN_A_FITS[lo] + t * (COLUMN_A_FITS[hi] - COLUMN_A_FITS[lo])
    return COLUMN_A_FITS[es[-1]]


@dataclass(frozen=True)
class Column:
    """The chapter-7 scaled column (section ``column``, read by the ``scaled_column`` model).

    ``N_star`` = N d² √(1−e²) (N grains per unit base area), ``Fr`` = ⟨V²⟩/(gd), ``restitution``
    e (enters only through ``a``), ``a`` of C_φ = 1 + aη0χ(η0) (Eq. 7.16; default
    :func:`column_a`), ``gravity`` 'physical' (Eq. 7.12 with the π/6 restored) or 'literal',
    ``collisional_conductivity`` 'printed' (72/π^{3/2}, Eq. 7.7) or 'enskog' (24/π^{3/2});
    numerics: ``nodes`` Chebyshev nodes in the mass coordinate (None: chosen automatically until
    the series has converged), Newton ``tolerance`` on ln T*; output: ``profile_points`` heights from
    the base to where only ``profile_mass_fraction`` of the grains lie above.
    """

    N_star: float = 1.0
    Fr: float = 4.0
    restitution: float = 0.85
    a: float = 5.31
    gravity: str = "physical"
    collisional_conductivity: str = "printed"
    nodes: int | None = None
    tolerance: float = 1.0e-11
    profile_points: int = 201
    profile_mass_fraction: float = 1.0e-4

    GRAVITY = ("physical", "literal")
    CONDUCTIVITY = ("printed", "enskog")

    @property
    def a_source(self) -> str:
        """Where ``a`` comes from: the thesis's fit, an interpolation between fits, or the scene."""
        fit = column_a(self.restitution)
        if fit is not None and math.isclose(self.a, fit, rel_tol=0.0, abs_tol=1e-12):
            if self.restitution in COLUMN_A_FITS:
                return f"thesis fit at e = {self.restitution:g} (§7.8)"
            return ("interpolated linearly between the thesis fits at e = 0.70, 0.85, 0.98 "
                    "(§7.8): not a fit of its own")
        return "scene"

    def to_dict(self) -> dict:
        """Plain dict."""
        return {"N_star": self.N_star, "Fr": self.Fr, "restitution": self.restitution, "a": self.a,
                "gravity": self.gravity, "collisional_conductivity": self.collisional_conductivity,
                "nodes": self.nodes, "tolerance": self.tolerance,
                "profile_points": self.profile_points,
                "profile_mass_fraction": self.profile_mass_fraction}


#: the keys of the section
COLUMN_KEYS = tuple(Column().to_dict())


def column_section(raw, grains=None) -> Column:
    """The validated ``column`` section (entry point ``granpetsc.sections``; None or an empty
    mapping gives the defaults). ``grains`` is None in a ``scaled_column`` scene: a scene with
    grains is a cell scene, whose models do not read the column, and is refused."""
    if grains is not None:
        raise InputError(f"the 'column' section is read only by model {MODEL!r}, which has no "
                         "grains, cell, walls or forcing. Remove 'column', or set model: "
                         f"{MODEL} and remove the cell's sections.", key="column")
    d = fields.mapping(raw if raw is not None else {}, "column", "scaled-column settings (thesis ch. 7)")
    fields.check_keys(d, "column", COLUMN_KEYS)
    k = "column."
    base = Column().to_dict()
    base.update(d)
    e = fields.number(base["restitution"], k + "restitution",
                "grain restitution e, 0 < e < 1 (the scaling divides by 1 - e^2)", minimum=0.0)
    if e >= 1.0:
        raise InputError(f"must satisfy 0 < e < 1 (the scaled variables of Eq. 7.10-7.11 divide by "
                         f"sqrt(1 - e^2)), got {e!r}.", key=k + "restitution")
    if "a" in d:
        a = fields.number(d["a"], k + "a", "coefficient a of C_phi = 1 + a eta0 chi(eta0), Eq. 7.16",
                    minimum=0.0, exclusive=False)
    else:
        a = column_a(e)
        if a is None:
            raise InputError(
                f"no default for a at e = {e:g}: the thesis fits a = 4.14, 5.31, 5.97 only at e = "
                "0.70, 0.85, 0.98 (interpolated between them); give column.a explicitly for e "
                "outside [0.70, 0.98].", key=k + "a")
    choices = {"gravity": Column.GRAVITY, "collisional_conductivity": Column.CONDUCTIVITY}
    for name, allowed in choices.items():
        if base[name] not in allowed:
            raise InputError(f"must be one of {', '.join(allowed)}, got {_show(base[name])}.",
                             key=k + name)
    nodes = base["nodes"]
    if nodes is not None:
        nodes = fields.integer(nodes, k + "nodes", "Chebyshev nodes in the mass coordinate, or null",
                         minimum=8)
    fraction = fields.number(base["profile_mass_fraction"], k + "profile_mass_fraction",
                       "fraction of the grains above the top of the output profile", minimum=0.0)
    if fraction >= 1.0:
        raise InputError(f"must be < 1 (fraction of the grains above the profile's top), got "
                         f"{fraction!r}.", key=k + "profile_mass_fraction")
    return Column(
        N_star=fields.number(base["N_star"], k + "N_star", "scaled loading N d^2 sqrt(1 - e^2)", minimum=0.0),
        Fr=fields.number(base["Fr"], k + "Fr", "Froude number <V^2>/(g d)", minimum=0.0),
        restitution=e, a=a, gravity=base["gravity"],
        collisional_conductivity=base["collisional_conductivity"], nodes=nodes,
        tolerance=fields.number(base["tolerance"], k + "tolerance", "Newton tolerance on ln T*",
                          minimum=0.0, maximum=1e-3),
        profile_points=fields.integer(base["profile_points"], k + "profile_points",
                                "heights in the output profile", minimum=2),
        profile_mass_fraction=fraction,
    )


class ColumnScene:
    """Scene layout of ``scaled_column`` (entry point ``granpetsc.scene_layouts``): the core
    sections it reads and its own; what it says about a section it has not."""

    core_sections = ("numerics", "output")
    sections = {"column": column_section}
    absent = ("it is the scaled semi-infinite column of thesis ch. 7 (loading, drive and "
              "restitution are column.N_star, column.Fr and column.restitution)")

    @staticmethod
    def describe(scene) -> str:
        """``granpetsc check``'s summary of a ``scaled_column`` scene (scaled variables)."""
        c = scene.section("column")
        nodes = "automatic" if c.nodes is None else str(c.nodes)
        return "\n".join([
            f"scene OK: {scene.source_path or '<dict>'}",
            f"  model     {scene.model_name}",
            f"  column    N* = {c.N_star:g}, Fr = {c.Fr:g}, e = {c.restitution:g}, a = {c.a:g} ({c.a_source})",
            f"  variants  gravity {c.gravity}, collisional conductivity {c.collisional_conductivity}",
            f"  numerics  Chebyshev nodes {nodes}, Newton tolerance {c.tolerance:g}; profile of "
            f"{c.profile_points} heights up to {c.profile_mass_fraction:g} of the grains above",
            f"  output    {scene.output.path}",
        ])
