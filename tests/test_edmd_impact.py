"""EDMD grain–base impacts against an independent integration of the same impact map (issue 13).

One grain bounces on a sinusoidal base z_b = a0 cos ωt (restitution e_w, TC model t_c).  From each
impact the kernel logs (time, post-impact velocity), the next impact time is found independently
— the first sign change of h(τ) = z_k + w_k τ − gτ²/2 − d/2 − z_b(t_k + τ) on a fine uniform scan,
then scipy's brentq to machine precision — and the velocity from Eq. 2.9 (e_w, or 1 after less
than t_c).  The map is compared step by step (from the kernel's own impact k), so the chaos of
the bouncing-ball map does not amplify round-off.  The run includes chattering: runs of impacts
at relative speeds below 1 mm/s.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from granpetsc_edmd import kernels as K
from granpetsc_edmd.system import GRAVITY, EDMDSystem
from granpetsc_forcing.sine import SineForcing

from conftest import ROOT

D, M = 2.0e-3, 5.0e-6
F, GAMMA, E_W, TC = 30.0, 1.6, 0.5, 2.0e-5
IMPACTS = 1000
SCAN = 2.0e-7  # s, scan step of the reference root search


def kernel_impacts():
    forcing = SineForcing(frequency=F, acceleration=GAMMA)
    s = EDMDSystem(n=1, diameter=D, mass=M, e_base=E_W, tc=TC, forcing=forcing,
                   cell_radius=20 * D, lid_height=0.2, lid=False, log_capacity=IMPACTS + 1)
    pos = np.array([[0.0, 0.0, forcing.amplitude + 0.5 * D + 3e-3]])
    s.set_state(pos, np.zeros((1, 3)), 0.0)
    code = s.run(10**9)
    assert code == K.LOG_FULL
    log = s.log[: s.ist[K.NLOG]]
    assert np.all(log[:, 2] == K.BASE)
    return forcing, log


def reference_next(forcing, t0, z0, w0, t_last):
    """Next impact (time, post-impact velocity, e used) after the impact at t0 (independent)."""
    a0, om, g, rad = forcing.amplitude, forcing.omega, GRAVITY, 0.5 * D

    def h(tau):
        return z0 + w0 * tau - 0.5 * g * tau * tau - rad - a0 * np.cos(om * (t0 + tau))

    lo = 1e-10
    while True:
        taus = lo + SCAN * np.arange(1, 20001)
        vals = h(taus)
        neg = np.nonzero(vals <= 0.0)[0]
        if neg.size:
            k = neg[0]
            a = taus[k - 1] if k > 0 else lo
            break
        lo = taus[-1]
    tau = brentq(h, a, taus[k], xtol=1e-17, rtol=4 * np.finfo(float).eps, maxiter=500)
    t = t0 + tau
    w = w0 - g * tau
    vb = float(forcing.velocity(t))
    e = 1.0 if t - t_last < TC else E_W
    return t, vb - e * (w - vb), e


@pytest.mark.parametrize("scene", ["dem_smoke.yaml", "dem_am_square_dc40.yaml",
                                   "dem_am_sine_40hz.yaml"])
def test_compiled_drives_and_acceleration_bound(scene):
    """The compiled z_b of sine / square_am / sine_am equals the plugin's (forcing_params checks
    it to 1e-12 of the peak), and the bound M of |z_b''| used by the root search holds."""
    from granpetsc.config import build_forcing, load_scene
    from granpetsc_edmd.system import forcing_params

    forcing = build_forcing(load_scene(ROOT / "configs" / scene))
    params = forcing_params(forcing)
    P = np.zeros(len(K.PARAM_NAMES))
    for key, value in params.items():
        if key != "period":
            P[K.IDX[key]] = value
    t = np.linspace(0.0, 2.0 * forcing.period, 400_001)
    zb_max, ab_max = K._zb_bound(P)
    assert np.abs(forcing.position(t)).max() <= zb_max * (1 + 1e-12)
    assert np.abs(forcing.acceleration(t)).max() <= ab_max * (1 + 1e-12)


@pytest.fixture(scope="module")
def impacts():
    return kernel_impacts()


def test_impact_times_match_independent_map(impacts):
    forcing, log = impacts
    worst_t, worst_v = 0.0, 0.0
    for k in range(IMPACTS - 1):
        t0, w0, z0 = log[k, 0], log[k, 6], log[k, 7]
        t1, w1, e1 = reference_next(forcing, t0, z0, w0, t0)
        worst_t = max(worst_t, abs(t1 - log[k + 1, 0]))
        worst_v = max(worst_v, abs(w1 - log[k + 1, 6]) / max(abs(w1), 1e-3))
        assert log[k + 1, 3] == e1, f"impact {k + 1}: restitution {log[k + 1, 3]} vs {e1}"
    assert worst_t < 1e-10, worst_t
    assert worst_v < 1e-6, worst_v


def test_run_includes_chattering(impacts):
    """The comparison covers low-speed impacts and the TC rule (both restitutions occur)."""
    _, log = impacts
    rel = np.abs(log[:, 4])
    assert np.sum(rel < 1e-3) >= 50
    assert np.sum(log[:, 3] == 1.0) >= 10 and np.sum(log[:, 3] == E_W) >= 50


def test_restitution_exact_at_base(impacts):
    """Eq. 2.9 per impact: relative normal velocity after = −e × before."""
    _, log = impacts
    np.testing.assert_allclose(log[:, 5], -log[:, 3] * log[:, 4], rtol=1e-9, atol=1e-15)
