"""What the core asks of plugins (DESIGN §3, §11): one typed statement of each contract.

The Protocols below are the contracts of the four entry-point groups, with their optional
attributes and the defaults the core assumes when a plugin leaves one out. They are structural
(``typing.Protocol``): a plugin does not inherit from them, it only has to look like them, and the
kits in :mod:`granpetsc.testing` (``check_closure``, ``check_wall``, ``check_forcing``,
``check_model``) check a plugin against them. Code that reads an optional attribute goes through
the helpers here (:func:`forcing_traits`, :func:`closure_zero_terms`,
:func:`wall_zero_heat_flux`), never a scattered
``getattr``.

A wall plugin's ``velocity_condition`` is one of :class:`VelocityCondition`'s values; anything
else is an input error, never silently a slip wall.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from granpetsc.errors import InputError


class VelocityCondition(enum.Enum):
    """A wall's tangential velocity condition; ``reflection`` is the sign of its ghost velocity."""

    NO_SLIP = "no_slip"
    SLIP = "slip"

    @property
    def reflection(self):
        return -1.0 if self is VelocityCondition.NO_SLIP else 1.0


def velocity_condition(wall, name):
    """The validated :class:`VelocityCondition` of wall plugin ``wall`` at ``walls.<name>``."""
    value = getattr(wall, "velocity_condition", None)
    try:
        return VelocityCondition(value)
    except ValueError:
        known = ", ".join(repr(c.value) for c in VelocityCondition)
        raise InputError(
            f"the wall plugin {type(wall).__name__} gives velocity_condition = {str(value)[:200]!r}, "
            f"which is none of {known}: set the plugin's velocity_condition attribute to one of them.",
            key=f"walls.{name}") from None


# --------------------------------------------------------------------------- closures
#: Coefficient keys every closure returns (SI): p [Pa], eta, lambda_b [Pa s], kappa [kg/(m s)],
#: mu_phi [kg m/s³], zeta0 [1/s], zeta_U [-].
CLOSURE_KEYS = ("p", "eta", "lambda_b", "kappa", "mu_phi", "zeta0", "zeta_U")


@runtime_checkable
class ClosurePlugin(Protocol):
    """Group ``granpetsc.closures``: ``Closure(restitution, diameter, particle_density, g0=...)``.

    Required: ``coefficients(phi, theta) -> {key: array}`` for :data:`CLOSURE_KEYS`, numpy arrays
    of the broadcast shape of φ and θ [m²/s²].
    Optional: ``zero_terms`` (frozenset of keys that are identically 0, default empty: the core
    then computes every term); ``derivatives(phi, theta)`` with keys ``d<key>_dphi`` and
    ``d<key>_dtheta`` (default none: the core differences the coefficients pointwise);
    ``reduced(phi)`` (the θ-free reduced forms of the published tables).
    """

    def coefficients(self, phi: np.ndarray, theta: np.ndarray) -> Mapping[str, np.ndarray]: ...


def closure_zero_terms(closure) -> frozenset:
    """The closure's declared identically-zero coefficient keys (default: none)."""
    return frozenset(getattr(closure, "zero_terms", frozenset()))


# ------------------------------------------------------------------------------ walls
@runtime_checkable
class WallPlugin(Protocol):
    """Group ``granpetsc.walls``: ``Wall(grains, forcing=None, **params)``.

    Required: ``heat_flux(phi, theta, p, t)`` → energy flux into the gas [W/m²] of the wall values
    φ, θ [m²/s²], p [Pa] (numpy arrays, broadcast) at time t [s]; ``velocity_condition``, one of
    :class:`VelocityCondition`'s values (``"no_slip"`` or ``"slip"``).
    Optional constructor arguments, passed only to a constructor that names them
    (:data:`granpetsc.config.build.OPTIONAL_SUPPLIED`): ``cell`` (the scene's cell: ``radius``,
    ``height`` [m]) and ``boundary`` (``"base"``, ``"side"`` or ``"lid"``).
    Optional: ``zero_heat_flux`` (True: the flux is identically 0 and the core calls no
    ``heat_flux``; default False, :func:`wall_zero_heat_flux`).
    """

    velocity_condition: str

    def heat_flux(self, phi: np.ndarray, theta: np.ndarray, p: np.ndarray, t: float) -> np.ndarray: ...


def wall_zero_heat_flux(wall) -> bool:
    """Whether wall plugin ``wall`` declares its heat flux identically 0 (``zero_heat_flux =
    True``; anything else, a method of that name included, is no)."""
    return getattr(wall, "zero_heat_flux", False) is True


# ---------------------------------------------------------------------------- forcing
@runtime_checkable
class ForcingPlugin(Protocol):
    """Group ``granpetsc.forcing``: the base motion z_b(t) in the lab frame.

    Required: ``position(t)`` [m], ``velocity(t)`` [m/s], ``acceleration(t)`` [m/s²], exact
    derivatives of each other, vectorised over numpy ``t`` [s].
    Optional (defaults in :class:`ForcingTraits`): ``period`` [s] (the fundamental, for phase
    averages and periodic states; None: not periodic), ``periods`` (the drive's lines [s], default
    ``(period,)``), ``rms_velocity``, ``peak_velocity`` [m/s], ``peak_acceleration`` [m/s²]
    (default 0), ``name``.
    Carrier-averaged drives (optional, :func:`base_rms_velocity`): ``carrier_averaged`` (True: the
    carrier is averaged out, position/velocity/acceleration are the static frame's z_b ≡ 0 and the
    drive enters only through a vibrating base wall; ``periods`` then hold only the lines a model
    resolves, e.g. the modulation's; a model that moves the base, as the DEM, refuses it),
    ``rms_velocity_at(t)`` (that wall's rms velocity V(t) [m/s], default ``rms_velocity``) and
    ``flux_factor`` (F, the fraction of the hard-sphere base flux the drive gives, thesis §5.6;
    default 1).
    """

    def position(self, t): ...

    def velocity(self, t): ...

    def acceleration(self, t): ...


@dataclasses.dataclass(frozen=True)
class ForcingTraits:
    """A forcing's optional attributes with the core's defaults (SI)."""

    name: str
    period: float | None = None
    periods: tuple = ()
    rms_velocity: float = 0.0
    peak_velocity: float = 0.0
    peak_acceleration: float = 0.0
    carrier_averaged: bool = False
    flux_factor: float = 1.0


def forcing_traits(forcing) -> ForcingTraits:
    """The :class:`ForcingTraits` of a forcing plugin instance (its attributes or the defaults)."""
    period = getattr(forcing, "period", None)
    period = float(period) if period else None
    periods = getattr(forcing, "periods", None) or ((period,) if period else ())

    def value(key):
        return abs(float(getattr(forcing, key, 0.0) or 0.0))

    return ForcingTraits(name=str(getattr(forcing, "name", type(forcing).__name__)), period=period,
                         periods=tuple(float(p) for p in periods),
                         rms_velocity=value("rms_velocity"), peak_velocity=value("peak_velocity"),
                         peak_acceleration=value("peak_acceleration"),
                         carrier_averaged=bool(getattr(forcing, "carrier_averaged", False)),
                         flux_factor=float(getattr(forcing, "flux_factor", 1.0)))


def base_rms_velocity(forcing):
    """V(t) [m/s] of t [s] that a vibrating wall takes from ``forcing``: its ``rms_velocity_at``
    (a carrier-averaged drive), else the constant ``rms_velocity`` (0 without one)."""
    at = getattr(forcing, "rms_velocity_at", None)
    if callable(at):
        return at
    rms = forcing_traits(forcing).rms_velocity
    return lambda t: np.full(np.shape(t), rms)


# ----------------------------------------------------------------------------- models
@runtime_checkable
class ModelPlugin(Protocol):
    """Group ``granpetsc.models``: ``Model(scene, comm=None)`` then ``run(outdir) -> summary``.

    ``run`` writes OUTDIR's result files and returns the summary dict (DESIGN §11: status,
    wall_time_s, grains, ...): the built-in models fill a
    :class:`~granpetsc.simulation.record.RunRecord` and return
    :func:`~granpetsc.simulation.record.finish`'s summary, which checks the contract keys.
    Optional (defaults: absent): ``useful_ranks(scene, size)`` (static; how many of ``size``
    ranks the scene can use, default all: :mod:`granpetsc.ranks`); ``validate(scene, ranks)``
    and ``memory_estimate(scene, ranks)`` (static; :mod:`granpetsc.config.preflight`);
    ``check_resume(scene, path)`` (static; the model continues a checkpoint with ``run
    --resume``, then ``run(outdir, resume=path)``; its checkpoints are ``OUTDIR/checkpoint*.h5``,
    attribute ``exact_resume`` True on those a sweep may continue exactly);
    ``wall_time_limit`` (True: its runs honour
    ``numerics.wall_time_limit_s``, default False: the key is refused); ``checkpoint_interval``
    (likewise for ``output.checkpoint_interval_s``); ``scene_layout`` (a
    scene without a cell, :func:`granpetsc.config.validate.scene_layout`).
    """

    def run(self, outdir: str) -> dict[str, Any]: ...
