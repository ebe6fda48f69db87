"""The ``dem`` scene section of the soft-sphere DEM plugin (entry point ``granpetsc.sections``).

The core knows no DEM setting: it asks this module to validate a scene's ``dem`` section
(:func:`dem_section`) and keeps the returned :class:`Dem` in ``scene.section("dem")``. The
defaults are the thesis's Table 5-2 (mustard seeds, Kuwabara–Kono contacts of Eq. 5.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from granpetsc.config import fields
from granpetsc.errors import InputError

from . import vdist

#: Kuwabara–Kono coefficients (k [N m^-3/2], γ [N s m^-3/2]) of thesis Table 5-2 (mustard seeds).
DEM_CONTACTS = {
    "grain_grain": (5.60e6, 25.0),
    "grain_wall": (1.45e7, 48.0),
    "grain_base": (1.47e7, 58.0),
    "grain_lid": (1.45e7, 48.0),
}


@dataclass(frozen=True)
class Contact:
    """Normal force F = k δ^{3/2} + γ δ^{1/2} dδ/dt (thesis Eq. 5.1): ``k`` [N m^-3/2], ``gamma`` [N s m^-3/2]."""

    k: float
    gamma: float

    def to_dict(self) -> dict:
        """Plain dict."""
        return {"k": self.k, "gamma": self.gamma}


@dataclass(frozen=True)
class Dem:
    """Soft-sphere DEM settings (section ``dem``, read by the ``dem`` model; others ignore it).

    One :class:`Contact` per contact type (``grain_grain``, ``grain_wall`` the cylinder,
    ``grain_base``, ``grain_lid``); ``tension`` keeps the attractive tail of Eq. 5.1 (false clips
    the force at zero); ``dt`` [s]; ``lid`` a lid at cell.height above the moving base; ``warmup``
    [s] simulated before sampling, ``duration`` [s] sampled, ``sample_interval`` [s] between
    samples of the fields and kinetic energy; ``skin`` [m] of the Verlet list; ``seed`` and
    ``initial_speed`` [m/s, Gaussian σ per component] of the initial state; ``restart`` a
    checkpoint file to continue from (or None); ``velocity_distributions`` the regions whose
    velocity histograms are sampled (:class:`.vdist.VelocityDistributions`, or None).
    """

    grain_grain: Contact = field(default_factory=lambda: Contact(*DEM_CONTACTS["grain_grain"]))
    grain_wall: Contact = field(default_factory=lambda: Contact(*DEM_CONTACTS["grain_wall"]))
    grain_base: Contact = field(default_factory=lambda: Contact(*DEM_CONTACTS["grain_base"]))
    grain_lid: Contact = field(default_factory=lambda: Contact(*DEM_CONTACTS["grain_lid"]))
    tension: bool = True
    dt: float = 1.0e-7
    lid: bool = True
    warmup: float = 0.05
    duration: float = 0.1
    sample_interval: float = 1.0e-5
    skin: float | None = None
    seed: int = 1
    initial_speed: float = 0.3
    restart: str | None = None
    velocity_distributions: vdist.VelocityDistributions | None = None

    CONTACTS = ("grain_grain", "grain_wall", "grain_base", "grain_lid")

    def contact(self, name: str) -> Contact:
        """The :class:`Contact` of ``name`` (one of :attr:`CONTACTS`)."""
        return getattr(self, name)

    def input_paths(self) -> dict:
        """{key: path} of the files this section reads (the restart checkpoint)."""
        return {"restart": self.restart}

    def to_dict(self) -> dict:
        """Plain dict of SI values."""
        out = {name: self.contact(name).to_dict() for name in self.CONTACTS}
        out.update(tension=self.tension, dt=self.dt, lid=self.lid, warmup=self.warmup,
                   duration=self.duration, sample_interval=self.sample_interval, skin=self.skin,
                   seed=self.seed, initial_speed=self.initial_speed, restart=self.restart,
                   velocity_distributions=(self.velocity_distributions.to_dict()
                                           if self.velocity_distributions else None))
        return out


CONTACT_KEYS = ("k", "gamma")
DEM_KEYS = tuple(Dem().to_dict())


def dem_section(raw, grains) -> Dem:
    """The validated ``dem`` section of a scene with grains ``grains`` (``granpetsc.sections``
    entry point; an empty mapping gives the Table 5-2 defaults)."""
    d = fields.mapping(raw, "dem", "soft-sphere DEM settings")
    fields.check_keys(d, "dem", DEM_KEYS)
    k = "dem."
    values = {}
    for name in Dem.CONTACTS:
        default = Dem().contact(name).to_dict()
        c = fields.mapping(d.get(name, default), k + name, "Eq. 5.1 coefficients k and gamma")
        fields.check_keys(c, k + name, CONTACT_KEYS)
        c = {**default, **c}
        values[name] = Contact(
            k=fields.number(c["k"], f"{k}{name}.k", "stiffness k in N m^-3/2", minimum=0.0),
            gamma=fields.number(c["gamma"], f"{k}{name}.gamma", "damping gamma in N s m^-3/2",
                          minimum=0.0, exclusive=False),
        )
    base = Dem().to_dict()
    base.update({n: v for n, v in d.items() if n not in Dem.CONTACTS})
    dt = fields.number(base["dt"], k + "dt", "time step in s", minimum=0.0)
    sample_interval = fields.number(base["sample_interval"], k + "sample_interval", "s between samples",
                              minimum=0.0)
    if sample_interval < dt:
        raise InputError(f"must be at least dem.dt = {dt:g} s, got {sample_interval!r}.",
                         key=k + "sample_interval")
    duration = fields.number(base["duration"], k + "duration", "sampled time in s", minimum=0.0)
    if sample_interval > duration:
        raise InputError(
            f"the sample interval {sample_interval:g} s is longer than dem.duration = {duration:g} s: "
            "the run would take no sample. Make dem.sample_interval at most dem.duration.",
            key=k + "sample_interval")
    skin = base["skin"]
    skin = 0.2 * grains.diameter if skin is None else fields.length(skin, k + "skin", "Verlet skin",
                                                                grains.diameter)
    restart = base["restart"]
    if restart is not None:
        restart = fields.string(restart, k + "restart", "checkpoint file to continue from")
    return Dem(
        **values,
        tension=fields.boolean(base["tension"], k + "tension", "keep the attractive tail of Eq. 5.1"),
        dt=dt,
        lid=fields.boolean(base["lid"], k + "lid", "a lid at cell.height"),
        warmup=fields.number(base["warmup"], k + "warmup", "s before sampling", minimum=0.0, exclusive=False),
        duration=duration,
        sample_interval=sample_interval,
        skin=skin,
        seed=fields.integer(base["seed"], k + "seed", "random seed of the initial state", minimum=0),
        initial_speed=fields.number(base["initial_speed"], k + "initial_speed",
                              "initial velocity sigma in m/s", minimum=0.0, exclusive=False),
        restart=restart,
        velocity_distributions=vdist.parse(base["velocity_distributions"], grains.diameter),
    )
