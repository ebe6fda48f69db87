"""Homogeneous cooling (Haff's law, closures.md §6, DESIGN §10) with the real model and TS.

A uniform gas at rest (φ = 0.1, θ0 = g d) of inelastic grains (e = 0.7, Jenkins–Richman) in a cell
with adiabatic walls, in free fall: the forcing plugin below moves the base with z_b'' = −g, so
the shaking-frame body force −φ(1 + z_b''/g) vanishes and the state stays uniform.  Then
(3/2)φ dθ/dt = −(3/2)φθζ0(θ) with ζ0 ∝ √θ, whose solution is θ(t) = θ0/(1 + ζ0(θ0) t/2)².
"""

import math

import numpy as np
import pytest
from petsc4py import PETSc

from granpetsc.grid import PHI, THETA, U, V
from granpetsc.hydro.scales import GRAVITY

from verification_helpers import (bcast, build_model, gathered, max_abs, petsc_options,
                                  set_owned, still_cell_scene)


class FreeFallForcing:
    """Test forcing: the cell falls freely, z_b(t) = −g t²/2 (forcing contract of
    granpetsc_forcing.sine: SI, vectorised over numpy t)."""

    name = "free_fall"
    period = None
    periods = ()
    amplitude = 0.0
    rms_velocity = 0.0
    peak_velocity = 0.0
    peak_acceleration = GRAVITY

    def position(self, t):
        return -0.5 * GRAVITY * np.asarray(t, dtype=float) ** 2

    def velocity(self, t):
        return -GRAVITY * np.asarray(t, dtype=float)

    def acceleration(self, t):
        return np.full(np.shape(t), -GRAVITY)


RADIUS_D, HEIGHT_D = 5, 10
COUNT = 150                        # φ = N/(6 R² H) = 0.1 in units of d
THETA0 = 1.0                       # θ0/(g d)
TIMES = (0.5, 2.0, 5.0, 10.0)      # scaled; θ falls to ~0.16 θ0 by t = 10
TOLERANCES = {"ts_rtol": 1e-8, "ts_atol": 1e-8}


def test_free_fall_forcing_contract():
    f = FreeFallForcing()
    t = np.linspace(0.0, 1.0, 11)
    h = 1e-6
    np.testing.assert_allclose(f.velocity(t), (f.position(t + h) - f.position(t - h)) / (2 * h),
                               rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(f.acceleration(t), (f.velocity(t + h) - f.velocity(t - h)) / (2 * h),
                               rtol=1e-8)
    assert np.shape(f.acceleration(np.zeros((2, 3)))) == (2, 3)
    assert f.period is None and f.periods == () and f.rms_velocity == 0.0


def haff_cooling_factor(closure, e):
    """ζ0/ζ0_JR: 1 for Jenkins–Richman, 1 + 3c*/32 for Garzó–Dufty (closures.md §5.1, §5.3)."""
    if closure == "jenkins_richman":
        return 1.0
    c_star = 32 * (1 - e) * (1 - 2 * e ** 2) / (81 - 17 * e + 30 * e ** 2 * (1 - e))
    return 1.0 + 3.0 * c_star / 32.0


@pytest.mark.parametrize("closure, e", [("jenkins_richman", 0.7), ("garzo_dufty", 0.5)])
def test_haff_law(closure, e):
    scene = still_cell_scene(count=COUNT, radius_d=RADIUS_D, height_d=HEIGHT_D, theta_star=THETA0,
                             grid=(4, 8), restitution=e, forcing=FreeFallForcing,
                             g0="carnahan_starling", closure=closure)
    model = build_model(scene)
    grid = model.grid
    assert model.frame_acceleration(3.7) == -1.0          # the body force cancels exactly
    phi0 = COUNT / (6.0 * RADIUS_D ** 2 * HEIGHT_D)
    assert phi0 == pytest.approx(0.1, rel=1e-14)
    zeta0 = float(model.disc.coefficients(np.array(phi0), np.array(THETA0))["zeta0"])
    # closure.md §4: ζ0 = Γ/((3/2)ρθ) = 8(1 − e²)φχ√θ/(d√π), scaled by √(d/g); GD × (1 + 3c*/32)
    chi = (2 - phi0) / (2 * (1 - phi0) ** 3)
    expected = (8 * (1 - e ** 2) * phi0 * chi * math.sqrt(THETA0) / math.sqrt(math.pi)
                * haff_cooling_factor(closure, e))
    assert zeta0 == pytest.approx(expected, rel=1e-12)

    X = grid.da.createGlobalVec()
    set_owned(grid, X, phi0, THETA0, 0.0, 0.0)
    rows, t = [], 0.0
    with petsc_options(TOLERANCES):
        for t_next in TIMES:
            ts = model.integrate(X, t_next - t)       # autonomous: each call restarts at 0
            t += bcast(ts.getTime())
            ts.destroy()
            fields = gathered(grid, X)
            theta = fields[..., THETA]
            haff = THETA0 / (1.0 + 0.5 * zeta0 * t) ** 2
            rows.append({
                "t": t, "theta": float(theta.mean()), "haff": haff,
                "rel": float(np.max(np.abs(theta / haff - 1.0))),
                "theta_spread": float(np.ptp(theta)),
                "phi_dev": float(np.max(np.abs(fields[..., PHI] - phi0))),
                "umax": max_abs(grid, X, U), "vmax": max_abs(grid, X, V),
            })
    X.destroy()
    text = "\n".join(f"t = {r['t']:5.2f}: θ = {r['theta']:.8f}, Haff {r['haff']:.8f}, "
                     f"rel. error {r['rel']:.2e}, spread θ {r['theta_spread']:.1e}, "
                     f"|φ − φ0| {r['phi_dev']:.1e}, max|u| {r['umax']:.1e}, max|v| {r['vmax']:.1e}"
                     for r in rows)
    print(f"ζ0(θ0) = {zeta0:.6f}\n{text}")
    for r, t_expected in zip(rows, TIMES):
        assert r["t"] == pytest.approx(t_expected, rel=1e-12), text
        assert r["rel"] < 1e-4, text
        assert r["theta_spread"] < 1e-12, text
        assert r["phi_dev"] < 1e-13, text
        assert r["umax"] < 1e-12 and r["vmax"] < 1e-12, text
    assert rows[-1]["theta"] < 0.2 * THETA0           # it really cooled
    # the tight tolerances were for this test only
    opts = PETSc.Options()
    assert all(opts.getString(k, "unset") != str(v) for k, v in TOLERANCES.items())
