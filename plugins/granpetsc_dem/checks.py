"""What the DEM checks before its first step and while it runs (issue 9).

Before the run (``DEMModel.validate``, called by ``granpetsc check`` and ``run`` before anything is
written; every problem is an InputError naming the key):

- the time step against the Hertz contact time of every contact type at the fastest expected
  impact speed: ``dem.dt <= DT_FRACTION * t_c`` (:func:`time_step_limit`);
- the initial lattice fits below the lid (:func:`lattice`), or the restart file is a state of this
  scene (:func:`validate_restart`: grain count and ids, finite values, grains inside the cell, no
  grain pair overlapping more than twice the Hertz overlap at that speed, matching dt and bins).

While it runs (:func:`state_problem`, between chunks of steps): non-finite values, grains faster
than ``SPEED_FACTOR`` × the expected impact speed, or grains whose centre has left the cell.

The fastest expected impact speed is ``V = 2 v_b + sqrt(2 g H) + 4 σ``: twice the base's peak
velocity, a fall through the cell height H and four times the initial velocity spread σ
(``dem.initial_speed``); grain pairs approach at up to 2V.  For F = k δ^{3/2} between masses with
reduced mass m (m/2 for a pair, m against a wall) the elastic Hertz contact lasts
t_c = 3.2181 (m/k)^{2/5} V^{-1/5} with the largest overlap δ = (5 m V² / (4 k))^{2/5}; the damping
term of Eq. 5.1 only lengthens a contact, so t_c is the shortest contact the run can meet.
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc.constants import GRAVITY
from granpetsc.contracts import forcing_traits
from granpetsc.errors import InputError

#: dt may be at most this fraction of the shortest Hertz contact time (20 steps per contact: the
#: restitution then errs by < 1 % for the Table 5-2 contacts, see tests/test_reliability_dem.py).
DT_FRACTION = 0.05
#: A running grain faster than this many times the expected impact speed means a blow-up.
SPEED_FACTOR = 10.0
#: Restart overlaps may be up to this many times the Hertz overlap at the expected impact speed.
OVERLAP_FACTOR = 2.0
HERTZ_TIME = 3.2181  # t_c = HERTZ_TIME (m/k)^{2/5} v^{-1/5}

CONTACTS = {  # scene name -> (label, reduced mass in grain masses, speed in units of V)
    "grain_grain": ("grain-grain", 0.5, 2.0),
    "grain_wall": ("grain-wall", 1.0, 1.0),
    "grain_base": ("grain-base", 1.0, 1.0),
    "grain_lid": ("grain-lid", 1.0, 1.0),
}
#: Lattice spacing of the initial state in grain diameters (see :func:`lattice`).
SPACING = 1.25


def hertz_time(k, m_eff, speed):
    """Elastic contact duration [s] of F = k δ^{3/2} at approach ``speed`` [m/s]."""
    return HERTZ_TIME * (m_eff / k) ** 0.4 * speed ** -0.2


def hertz_overlap(k, m_eff, speed):
    """Largest overlap [m] of an elastic contact F = k δ^{3/2} at approach ``speed``."""
    return (5.0 * m_eff * speed**2 / (4.0 * k)) ** 0.4


def impact_speed(scene, forcing):
    """Fastest expected grain–wall impact speed V [m/s] (module docstring)."""
    dem = scene.section("dem")
    peak = forcing_traits(forcing).peak_velocity
    return 2.0 * peak + math.sqrt(2.0 * GRAVITY * scene.cell.height) + 4.0 * dem.initial_speed


def contact_limits(scene, forcing, speed=None):
    """{scene contact name: (label, approach speed, t_c, δ_max)} at V (or ``speed``)."""
    V = impact_speed(scene, forcing) if speed is None else speed
    m = scene.grains.mass
    out = {}
    for name, (label, mass_factor, speed_factor) in CONTACTS.items():
        if name == "grain_lid" and not scene.section("dem").lid:
            continue
        k = scene.section("dem").contact(name).k
        v = speed_factor * V
        out[name] = (label, v, hertz_time(k, mass_factor * m, v), hertz_overlap(k, mass_factor * m, v))
    return out


def time_step_limit(contact_times):
    """Largest safe dt for the contact times {name: t_c}: DT_FRACTION × the shortest one."""
    name = min(contact_times, key=contact_times.get)
    return name, DT_FRACTION * contact_times[name]


def check_drive(scene, forcing):
    """InputError at forcing.model for a carrier-averaged forcing: the DEM moves the base with
    z_b(t), which such a forcing holds at 0 (its drive is a continuum wall's flux)."""
    traits = forcing_traits(forcing)
    if traits.carrier_averaged:
        raise InputError(
            f"the forcing {traits.name} averages the carrier out (a static base whose drive is a "
            "vibrating wall's heat flux), which the DEM cannot use: it moves the base with z_b(t). "
            "Use the resolved drive (sine, square_am or sine_am with the same parameters).",
            key="forcing.model")


def check_time_step(scene, forcing):
    """InputError at dem.dt if dt exceeds DT_FRACTION × the shortest Hertz contact time, or at
    dem.<contact>.k if a contact is so soft that it would overlap by more than 10 % of d."""
    dem, d = scene.section("dem"), scene.grains.diameter
    V = impact_speed(scene, forcing)
    limits = contact_limits(scene, forcing)
    name, dt_max = time_step_limit({n: lim[2] for n, lim in limits.items()})
    label, v, t_c, _ = limits[name]
    if dem.dt > dt_max:
        raise InputError(
            f"the time step {dem.dt:g} s is too large for the {label} contact: at the fastest "
            f"expected approach speed {v:.3g} m/s (V = 2 v_base + sqrt(2 g H) + 4 initial_speed = "
            f"{V:.3g} m/s) its Hertz contact lasts {t_c:.3g} s, and dt may be at most "
            f"{DT_FRACTION:g} of that. Set dem.dt <= {_floor2(dt_max):.2g} s (the thesis uses 1e-7 s).",
            key="dem.dt")
    for name, (label, v, _, overlap) in limits.items():
        if overlap > 0.1 * d:
            raise InputError(
                f"the {label} contact is too soft: at {v:.3g} m/s it would overlap by {overlap:.3g} m, "
                f"more than 10 % of the grain diameter ({d:.3g} m), where Eq. 5.1 no longer holds. "
                "Increase k.", key=f"dem.{name}.k")


def check_collision_step(contact, speed, *, mass, k, dt):
    """InputError at dem.dt if one ``contact`` at ``speed`` would take fewer than 1/DT_FRACTION
    steps (``dem-restitution``)."""
    m_eff = 0.5 * mass if contact == "grain-grain" else mass
    t_c = hertz_time(k, m_eff, speed)
    dt_max = DT_FRACTION * t_c
    if dt > dt_max:
        raise InputError(
            f"the time step {dt:g} s is too large for a {contact} contact at {speed:g} m/s: its "
            f"Hertz contact lasts {t_c:.3g} s and dt may be at most {DT_FRACTION:g} of that. Set "
            f"dem.dt <= {_floor2(dt_max):.2g} s.", key="dem.dt")


def _floor2(x):
    """``x`` rounded down to two significant digits (a dt that passes the check as printed)."""
    if x <= 0:
        return x
    scale = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.floor(x / scale) * scale


def lattice(n, diameter, cell_radius, lid_height, lid=True):
    """(xy sites per layer, layers) of the initial lattice; InputError if it does not fit."""
    sp = SPACING * diameter
    g = np.arange(-cell_radius, cell_radius + 1e-12, sp)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    xy = np.column_stack([gx, gy])[np.hypot(gx, gy) < cell_radius - 0.65 * diameter]
    if xy.size == 0:
        raise InputError(
            f"the cell radius {cell_radius:.4g} m leaves no room for one grain per layer of the "
            f"initial lattice (spacing {SPACING}d, 0.65d from the wall): increase cell.radius.",
            key="cell.radius")
    layers = -(-n // len(xy))
    top = diameter + (layers - 1) * sp + 0.5 * diameter
    if lid and top >= lid_height:
        raise InputError(
            f"the initial lattice of {n} grains ({len(xy)} per layer, {layers} layers of spacing "
            f"{SPACING}d) reaches z = {top:.4g} m, above the lid at {lid_height:.4g} m: raise "
            "cell.height, reduce grains.count, or set dem.lid: false.", key="cell.height")
    return xy, layers


# ----------------------------------------------------------------------------- restart files

RESTART_DATASETS = ("gid", "pos", "vel", "acc", "bins", "ke", "work")
#: Written by runs with dem.velocity_distributions (read when present).
HISTOGRAM_DATASETS = ("vd_hist", "vd_mom")


def read_restart(path):
    """(datasets, attrs) of a checkpoint; InputError at dem.restart if it cannot be read."""
    import h5py

    key = "dem.restart"
    try:
        with h5py.File(path, "r") as f:
            missing = [k for k in RESTART_DATASETS if k not in f]
            if missing:
                raise InputError(
                    f"{path!r} is not a DEM checkpoint: it has no {', '.join(missing)} dataset(s). "
                    "Give the checkpoint.h5 a DEM run wrote.", key=key)
            data = {k: f[k][()] for k in RESTART_DATASETS + HISTOGRAM_DATASETS if k in f}
            attrs = dict(f.attrs)
    except FileNotFoundError:
        raise InputError(f"the checkpoint {path!r} does not exist.", key=key) from None
    except OSError as exc:
        raise InputError(f"cannot read the checkpoint {path!r}: {exc}", key=key) from None
    if attrs.get("status") == "failed":
        raise InputError(
            f"{path!r} holds the state of a run that failed (blown up); restart from that run's "
            "checkpoint.h5 (its last good state) instead.", key=key)
    for name in ("step", "dt", "ke_k0", "sample_every"):
        if name not in attrs:
            raise InputError(f"the checkpoint {path!r} lacks its {name!r} attribute.", key=key)
    return data, attrs


def validate_histograms(data, attrs, shape, sampling, path="the checkpoint"):
    """InputError at dem.restart unless a checkpoint taken while ``sampling`` holds velocity
    histograms of ``shape`` (the scene's regions, bins and phases) and their range."""
    if not sampling:
        return
    have = tuple(np.shape(data.get("vd_hist", ())))
    if have != tuple(shape) or not np.isfinite(attrs.get("vd_half_range", np.nan)):
        raise InputError(
            f"{path} was taken while sampling, with velocity histograms of shape {have} "
            f"(regions, slots, components, bins + 2); dem.velocity_distributions asks for "
            f"{tuple(shape)}. Restart with the velocity_distributions the checkpoint was made "
            "with, or start a new run.", key="dem.restart")


def validate_restart(scene, forcing, data, attrs, bins_shape, path="the checkpoint"):
    """InputError at dem.restart unless ``data`` is a state this scene can continue from."""
    key = "dem.restart"
    g, c, dem = scene.grains, scene.cell, scene.section("dem")
    n = g.count
    gid, pos, vel, acc = (np.asarray(data[k]) for k in ("gid", "pos", "vel", "acc"))
    if gid.shape != (gid.size,) or pos.shape != (gid.size, 3) or vel.shape != pos.shape \
            or acc.shape != pos.shape:
        raise InputError(f"{path} has inconsistent array shapes (gid {gid.shape}, pos {pos.shape}, "
                         f"vel {vel.shape}, acc {acc.shape}).", key=key)
    if gid.size != n:
        raise InputError(f"{path} holds {gid.size} grains, the scene has grains.count = {n}: "
                         "restart with the scene the checkpoint was made with.", key=key)
    if not np.array_equal(np.sort(gid), np.arange(n)):
        raise InputError(f"{path}'s grain ids are not 0 ... {n - 1} each once.", key=key)
    for name in ("diameter_m", "mass_kg", "cell_radius_m", "lid_height_m"):
        want = {"diameter_m": g.diameter, "mass_kg": g.mass, "cell_radius_m": c.radius,
                "lid_height_m": c.height}[name]
        if name in attrs and not math.isclose(float(attrs[name]), want, rel_tol=1e-12):
            raise InputError(f"{path} was made with {name[:-2].rstrip('_')} = {float(attrs[name]):g}, "
                             f"the scene has {want:g}.", key=key)
    if float(attrs["dt"]) != dem.dt:
        raise InputError(f"{path} was made with dt = {attrs['dt']} s, the scene has dem.dt = "
                         f"{dem.dt} s.", key=key)
    if tuple(np.shape(data["bins"])) != tuple(bins_shape):
        raise InputError(f"{path}'s bins do not match numerics.grid / output_phases.", key=key)
    step = int(attrs["step"])
    if step < 0 or int(attrs["sample_every"]) < 1:
        raise InputError(f"{path} has step {step} and sample_every {attrs['sample_every']}.",
                         key=key)
    for name, a in (("positions", pos), ("velocities", vel), ("accelerations", acc)):
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            raise InputError(f"{path} has non-finite {name} (NaN or inf) for {int(bad.sum())} "
                             f"grain(s), e.g. grain {int(gid[bad][0])}.", key=key)
    V = impact_speed(scene, forcing)
    speed = np.sqrt((vel**2).sum(axis=1))
    if speed.max() > SPEED_FACTOR * V:
        i = int(np.argmax(speed))
        raise InputError(f"{path} has grain {int(gid[i])} moving at {speed[i]:.3g} m/s, more than "
                         f"{SPEED_FACTOR:g} × the fastest expected impact speed {V:.3g} m/s.", key=key)
    problem = _outside(pos, gid, scene, forcing, step * dem.dt, OVERLAP_FACTOR)
    if problem:
        raise InputError(f"{path} is not a state of this cell: {problem}.", key=key)
    problem = _pair_overlap(pos, gid, scene, forcing)
    if problem:
        raise InputError(f"{path} is not a valid state: {problem}; the overlapping grains would "
                         "fly apart with energy they never had.", key=key)


def _outside(pos, gid, scene, forcing, t, factor):
    """Why some grain overlaps a wall by more than ``factor`` × its Hertz overlap (None if none)."""
    rad = 0.5 * scene.grains.diameter
    limits = contact_limits(scene, forcing)
    zb = float(forcing.position(np.array([t]))[0])
    r = np.hypot(pos[:, 0], pos[:, 1])
    checks = [("the side wall", r + rad - scene.cell.radius, "grain_wall"),
              ("the base", zb + rad - pos[:, 2], "grain_base")]
    if scene.section("dem").lid:
        checks.append(("the lid", pos[:, 2] + rad - zb - scene.cell.height, "grain_lid"))
    for wall, overlap, name in checks:
        allowed = factor * limits[name][3]
        i = int(np.argmax(overlap))
        if overlap[i] > allowed:
            return (f"grain {int(gid[i])} at (x, y, z) = ({pos[i, 0]:.4g}, {pos[i, 1]:.4g}, "
                    f"{pos[i, 2]:.4g}) m overlaps {wall} by {overlap[i]:.3g} m (allowed "
                    f"{allowed:.3g} m)")
    return None


def _pair_overlap(pos, gid, scene, forcing):
    from . import kernels as K

    d = scene.grains.diameter
    n = pos.shape[0]
    pos = np.ascontiguousarray(pos, dtype=float)
    start, idx = K.build_neighbours(pos, np.asarray(gid, dtype=np.int64), n, n, d)
    i = np.repeat(np.arange(n), np.diff(start))
    if idx.size == 0:
        return None
    overlap = d - np.sqrt(((pos[i] - pos[idx]) ** 2).sum(axis=1))
    allowed = OVERLAP_FACTOR * contact_limits(scene, forcing)["grain_grain"][3]
    q = int(np.argmax(overlap))
    if overlap[q] > allowed:
        return (f"grains {int(gid[i[q]])} and {int(gid[idx[q]])} overlap by {overlap[q]:.3g} m "
                f"(allowed {allowed:.3g} m, twice the Hertz overlap at the expected impact speed)")
    return None


# ----------------------------------------------------------------------------- while running


def state_problem(pos, vel, gid, scene, forcing, t):
    """Why the owned grains' state is broken (None if it is not): non-finite, too fast, or a
    centre beyond a wall (an overlap of more than half a diameter)."""
    if pos.shape[0] == 0:
        return None
    finite = np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
    if not finite.all():
        return f"grain {int(gid[~finite][0])} has a non-finite position or velocity"
    V = impact_speed(scene, forcing)
    speed = np.sqrt((vel**2).sum(axis=1))
    i = int(np.argmax(speed))
    if speed[i] > SPEED_FACTOR * V:
        return (f"grain {int(gid[i])} moves at {speed[i]:.3g} m/s, more than {SPEED_FACTOR:g} × the "
                f"fastest expected impact speed {V:.3g} m/s (the energy blew up)")
    zb = float(forcing.position(np.array([t]))[0])
    r = np.hypot(pos[:, 0], pos[:, 1])
    beyond = (r > scene.cell.radius) | (pos[:, 2] < zb)
    if scene.section("dem").lid:
        beyond |= pos[:, 2] > zb + scene.cell.height
    if beyond.any():
        i = int(np.nonzero(beyond)[0][0])
        return (f"grain {int(gid[i])} left the cell: its centre is at r = {r[i]:.4g} m, "
                f"z = {pos[i, 2]:.4g} m (base at {zb:.4g} m)")
    return None


def memory_estimate(scene):
    """(bytes, what, key, fix) of what the DEM needs on one rank (key and fix for its largest
    part), roughly: ~500 B a grain (state, neighbour list,
    gathered copies), three copies of the r–z bins of every phase, and the kinetic-energy series
    with its spectrum (~40 B a sample)."""
    nr, nz = scene.numerics.grid
    nphase = scene.numerics.output_phases + 1
    dem = scene.section("dem")
    samples = dem.duration / dem.sample_interval + 1
    grains = 500.0 * scene.grains.count
    bins = 3.0 * nphase * nr * nz * 6 * 8
    series = 40.0 * samples
    _, key, fix = max((grains, "grains.count", "Use fewer grains"),
                      (bins, "numerics.grid", "Use a coarser numerics.grid or fewer output_phases"),
                      (series, "dem.sample_interval",
                       "Use a longer dem.sample_interval or a shorter dem.duration"))
    return grains + bins + series, (
        f"{scene.grains.count} grains (~500 B each), {nphase} × {nr} × {nz} bins of 6 sums (three "
        f"copies) and {samples:.3g} kinetic-energy samples (dem.duration / dem.sample_interval)"), \
        key, fix + " or a machine with more memory."
