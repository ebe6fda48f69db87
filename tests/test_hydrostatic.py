"""Isothermal atmosphere (DESIGN §10): well balanced at rest, and the closed-form profiles.

Elastic grains (e = 1: no collisional cooling), a static cell (forcing "none"), adiabatic no-slip
walls, Jenkins–Richman with the Carnahan–Starling g0, so p = φθ(1 + 4φχ) = φθZ(φ) in scaled units
and the rest state is isothermal with dp/dz = −φ:

- dilute (φ ≪ 1, Z → 1):  φ ∝ exp(−z/θ);
- dense (CS):             ln φ + (8φ − 9φ² + 3φ³)/(1 − φ)³ = C − z/θ,

with the constant fixed by the grain count (the solid volume per unit base area ∫φ dz).  The model
starts from ``hydrostatic_state()`` and is integrated in time by the real TS set-up: the velocity
must stay at round-off and the grain count be exact; the profile must approach the closed form at
2nd order in Δz.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from granpetsc.grid import PHI, THETA, U, V

from verification_helpers import (bcast, build_model, format_table, gathered, grain_volume,
                                  max_abs, observed_orders, petsc_options, still_cell_scene)

#: name: (grains, R/d, H/d, θ*, nz of the refinement sequence)
ATMOSPHERES = {
    # one grain in a very wide cell: φ ~ 3e-7, so the excluded-volume correction 4φχ ~ 1e-6 is far
    # below the discretisation error and the ideal-gas closed form is the reference
    "dilute": dict(count=1, radius_d=400, height_d=12, theta_star=4.0, nz=(16, 32, 64)),
    # base packing ≈ 0.39, falling by orders of magnitude (dense to dilute) up to the lid
    "dense": dict(count=400, radius_d=5, height_d=16, theta_star=1.0, nz=(24, 48, 96)),
}
REST_TIME = 5.0          # scaled time units √(d/g)
MIN_ORDER = 1.8


def scene(name, nr, nz):
    a = ATMOSPHERES[name]
    return still_cell_scene(count=a["count"], radius_d=a["radius_d"], height_d=a["height_d"],
                            theta_star=a["theta_star"], grid=(nr, nz), restitution=1.0,
                            forcing="none", g0="carnahan_starling", phi_floor=1e-14)


# --------------------------------------------------------------------------- closed forms
def cs_potential(phi):
    """ln φ + (8φ − 9φ² + 3φ³)/(1 − φ)³: θ times it is ∫ d(φZ)/φ for Carnahan–Starling."""
    return math.log(phi) + (8 * phi - 9 * phi ** 2 + 3 * phi ** 3) / (1 - phi) ** 3


def dense_profile(z, C, theta):
    """φ(z) from ln φ + (8φ − 9φ² + 3φ³)/(1 − φ)³ = C − z/θ (brentq per height)."""
    z = np.atleast_1d(z)
    return np.array([brentq(lambda p: cs_potential(p) - (C - zz / theta), 1e-300, 0.6399,
                            xtol=1e-300, rtol=1e-15, maxiter=500) for zz in z])


def closed_form(name, z, solid_height, height):
    """Closed-form φ at heights z holding the solid volume ``solid_height`` = ∫_0^H φ dz."""
    theta = ATMOSPHERES[name]["theta_star"]
    if name == "dilute":
        phi0 = solid_height / (theta * (1.0 - math.exp(-height / theta)))
        return phi0 * np.exp(-np.asarray(z) / theta)

    def mass(C):
        return quad(lambda zz: dense_profile(zz, C, theta)[0], 0.0, height, limit=200,
                    epsabs=1e-14, epsrel=1e-13)[0] - solid_height

    C = brentq(mass, cs_potential(1e-6), cs_potential(0.63), xtol=1e-14, rtol=1e-15)
    return dense_profile(z, C, theta)


def test_closed_forms_solve_the_balance():
    """The dense closed form satisfies θ d(φZ)/dz = −φ and reduces to exp(−z/θ) when dilute."""
    theta, C = 1.3, cs_potential(0.35)
    z = np.linspace(0.2, 5.0, 7)
    h = 1e-4
    phi = dense_profile(z, C, theta)
    chi = lambda p: (2 - p) / (2 * (1 - p) ** 3)  # noqa: E731
    p = lambda z_: (lambda f: theta * f * (1 + 4 * f * chi(f)))(dense_profile(z_, C, theta))  # noqa: E731
    dpdz = (p(z + h) - p(z - h)) / (2 * h)
    np.testing.assert_allclose(dpdz, -phi, rtol=1e-7)
    dilute = dense_profile(z, cs_potential(1e-9), theta)
    np.testing.assert_allclose(dilute / dilute[0], np.exp(-(z - z[0]) / theta), rtol=1e-7)


# ------------------------------------------------------------------------------- at rest
_REST = {}

#: Makes SNES take at least one Newton step per time step (see test_atmosphere_conserves_grains).
FORCE_ITERATION = {"snes_force_iteration": True}


def rest_run(name, force_iteration=False):
    """Integrate the atmosphere ``name`` from hydrostatic_state() to REST_TIME (cached; collective).

    Returns the final time, step count, max |u|, |v|, the relative grain-count drift and the max
    relative change of φ and absolute change of θ.
    """
    key = (name, force_iteration)
    if key in _REST:
        return _REST[key]
    model = build_model(scene(name, 4, ATMOSPHERES[name]["nz"][0]))
    grid = model.grid
    X = model.hydrostatic_state()
    before = gathered(grid, X)
    n0 = grain_volume(grid, X)
    with petsc_options(FORCE_ITERATION if force_iteration else {}):
        ts = model.integrate(X, REST_TIME)
    after = gathered(grid, X)
    n1 = grain_volume(grid, X)
    out = {
        "t": bcast(ts.getTime()), "steps": bcast(ts.getStepNumber()),
        "umax": max_abs(grid, X, U), "vmax": max_abs(grid, X, V),
        "drift": abs(n1 - n0) / n0,
        "dphi": float(np.max(np.abs(after[..., PHI] / before[..., PHI] - 1.0))),
        "dtheta": float(np.max(np.abs(after[..., THETA] - before[..., THETA]))),
    }
    out["text"] = (f"{name}{' (snes_force_iteration)' if force_iteration else ''}: "
                   f"t = {out['t']:.3g} after {out['steps']} steps, max|u| = {out['umax']:.3e}, "
                   f"max|v| = {out['vmax']:.3e}, grain drift {out['drift']:.3e}, "
                   f"max rel. change of φ {out['dphi']:.3e}, of θ {out['dtheta']:.3e}")
    print(out["text"])
    ts.destroy()
    X.destroy()
    _REST[key] = out
    return out


@pytest.mark.parametrize("name", list(ATMOSPHERES))
def test_atmosphere_stays_at_rest(name):
    """From hydrostatic_state() the integrated state keeps u = v = 0 to round-off (well balanced)."""
    run = rest_run(name)
    assert run["t"] == pytest.approx(REST_TIME, rel=1e-12)
    assert run["umax"] < 1e-10 and run["vmax"] < 1e-10, run["text"]


@pytest.mark.parametrize("name, force_iteration", [
    ("dense", False),
    ("dilute", False),
    ("dilute", True),
])
def test_atmosphere_conserves_grains(name, force_iteration):
    """The grain count N π d³/6 = Σ φ 2πr Δr Δz is conserved to 1e-12 and φ, θ do not move
    (e = 1: no cooling, no heating)."""
    run = rest_run(name, force_iteration)
    theta = ATMOSPHERES[name]["theta_star"]
    assert run["drift"] <= 1e-12, run["text"]
    assert run["dphi"] <= 1e-11, run["text"]
    assert run["dtheta"] <= 1e-11 * theta, run["text"]


@pytest.mark.parametrize("name", [
    "dense",
    "dilute",
])
def test_hydrostatic_state_holds_the_grain_count(name):
    """hydrostatic_state() holds the scene's N π d³/6 to round-off."""
    model = build_model(scene(name, 4, ATMOSPHERES[name]["nz"][0]))
    X = model.hydrostatic_state()
    volume = grain_volume(model.grid, X)
    expected = model.scene.grains.count * math.pi / 6.0     # scaled solid volume N π d³/6
    X.destroy()
    assert volume == pytest.approx(expected, rel=1e-12, abs=0.0)


# -------------------------------------------------------------------- closed-form profile
@pytest.mark.parametrize("name", list(ATMOSPHERES))
def test_atmosphere_profile_second_order(name):
    """The discrete rest profile (after a short integration) converges to the closed form at 2nd
    order in Δz, in the max and L2 norms of the relative error φ_h/φ − 1."""
    a = ATMOSPHERES[name]
    h, emax, el2 = [], [], []
    for nz in a["nz"]:
        model = build_model(scene(name, 2, nz))
        grid = model.grid
        X = model.hydrostatic_state()
        with petsc_options():                       # leave no model defaults behind
            ts = model.integrate(X, 1.0)
        fields = gathered(grid, X)
        ts.destroy()
        X.destroy()
        column = fields[:, :, PHI]
        assert np.ptp(column, axis=1).max() <= 1e-13 * column.max()   # radially uniform
        z = grid.global_z()
        solid_height = model.solid_height()
        reference = bcast(closed_form(name, z, solid_height, grid.height)
                          if grid.comm.getRank() == 0 else None)
        rel = column[:, 0] / reference - 1.0
        h.append(grid.dz)
        emax.append(float(np.max(np.abs(rel))))
        el2.append(float(np.sqrt(np.mean(rel ** 2))))
    table = f"{name}: dz = {h}\n" + format_table(h, {"max rel": emax, "L2 rel": el2})
    print(table)
    for errs in (emax, el2):
        orders = observed_orders(h, errs)
        assert np.all(orders >= MIN_ORDER), table


# ------------------------------------------------------------------ the column solver itself
def cs_pressure(floor):
    """Scaled Carnahan–Starling pressure φθ(1 + 4φχ) on φ floored at ``floor``, counting calls."""
    def pressure(phi, theta):
        pressure.calls += 1
        f = np.maximum(phi, floor)
        return f * theta * (1.0 + 4.0 * f * (2.0 - f) / (2.0 * (1.0 - f) ** 3))
    pressure.calls = 0
    return pressure


def march_reference(phi0, theta, dz, nz, pressure, gravity):
    """The face balances marched row by row with brentq from φ_0 (an independent reference)."""
    half = 0.5 * dz * gravity
    lhs = lambda f: pressure(np.array([f]), np.array([theta]))[0] + half * f  # noqa: E731
    column = np.zeros(nz)
    column[0] = phi0
    for j in range(nz - 1):
        rhs = lhs(column[j]) - 2.0 * half * column[j]
        if not (rhs > lhs(0.0) and column[j] > 0.0):
            break
        column[j + 1] = brentq(lambda f: lhs(f) - rhs, 0.0, column[j], xtol=1e-300, rtol=1e-15)
    return column


@pytest.mark.parametrize("theta, solid_height, nz, gravity", [
    (0.05, 1.0, 120, 1.0),     # dense bed with a top well below the lid: rows above it empty
    (1.0, 2.6, 48, 1.0),       # dense at the base, down to φ ~ 1e-3 at the lid
    (4.0, 1e-6, 16, 1.0),      # dilute (ideal gas) over the whole cell
    (1.0, 2.0, 24, 0.0),       # free fall: a uniform column
])
def test_column_solves_the_face_balances(theta, solid_height, nz, gravity):
    """hydrostatic_column: every face balance p_{j+1} + hφ_{j+1} = p_j − hφ_j to round-off, the
    march's top (rows above it 0), the grain count to 1e-14, the row-by-row march from its base
    value to 1e-12, and a few closure calls in all (one per Newton iteration of the column)."""
    from granpetsc.hydro.hydrostatic import hydrostatic_column

    dz = 16.0 / nz
    pressure = cs_pressure(1e-14)
    column = hydrostatic_column(theta, dz, nz, solid_height, pressure, gravity=gravity)
    calls = pressure.calls
    assert abs(column.sum() * dz / solid_height - 1.0) <= 1e-14
    half = 0.5 * dz * gravity
    top = np.count_nonzero(column)
    assert np.all(column[top:] == 0.0) and np.all(column[:top] > 0.0)
    p = pressure(column, np.full(nz, theta))
    lhs, rhs = p + half * column, p - half * column
    scale = lhs[1:top] + p[:top - 1] + half * column[:top - 1]
    assert np.max(np.abs(lhs[1:top] - rhs[:top - 1]) / scale, initial=0.0) <= 1e-15
    floor = pressure(np.zeros(1), np.full(1, theta))[0]
    assert np.all(rhs[:top - 1] > floor)
    assert top == nz or rhs[top - 1] <= floor
    reference = march_reference(column[0], theta, dz, nz, pressure, gravity)
    assert np.count_nonzero(reference) == top
    np.testing.assert_allclose(column, reference, rtol=1e-12, atol=0.0)
    assert calls <= 10, calls
    if gravity == 0.0:
        np.testing.assert_allclose(column, solid_height / (nz * dz), rtol=1e-14)


def test_column_refuses_what_no_column_holds():
    """More grains than the cell holds, and a pressure that falls with φ: InputError with the key."""
    from granpetsc.errors import InputError
    from granpetsc.hydro.hydrostatic import hydrostatic_column

    with pytest.raises(InputError, match="cell.height"):
        hydrostatic_column(1.0, 0.5, 10, 0.64 * 5.0, cs_pressure(1e-14))
    with pytest.raises(InputError, match="numerics.initial_temperature"):
        hydrostatic_column(1.0, 0.5, 10, 1.0, lambda phi, theta: -10.0 * phi * theta)
    with pytest.raises(InputError, match="numerics.initial_temperature"):   # base past φ = 0.6399
        hydrostatic_column(0.05, 16.0 / 120, 120, 1.49, cs_pressure(1e-14))


@pytest.mark.parametrize("count, theta", [(22000, 1.5e-4), (40000, 3e-4), (8000, 5e-5)])
def test_cold_dense_column_balances(count, theta):
    """A cold, dense PEPT column (configs/column_1d_steady.yaml with many more grains and a low
    numerics.initial_temperature [m²/s²], Jenkins–Richman with the Torquato branch): the initial
    state holds the grains and balances every face to round-off (a 1025-node table refused
    these beds)."""
    from pathlib import Path

    import yaml

    from granpetsc.config import scene_from_dict
    from granpetsc.hydro.column import KineticZModel

    root = Path(__file__).resolve().parents[1]
    with open(root / "configs" / "column_1d_steady.yaml", encoding="utf-8") as fh:
        d = yaml.safe_load(fh)
    d["grains"]["count"] = count
    d["numerics"]["initial_temperature"] = theta
    model = KineticZModel(scene_from_dict(d))
    X = model.hydrostatic_state()
    phi = gathered(model.grid, X)[:, 0, PHI]
    g = model.grid
    assert abs(phi.sum() * g.dz / model.solid_height() - 1.0) <= 1e-12
    top = np.count_nonzero(phi)
    p = model.disc.pressure(phi[:top], np.full(top, model.initial_theta()))
    half = 0.5 * g.dz
    lhs, rhs = p[1:] + half * phi[1:top], p[:-1] - half * phi[:top - 1]
    assert np.max(np.abs(lhs - rhs) / (lhs + np.abs(rhs))) <= 1e-12


def test_unconverged_column_is_reported(monkeypatch, caplog):
    """A column whose Newton iteration is cut short still holds the grains and is returned, with
    a warning that names its face imbalance and numerics.initial_temperature; a converged one
    (and an unconverged one with ``report=False``) warns of nothing."""
    import logging

    from granpetsc.hydro import hydrostatic

    args = (0.05, 16.0 / 120, 120, 1.0, cs_pressure(1e-14))
    with caplog.at_level(logging.WARNING, logger="granpetsc.hydro"):
        converged = hydrostatic.hydrostatic_column(*args)
    assert not caplog.records
    assert hydrostatic.face_imbalance(converged, *args[:2], args[4]) <= 1e-15
    monkeypatch.setattr(hydrostatic, "NEWTON_ITERATIONS", 1)
    with caplog.at_level(logging.WARNING, logger="granpetsc.hydro"):
        hydrostatic.hydrostatic_column(*args, report=False)
        assert not caplog.records
        column = hydrostatic.hydrostatic_column(*args)
    (record,) = caplog.records
    imbalance = hydrostatic.face_imbalance(column, *args[:2], args[4])
    assert imbalance > 1e-15
    assert f"{imbalance:.2g}" in record.getMessage()
    assert "numerics.initial_temperature" in record.getMessage()
    assert abs(column.sum() * args[1] / args[3] - 1.0) <= 1e-8
