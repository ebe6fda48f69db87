"""Conformance kits for wall, forcing and model plugins (the closure kit is :mod:`.conformance`).

Each ``check_*`` builds the plugin the way the core does and checks it against its contract in
:mod:`granpetsc.contracts`; the first failure raises :class:`AssertionError` naming the plugin,
the check and what was found, otherwise the kit returns a :class:`PluginReport`. Example::

    from granpetsc.testing import check_wall
    check_wall(MyWall, restitution=0.9)
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np

from granpetsc.config.scene import Grains
from granpetsc.contracts import (ForcingPlugin, ModelPlugin, VelocityCondition, WallPlugin,
                                 base_rms_velocity, forcing_traits, wall_zero_heat_flux)

#: Grains the wall kit builds walls with (the thesis's glass beads, 5 mm).
KIT_GRAINS = Grains(count=700, diameter=5e-3, mass=2500.0 * math.pi * 5e-3 ** 3 / 6.0,
                    restitution=0.91)
#: Wall values the wall kit evaluates: θ [m²/s²], p [Pa] over a dilute-to-dense range.
KIT_THETA = np.array([1e-6, 1e-4, 1e-3, 1e-2, 0.1, 1.0])
KIT_PHI = np.array([1e-4, 0.05, 0.3, 0.55])


@dataclasses.dataclass
class PluginReport:
    """What a kit checked: ``plugin`` (class name) and the ``passed`` checks."""

    plugin: str
    passed: list

    def __str__(self):
        return f"{self.plugin}: {len(self.passed)} checks passed ({', '.join(self.passed)})"


def _fail(cls, check, detail):
    raise AssertionError(f"{cls.__name__} fails the {check!r} check: {detail}")


def _construct(cls, call, *args, **params):
    """``cls(*args, **params)``, or the ``construct`` check's failure naming ``call``."""
    try:
        return cls(*args, **params)
    except Exception as exc:  # noqa: BLE001 - reported, with the parameters that caused it
        _fail(cls, "construct", f"{cls.__name__}({call}**{params!r}) raised "
              f"{type(exc).__name__}: {exc}")


def _kit_forcing():
    from granpetsc_forcing.sine import SineForcing   # a 40 Hz, Γ = 3 drive for walls that ask
    return SineForcing(frequency=40.0, acceleration=3.0)


def check_wall(wall_cls, *, grains=None, forcing=None, **params) -> PluginReport:
    """Check wall plugin ``wall_cls`` built as ``wall_cls(grains, forcing, **params)``.

    Checks: ``construct``; ``protocol`` (:class:`~granpetsc.contracts.WallPlugin`);
    ``velocity_condition`` (a :class:`~granpetsc.contracts.VelocityCondition` value);
    ``shapes`` (the flux has the broadcast shape of φ, θ, p for 0-d to 3-d inputs, float);
    ``finite`` (finite over a φ, θ grid with the pressure of a dense gas); ``zero_heat_flux``
    (a wall that declares it gives 0 there, since the core then never calls it); ``vectorisation``
    (an array call equals elementwise calls); ``empty`` (no gas, p = 0: no flux);
    ``read_only`` (read-only inputs are accepted and left unchanged); ``nan`` (a NaN wall value
    gives NaN or a finite value, never an exception).
    """
    passed = []
    grains = KIT_GRAINS if grains is None else grains
    forcing = _kit_forcing() if forcing is None else forcing
    wall = _construct(wall_cls, "grains, forcing, ", grains, forcing, **params)
    passed.append("construct")
    if not isinstance(wall, WallPlugin):
        _fail(wall_cls, "protocol", "it needs heat_flux(phi, theta, p, t) and velocity_condition")
    passed.append("protocol")
    try:
        VelocityCondition(getattr(wall, "velocity_condition", None))
    except ValueError:
        _fail(wall_cls, "velocity_condition", f"{wall.velocity_condition!r} is none of "
              f"{[c.value for c in VelocityCondition]}")
    passed.append("velocity_condition")

    phi, theta = np.meshgrid(KIT_PHI, KIT_THETA, indexing="ij")
    p = grains.density * phi * theta * (1.0 + 4.0 * phi)   # a dense-gas pressure [Pa]
    t = 0.0123
    for shape in ((), (3,), (2, 3), (2, 1, 3)):
        args = [np.array(a.reshape(-1)[:int(np.prod(shape))].reshape(shape)) for a in (phi, theta, p)]
        flux = np.asarray(wall.heat_flux(*args, t))
        if flux.shape != shape or flux.dtype.kind != "f":
            _fail(wall_cls, "shapes", f"inputs of shape {shape} gave a flux of shape {flux.shape}, "
                  f"dtype {flux.dtype}")
    passed.append("shapes")
    flux = np.asarray(wall.heat_flux(phi, theta, p, t), dtype=float)
    if not np.all(np.isfinite(flux)):
        bad = np.argwhere(~np.isfinite(flux))[0]
        _fail(wall_cls, "finite", f"flux {flux[tuple(bad)]} at φ = {phi[tuple(bad)]}, "
              f"θ = {theta[tuple(bad)]} m²/s², p = {p[tuple(bad)]:.4g} Pa")
    passed.append("finite")
    if wall_zero_heat_flux(wall):
        if np.any(flux != 0.0):
            _fail(wall_cls, "zero_heat_flux", f"it declares zero_heat_flux but gives a flux up to "
                  f"{np.abs(flux).max():.4g} W/m²: remove the attribute or return 0")
        passed.append("zero_heat_flux")
    single = np.array([float(np.asarray(wall.heat_flux(a, b, c, t)))
                       for a, b, c in zip(phi.ravel(), theta.ravel(), p.ravel())])
    if not np.allclose(single, flux.ravel(), rtol=1e-12, atol=0.0):
        _fail(wall_cls, "vectorisation", "an array call differs from elementwise calls")
    passed.append("vectorisation")
    empty = np.asarray(wall.heat_flux(np.zeros(3), np.array([0.0, 0.1, 1.0]), np.zeros(3), t))
    if np.any(empty != 0.0):
        _fail(wall_cls, "empty", f"with no gas (φ = 0, p = 0) the flux is {empty}, not 0")
    passed.append("empty")
    frozen = [np.array(a) for a in (phi, theta, p)]
    for a in frozen:
        a.setflags(write=False)
    before = [a.copy() for a in frozen]
    try:
        wall.heat_flux(*frozen, t)
    except ValueError as exc:
        _fail(wall_cls, "read_only", f"read-only inputs raised {exc}")
    if not all(np.array_equal(a, b) for a, b in zip(frozen, before)):
        _fail(wall_cls, "read_only", "it changed its inputs")
    passed.append("read_only")
    with np.errstate(all="ignore"):
        try:
            wall.heat_flux(np.array([np.nan, 0.3]), np.array([0.1, np.nan]),
                           np.array([1.0, np.nan]), t)
        except Exception as exc:  # noqa: BLE001
            _fail(wall_cls, "nan", f"NaN wall values raised {type(exc).__name__}: {exc}")
    passed.append("nan")
    return PluginReport(wall_cls.__name__, passed)


def check_forcing(forcing_cls, *, samples=1 << 15, **params) -> PluginReport:
    """Check forcing plugin ``forcing_cls`` built as ``forcing_cls(**params)``.

    Checks: ``construct``; ``protocol`` (:class:`~granpetsc.contracts.ForcingPlugin`);
    ``shapes`` (position, velocity and acceleration keep the shape of t, 0-d to 2-d, finite);
    ``derivatives`` (the changes of position and velocity over [0, t] equal the integrals of
    velocity and acceleration, trapezoidal on ``samples`` steps of the period, to 1e-3 of peak ×
    shortest period: integrals, because a modulation envelope may switch with a jump in the
    acceleration); ``periodic`` (with a ``period``: the motion
    repeats after it and ``periods`` holds it; without: ``periods`` is empty); ``rms``
    (``rms_velocity`` within 1 % of the sampled rms over the period, the motion's peak velocity
    within ``peak_velocity`` + 2 %); ``static`` (no period: the base does not move).
    A ``carrier_averaged`` forcing instead: ``static`` (the base never moves), ``carrier`` (V(t) =
    ``rms_velocity_at(t)`` keeps the shape of t, finite, ≥ 0; ``flux_factor`` finite) and, with a
    period, ``periodic`` (V repeats after it) and ``rms`` (``rms_velocity`` within 1 % of V's rms).
    """
    passed = []
    forcing = _construct(forcing_cls, "", **params)
    passed.append("construct")
    if not isinstance(forcing, ForcingPlugin):
        _fail(forcing_cls, "protocol", "it needs position(t), velocity(t) and acceleration(t)")
    passed.append("protocol")
    traits = forcing_traits(forcing)
    span = traits.period or 1.0
    for shape in ((), (5,), (2, 3)):
        t = np.linspace(0.0, span, max(1, int(np.prod(shape)))).reshape(shape)
        for what in ("position", "velocity", "acceleration"):
            value = np.asarray(getattr(forcing, what)(t))
            if value.shape != shape or not np.all(np.isfinite(value)):
                _fail(forcing_cls, "shapes", f"{what}(t) of shape {shape} gave shape "
                      f"{value.shape} (finite: {bool(np.all(np.isfinite(value)))})")
    passed.append("shapes")
    t = np.linspace(0.0, span, samples + 1)
    z, v, a = (np.asarray(getattr(forcing, w)(t), dtype=float)
               for w in ("position", "velocity", "acceleration"))
    shortest = min(traits.periods) if traits.periods else span
    for name, f, df in (("velocity", z, v), ("acceleration", v, a)):
        integral = np.concatenate(([0.0], np.cumsum(0.5 * (df[1:] + df[:-1]) * np.diff(t))))
        error = np.abs(f - f[0] - integral)
        if np.max(error) > 1e-3 * np.max(np.abs(df)) * shortest:
            k = int(np.argmax(error))
            what = "position" if name == "velocity" else "velocity"
            _fail(forcing_cls, "derivatives", f"the integral of {name} from 0 to {t[k]:.6g} s is "
                  f"{integral[k]:.6g}, the change of {what} is {f[k] - f[0]:.6g}")
    passed.append("derivatives")
    if traits.carrier_averaged:
        return _check_carrier_averaged(forcing_cls, forcing, traits, t, z, v, a, passed)
    if traits.period:
        if traits.period not in traits.periods:
            _fail(forcing_cls, "periodic", f"periods {traits.periods} do not hold the period "
                  f"{traits.period}")
        later = np.asarray(forcing.position(t + traits.period), dtype=float)
        amplitude = max(np.max(np.abs(z)), 1e-300)
        if np.max(np.abs(later - z)) > 1e-9 * amplitude:
            _fail(forcing_cls, "periodic", f"position(t + period) differs from position(t) by "
                  f"{np.max(np.abs(later - z)):.3g} m")
        rms = math.sqrt(float(np.mean(v ** 2)))
        if abs(traits.rms_velocity - rms) > 1e-2 * rms:
            _fail(forcing_cls, "rms", f"rms_velocity = {traits.rms_velocity:.6g} m/s, the "
                  f"motion's rms over a period is {rms:.6g} m/s")
        if np.max(np.abs(v)) > 1.02 * traits.peak_velocity:
            _fail(forcing_cls, "rms", f"peak_velocity = {traits.peak_velocity:.6g} m/s, the "
                  f"motion reaches {np.max(np.abs(v)):.6g} m/s")
        passed += ["periodic", "rms"]
    else:
        if traits.periods:
            _fail(forcing_cls, "periodic", f"no period but periods = {traits.periods}")
        if np.any(z != 0.0) or np.any(v != 0.0) or np.any(a != 0.0):
            _fail(forcing_cls, "static", "without a period the base moves")
        passed += ["periodic", "static"]
    return PluginReport(forcing_cls.__name__, passed)


def _check_carrier_averaged(cls, forcing, traits, t, z, v, a, passed):
    """The ``static``, ``carrier``, ``periodic`` and ``rms`` checks of a carrier-averaged forcing."""
    if np.any(z != 0.0) or np.any(v != 0.0) or np.any(a != 0.0):
        _fail(cls, "static", "a carrier-averaged forcing moves the base (z_b must be 0)")
    velocity_at = base_rms_velocity(forcing)
    for shape in ((), (5,), (2, 3)):
        value = np.asarray(velocity_at(np.zeros(shape)))
        if value.shape != shape:
            _fail(cls, "carrier", f"rms_velocity_at(t) of shape {shape} gave shape {value.shape}")
    rms_t = np.asarray(velocity_at(t), dtype=float)
    if not (np.all(np.isfinite(rms_t)) and np.all(rms_t >= 0.0)):
        _fail(cls, "carrier", "rms_velocity_at(t) is negative or not finite")
    if not math.isfinite(traits.flux_factor):
        _fail(cls, "carrier", f"flux_factor = {traits.flux_factor!r} is not finite")
    passed += ["static", "carrier"]
    if traits.period:
        if traits.period not in traits.periods:
            _fail(cls, "periodic", f"periods {traits.periods} do not hold the period {traits.period}")
        later = np.asarray(velocity_at(t + traits.period), dtype=float)
        if np.max(np.abs(later - rms_t)) > 1e-9 * max(np.max(rms_t), 1e-300):
            _fail(cls, "periodic", "rms_velocity_at(t + period) differs from rms_velocity_at(t)")
        rms = math.sqrt(float(np.mean(rms_t[:-1] ** 2)))
        if abs(traits.rms_velocity - rms) > 1e-2 * rms:
            _fail(cls, "rms", f"rms_velocity = {traits.rms_velocity:.6g} m/s, the rms of "
                  f"rms_velocity_at over a period is {rms:.6g} m/s")
        passed += ["periodic", "rms"]
    elif traits.periods:
        _fail(cls, "periodic", f"no period but periods = {traits.periods}")
    return PluginReport(cls.__name__, passed)


def check_model(model_cls) -> PluginReport:
    """Check model plugin class ``model_cls`` structurally: ``protocol`` (a ``run(outdir)``
    method, :class:`~granpetsc.contracts.ModelPlugin`), ``constructor`` (``Model(scene,
    comm=None)``) and ``useful_ranks`` (if present, a static ``(scene, size)`` function)."""
    if not (inspect.isclass(model_cls) and callable(getattr(model_cls, "run", None))):
        _fail(model_cls, "protocol", "a model class needs a run(outdir) method")
    if not issubclass(model_cls, ModelPlugin):
        _fail(model_cls, "protocol", "it does not match granpetsc.contracts.ModelPlugin")
    params = list(inspect.signature(model_cls).parameters.values())
    if (len(params) < 2 or params[0].name != "scene" or params[1].name != "comm"
            or params[1].default is not None):
        _fail(model_cls, "constructor", f"the constructor is {model_cls.__name__}"
              f"{inspect.signature(model_cls)}, not (scene, comm=None)")
    passed = ["protocol", "constructor"]
    useful = inspect.getattr_static(model_cls, "useful_ranks", None)
    if useful is not None:
        if not isinstance(useful, staticmethod):
            _fail(model_cls, "useful_ranks", "useful_ranks must be a staticmethod (scene, size)")
        names = list(inspect.signature(useful.__func__).parameters)
        if names[:2] != ["scene", "size"]:
            _fail(model_cls, "useful_ranks", f"useful_ranks takes {names}, not (scene, size)")
        passed.append("useful_ranks")
    return PluginReport(model_cls.__name__, passed)
