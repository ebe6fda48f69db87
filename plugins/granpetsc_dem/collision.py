"""One head-on collision with the production kernel: restitution e and contact duration.

``collide("grain-base", 0.74, ...)`` puts one grain (or two for grain–grain) just outside contact,
moving at the normal approach speed V (for grain–grain, the pair's relative speed, ±V/2), without
gravity, against a static wall, and steps the same kernel as the runs until the contact ends.
The contact starts exactly at t0 = dt/2 (free flight is exact); its end is where the overlap
crosses zero, interpolated linearly within the step.  e = outgoing / incoming normal speed.
"""

from __future__ import annotations

import math

import numpy as np

from granpetsc_forcing.sine import NoForcing

from .system import DEMSystem, make_params

CONTACT_TYPES = ("grain-grain", "grain-wall", "grain-base", "grain-lid")


def collide(contact, speed, *, diameter, mass, contacts, dt=1.0e-7, tension=True, max_time=1e-2):
    """Simulate one collision; returns {"e", "contact_time_s", "steps", "max_overlap_m", ...}.

    ``contacts`` maps grain_grain/grain_wall/grain_base/grain_lid to (k, γ) as in
    :func:`~granpetsc_dem.system.make_params`.
    """
    if contact not in CONTACT_TYPES:
        raise ValueError(f"contact must be one of {', '.join(CONTACT_TYPES)}, got {contact!r}")
    V = float(speed)
    if not (V > 0.0 and math.isfinite(V)):
        raise ValueError(f"the approach speed must be a positive number of m/s, got {speed!r}")
    rad = 0.5 * diameter
    t0 = 0.5 * dt
    gap = V * t0
    big = 1.0  # a cell far larger than the grains: walls not involved stay out of reach
    kw = dict(diameter=diameter, mass=mass, contacts=contacts, dt=dt, gravity=0.0,
              cell_radius=big, lid_height=big, tension=tension, side=False, base=False, lid=False)
    if contact == "grain-grain":
        pos = np.array([[-(rad + 0.5 * gap), 0.0, 0.5], [rad + 0.5 * gap, 0.0, 0.5]])
        vel = np.array([[0.5 * V, 0.0, 0.0], [-0.5 * V, 0.0, 0.0]])

        def overlap(p):
            return diameter - abs(p[1, 0] - p[0, 0])

        def normal_speed(v):
            return v[1, 0] - v[0, 0]  # positive when separating
    elif contact == "grain-wall":
        kw["side"] = True
        pos = np.array([[big - rad - gap, 0.0, 0.5]])
        vel = np.array([[V, 0.0, 0.0]])

        def overlap(p):
            return math.hypot(p[0, 0], p[0, 1]) + rad - big

        def normal_speed(v):
            return -v[0, 0]
    elif contact == "grain-base":
        kw["base"] = True
        pos = np.array([[0.0, 0.0, rad + gap]])
        vel = np.array([[0.0, 0.0, -V]])

        def overlap(p):
            return rad - p[0, 2]

        def normal_speed(v):
            return v[0, 2]
    else:
        kw["lid"] = True
        pos = np.array([[0.0, 0.0, big - rad - gap]])
        vel = np.array([[0.0, 0.0, V]])

        def overlap(p):
            return p[0, 2] + rad - big

        def normal_speed(v):
            return -v[0, 2]
    system = DEMSystem(make_params(**kw), NoForcing())
    system.set_state(np.arange(pos.shape[0]), pos, vel)
    prev = overlap(system.pos)
    max_overlap = 0.0
    steps = 0
    nmax = int(max_time / dt)
    while steps < nmax:
        system.advance(1)
        steps += 1
        now = overlap(system.pos)
        max_overlap = max(max_overlap, now)
        if prev > 0.0 and now <= 0.0:
            t_end = (steps - 1) * dt + dt * prev / (prev - now)
            e = normal_speed(system.vel) / V
            return {"contact": contact, "speed_m_s": V, "e": float(e),
                    "contact_time_s": float(t_end - t0), "steps": steps,
                    "max_overlap_m": float(max_overlap), "dt_s": dt, "tension": bool(tension)}
        prev = now
    raise RuntimeError(f"the {contact} contact at {V:g} m/s did not end within {max_time:g} s "
                       "(the grains stuck together)")


def contacts_from_dem(dem):
    """{name: (k, γ)} from a :class:`granpetsc_dem.scene.Dem`."""
    return {name: (dem.contact(name).k, dem.contact(name).gamma) for name in dem.CONTACTS}


def collide_scene(scene, contact, speed):
    """:func:`collide` with the grains and the ``dem`` settings of a scene."""
    from .scene import Dem

    from .checks import check_collision_step

    dem = scene.section("dem") or Dem()
    key = contact.replace("-", "_")
    check_collision_step(contact, speed, mass=scene.grains.mass, k=dem.contact(key).k, dt=dem.dt)
    return collide(contact, speed, diameter=scene.grains.diameter, mass=scene.grains.mass,
                   contacts=contacts_from_dem(dem), dt=dem.dt, tension=dem.tension)
