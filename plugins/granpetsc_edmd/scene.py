"""The ``edmd`` scene section of the event-driven hard-sphere MD plugin (entry point
``granpetsc.sections``).

The core knows no MD setting: it asks this module to validate a scene's ``edmd`` section
(:func:`edmd_section`) and keeps the returned :class:`Edmd` in ``scene.section("edmd")``.
"""

from __future__ import annotations

from dataclasses import dataclass

from granpetsc.config import fields


@dataclass(frozen=True)
class Edmd:
    """Event-driven hard-sphere MD settings (section ``edmd``, read by the ``edmd`` model).

    Run lengths are counted in collisions (grain–grain and grain–wall): ``warmup_collisions``
    before sampling, ``collisions`` sampled; ``seed`` of the random insertion and initial
    velocities (realisation k uses seed + k); ``tc`` [s] the TC-model threshold (restitution 1 for
    a collision of a grain that collided less than tc before; 0 disables it); ``v_min`` [m/s] the
    normal approach speed below which a collision is elastic (0 disables it); ``sample_interval``
    [s] between samples of the fields and kinetic energy; ``initial_speed`` [m/s, Gaussian σ per
    component]; ``lid`` a lid at cell.height above the moving base; ``realisations`` independent
    realisations averaged (None: one per MPI rank); ``debug`` checks overlaps at every event;
    ``restart`` the output directory of a run whose checkpoints to continue (or None).
    """

    warmup_collisions: int = 100_000
    collisions: int = 1_000_000
    seed: int = 1
    tc: float = 1.0e-6
    v_min: float = 0.01
    sample_interval: float = 1.0e-3
    initial_speed: float = 0.3
    lid: bool = True
    realisations: int | None = None
    debug: bool = False
    restart: str | None = None

    def to_dict(self) -> dict:
        """Plain dict of SI values."""
        return {"warmup_collisions": self.warmup_collisions, "collisions": self.collisions,
                "seed": self.seed, "tc": self.tc, "v_min": self.v_min,
                "sample_interval": self.sample_interval,
                "initial_speed": self.initial_speed, "lid": self.lid,
                "realisations": self.realisations, "debug": self.debug, "restart": self.restart}


#: the keys of the section
EDMD_KEYS = tuple(Edmd().to_dict())


def edmd_section(raw, grains) -> Edmd:
    """The validated ``edmd`` section (``granpetsc.sections`` entry point; an empty mapping gives
    the defaults). ``grains`` is unused: no MD setting depends on them."""
    d = fields.mapping(raw, "edmd", "event-driven MD settings")
    fields.check_keys(d, "edmd", EDMD_KEYS)
    k = "edmd."
    v = {**Edmd().to_dict(), **d}
    realisations = v["realisations"]
    if realisations is not None:
        realisations = fields.integer(realisations, k + "realisations", "independent realisations")
    restart = v["restart"]
    if restart is not None:
        restart = fields.string(restart, k + "restart", "output directory of the run to continue")
    return Edmd(
        warmup_collisions=fields.integer(v["warmup_collisions"], k + "warmup_collisions",
                                         "collisions before sampling", minimum=0),
        collisions=fields.integer(v["collisions"], k + "collisions", "collisions sampled"),
        seed=fields.integer(v["seed"], k + "seed", "random seed of the initial state", minimum=0),
        tc=fields.number(v["tc"], k + "tc", "TC-model threshold in s, 0 disables", minimum=0.0,
                         exclusive=False),
        v_min=fields.number(v["v_min"], k + "v_min",
                            "m/s below which collisions are elastic, 0 disables", minimum=0.0,
                            exclusive=False),
        sample_interval=fields.number(v["sample_interval"], k + "sample_interval",
                                      "s between samples", minimum=0.0),
        initial_speed=fields.number(v["initial_speed"], k + "initial_speed",
                                    "initial velocity sigma in m/s", minimum=0.0, exclusive=False),
        lid=fields.boolean(v["lid"], k + "lid", "a lid at cell.height"),
        realisations=realisations,
        debug=fields.boolean(v["debug"], k + "debug", "check overlaps at every event"),
        restart=restart,
    )
