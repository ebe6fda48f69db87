"""DEM two-body collisions (issue 4 acceptance): the production kernel against an independent
high-accuracy integration of the same force law (thesis Eq. 5.1, Table 5-2), the Hertz contact time
and energy conservation in the elastic limit."""

import math

import pytest
from scipy.integrate import solve_ivp

from granpetsc_dem.collision import collide
from granpetsc_dem.model import initial_state
from granpetsc_dem.system import DEMSystem, make_params
from granpetsc_forcing.sine import NoForcing

D, M = 2.3e-3, 6.47e-6
TABLE_5_2 = {"grain_grain": (5.60e6, 25.0), "grain_wall": (1.45e7, 48.0),
             "grain_base": (1.47e7, 58.0), "grain_lid": (1.45e7, 48.0)}
KEY = {"grain-grain": "grain_grain", "grain-wall": "grain_wall", "grain-base": "grain_base"}
SPEEDS = (0.01, 0.1, 0.74, 2.0)


def reference(k, gamma, m_eff, v, tension=True):
    """e and contact time from solve_ivp (DOP853, rtol 1e-12) of m_eff δ'' = −F(δ, δ')."""
    def rhs(t, y):
        d = max(y[0], 0.0)
        f = k * d**1.5 + gamma * math.sqrt(d) * y[1]
        if not tension:
            f = max(f, 0.0)
        return [y[1], -f / m_eff]

    def end(t, y):
        return y[0]

    end.terminal, end.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1e-2), [0.0, v], method="DOP853", rtol=1e-12, atol=1e-20,
                    events=end, first_step=1e-10, max_step=1e-7)
    t_end, y_end = sol.t_events[0][-1], sol.y_events[0][-1]
    return -y_end[1] / v, t_end


@pytest.mark.parametrize("contact", sorted(KEY))
@pytest.mark.parametrize("speed", SPEEDS)
def test_restitution_and_contact_time_match_ode(contact, speed):
    k, gamma = TABLE_5_2[KEY[contact]]
    m_eff = M / 2 if contact == "grain-grain" else M
    e_ref, t_ref = reference(k, gamma, m_eff, speed)
    got = collide(contact, speed, diameter=D, mass=M, contacts=TABLE_5_2, dt=1e-7)
    assert got["e"] == pytest.approx(e_ref, rel=1e-4)
    assert got["contact_time_s"] == pytest.approx(t_ref, rel=1e-4)


@pytest.mark.parametrize("contact", ["grain-grain", "grain-base"])
def test_clipped_variant_matches_ode(contact):
    k, gamma = TABLE_5_2[KEY[contact]]
    m_eff = M / 2 if contact == "grain-grain" else M
    e_ref, t_ref = reference(k, gamma, m_eff, 0.74, tension=False)
    got = collide(contact, 0.74, diameter=D, mass=M, contacts=TABLE_5_2, tension=False)
    assert got["e"] == pytest.approx(e_ref, rel=1e-4)
    assert got["contact_time_s"] == pytest.approx(t_ref, rel=1e-4)
    e_tension = collide(contact, 0.74, diameter=D, mass=M, contacts=TABLE_5_2)["e"]
    assert got["e"] > e_tension  # no attractive tail: less is lost


def test_grain_base_restitution_reproduces_thesis_fig_5_7():
    """Thesis §9 / Fig. 5.7: grain–base e ≈ 0.78, 0.69, 0.68 at 0.1, 0.74, 1.0 m/s; ~40 µs at 0.74."""
    got = {v: collide("grain-base", v, diameter=D, mass=M, contacts=TABLE_5_2) for v in (0.1, 0.74, 1.0)}
    assert [round(got[v]["e"], 2) for v in (0.1, 0.74, 1.0)] == [0.78, 0.69, 0.68]
    assert got[0.74]["contact_time_s"] == pytest.approx(40e-6, rel=0.05)


@pytest.mark.parametrize("contact", sorted(KEY))
@pytest.mark.parametrize("speed", (0.01, 0.74, 2.0))
def test_hertz_contact_time_elastic_limit(contact, speed):
    elastic = {name: (k, 0.0) for name, (k, _) in TABLE_5_2.items()}
    k = elastic[KEY[contact]][0]
    m_eff = M / 2 if contact == "grain-grain" else M
    got = collide(contact, speed, diameter=D, mass=M, contacts=elastic)
    assert got["contact_time_s"] == pytest.approx(3.2181 * (m_eff / k) ** 0.4 * speed**-0.2, rel=1e-4)
    assert got["e"] == pytest.approx(1.0, abs=1e-6)


def test_energy_conserved_elastic_1e6_steps():
    """γ = 0 everywhere: eight grains under gravity in a small closed cell, 10^6 steps of 1e-7 s."""
    elastic = {name: (k, 0.0) for name, (k, _) in TABLE_5_2.items()}
    P = make_params(diameter=D, mass=M, contacts=elastic, cell_radius=4e-3, lid_height=12e-3)
    system = DEMSystem(P, NoForcing())
    gid, pos, vel = initial_state(8, D, 4e-3, 12e-3, seed=3, sigma=0.5)
    system.set_state(gid, pos, vel)
    e0 = system.energy()
    worst = 0.0
    for _ in range(10):
        system.advance(100_000)
        worst = max(worst, abs(system.energy() - e0) / e0)
    assert system.k == 1_000_000
    assert system.rebuilds > 100  # the grains did move and collide
    assert worst < 1e-6


@pytest.mark.parametrize("frequency", (300.0, 20_000.0))
def test_heat_flux_is_the_energy_the_base_gives_the_grain(frequency):
    """One grain bouncing on a vibrating base (no side wall, no lid): the accumulated Σ F_b v_z dt
    (the DEM heat flux) equals the grain's change of kinetic + potential energy between two
    instants out of contact; the base work Σ F_b v_b dt exceeds it by what the contact dissipated."""
    from granpetsc_forcing.sine import SineForcing

    P = make_params(diameter=D, mass=M, contacts=TABLE_5_2, side=False, lid=False)
    system = DEMSystem(P, SineForcing(frequency, velocity=0.37))
    system.set_state([0], [[0.0, 0.0, 1.5 * D]], [[0.0, 0.0, -0.2]])
    system.start_sampling(200_000, 1000)

    def grain_energy():
        _, pos, vel, _ = system.gather()
        return 0.5 * M * float(vel[0] @ vel[0]) + M * 9.81 * float(pos[0, 2])

    e0 = grain_energy()
    system.advance(200_000, sampling=True)
    _, pos, _, _ = system.gather()
    zb, _ = system._base(system.k)
    assert pos[0, 2] - zb > 0.55 * D  # out of contact at the end, too
    contacts = system.work
    gained = grain_energy() - e0
    assert abs(gained) > 1e-8  # the base did change the grain's energy
    assert contacts[2] == pytest.approx(gained, rel=1e-5)
    assert contacts[0] > contacts[2]
