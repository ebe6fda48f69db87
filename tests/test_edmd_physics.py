"""EDMD acceptance (issue 13): energy conservation, no overlap, restitution per collision, the
Carnahan–Starling equation of state from the collisional virial, Haff's law.

All through :class:`granpetsc_edmd.system.EDMDSystem` (the compiled event loop), serially.
"""

import math

import numpy as np
import pytest

from granpetsc_edmd import kernels as K
from granpetsc_edmd.system import EDMDSystem
from granpetsc_forcing.sine import SineForcing

D, M = 1.0e-3, 1.0e-6


def closed_cylinder(n=100, **kw):
    """Static closed cylinder (R = 8d, lid at 30d) with gravity."""
    s = EDMDSystem(n=n, diameter=D, mass=M, cell_radius=8 * D, lid_height=30 * D, **kw)
    s.place_random(11, 0.3)
    return s


def vibrated(n=150, log_capacity=0, debug=False, tc=2e-5):
    """Inelastic grains on a 50 Hz base (Γ = 4), side wall and lid: every event kind."""
    s = EDMDSystem(n=n, diameter=D, mass=M, e=0.8, e_base=0.7, e_side=0.75, e_lid=0.9, tc=tc,
                   forcing=SineForcing(frequency=50.0, acceleration=4.0), cell_radius=8 * D,
                   lid_height=25 * D, debug=debug, log_capacity=log_capacity)
    s.place_random(5, 0.3)
    return s


def test_elastic_energy_conserved_over_a_million_collisions():
    s = closed_cylinder()
    e0 = s.energy()
    s.run(1_000_000)
    c = s.counts()
    assert c["collisions"] == 1_000_000
    assert min(c["pair"], c["base"], c["side"], c["lid"]) > 1000  # every kind of wall is hit
    assert abs(s.energy() - e0) / e0 < 1e-10


@pytest.mark.parametrize("make", [closed_cylinder, vibrated], ids=["elastic_static", "vibrated"])
def test_no_overlap_at_any_event(make):
    s = make(debug=True)
    s.run(100_000)
    c = s.counts()
    assert c["events"] > 100_000
    assert c["overlaps"] == 0
    assert c["max_overlap_rel"] < 1e-9


def test_restitution_exact_per_collision_and_tc_rule():
    tc = 2e-5
    s = vibrated(log_capacity=60_000, tc=tc)
    s.run(10**9)
    log = s.log[: s.ist[K.NLOG]]
    assert log.shape[0] == 60_000
    e_nominal = {K.BASE: 0.7, K.SIDE: 0.75, K.LID: 0.9}
    last = np.full(s.n, -np.inf)
    used_tc = 0
    for t, i, j, e, *_ in log:
        i, j = int(i), int(j)
        recent = t - last[i] < tc or (j >= 0 and t - last[j] < tc)
        expect = 1.0 if recent else (0.8 if j >= 0 else e_nominal[j])
        assert e == expect
        used_tc += recent
        last[i] = t
        if j >= 0:
            last[j] = t
    assert used_tc > 0
    assert np.all(log[:, 4] < 0.0)  # every collision approaches
    np.testing.assert_allclose(log[:, 5], -log[:, 3] * log[:, 4], rtol=1e-9,
                               atol=1e-12 * np.abs(log[:, 4]).max())


def carnahan_starling(phi):
    return (1.0 + phi + phi**2 - phi**3) / (1.0 - phi) ** 3


def periodic_gas(phi, n, seed, e=1.0, sample_interval=1.0):
    box = (n * math.pi * D**3 / (6.0 * phi)) ** (1.0 / 3.0)
    s = EDMDSystem(n=n, diameter=D, mass=M, e=e, geometry="periodic", box=box,
                   sample_interval=sample_interval)
    s.place_random(seed, 1.0)
    s.vel -= s.vel.mean(axis=0)
    s.set_state(s.pos, s.vel, 0.0)
    return s


@pytest.mark.parametrize("phi", [0.1, 0.3])
def test_virial_equation_of_state_is_carnahan_starling(phi):
    s = periodic_gas(phi, 500, seed=3)
    s.run(100_000)                      # equilibrate from the random insertion
    s.start_sampling()
    t0, c0 = s.time, s.collisions
    s.run(c0 + 400_000)
    theta = s.temperature()
    z = 1.0 + s.acc[K.VIRIAL] / (3.0 * s.n * theta * (s.time - t0))
    print(f"phi = {phi}: Z = {z:.5f}, Carnahan-Starling {carnahan_starling(phi):.5f}")
    assert abs(z / carnahan_starling(phi) - 1.0) < 0.01, (z, carnahan_starling(phi))


def sonine_a2(e):
    """Second Sonine coefficient of the homogeneous cooling state (van Noije & Ernst 1998)."""
    return 16.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))


def test_haff_law():
    """θ(t) = θ0/(1 + ζ0(θ0) t/2)² with the Enskog rate ζ0 = (8/√π)(1 − e²) φ χ_CS √θ/d
    (closures.md §6; × (1 + 3a2/16), a2 the HCS Sonine coefficient): a gas equilibrated
    elastically is switched to e = 0.98 and cools to θ0/4; the mean of 6 realisations agrees with
    the law within 3 standard errors on average over time and within 4 at every sample."""
    phi, e, n, dts = 0.1, 0.98, 1000, 5e-3
    chi = (1.0 - 0.5 * phi) / (1.0 - phi) ** 3
    ratios = []
    for seed in range(6):
        s = periodic_gas(phi, n, seed, sample_interval=dts)
        s.run(20 * n)                                # equilibrate elastically (structure, Maxwellian)
        pos, vel = s.snapshot()
        s.P[K.E_PP] = e
        s.set_state(pos, vel, 0.0)
        theta0 = s.temperature()
        zeta0 = (8.0 / math.sqrt(math.pi) * (1.0 - e * e) * phi * chi * math.sqrt(theta0) / D
                 * (1.0 + 3.0 * sonine_a2(e) / 16.0))
        s.ist[K.SAMPLE_K] = s.ist[K.SAMPLE_K0] = 1
        s.run(10**9, t_end=2.0 / zeta0, sampling=True)
        ke = s.ke[: s.ist[K.NSAMP]]
        t = np.arange(1, ke.size + 1) * dts
        theta = 2.0 * ke / (3.0 * n * M)
        ratios.append(theta / (theta0 / (1.0 + 0.5 * zeta0 * t) ** 2))
    m = min(r.size for r in ratios)
    assert m >= 15
    r = np.array([q[:m] for q in ratios])
    mean, err = r.mean(axis=0), r.std(axis=0, ddof=1) / math.sqrt(r.shape[0])
    avg = r.mean(axis=1)
    assert abs(avg.mean() - 1.0) < 3.0 * avg.std(ddof=1) / math.sqrt(avg.size)
    assert np.all(np.abs(mean - 1.0) < 4.0 * err), np.max(np.abs(mean - 1.0) / err)
