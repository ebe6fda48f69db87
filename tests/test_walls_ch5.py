"""The flat vibrating walls of thesis ch. 3 and 5 against closed forms and an independent
quadrature: Kumaran (Eq. 5.4), Warr–Huntley (Eq. 5.3), Richman's energy-integral form (Eq. 3.34),
and the base pressure of the steady model (Eq. 3.35, ``base_pressure``)."""

import copy
import math

import numpy as np
import pytest
from scipy.integrate import quad

from conftest import SCENE_38HZ
from granpetsc.config import build_wall, scene_from_dict
from granpetsc.constants import GRAVITY
from granpetsc.errors import InputError, ParameterError
from granpetsc_forcing.sine import NoForcing, SineForcing
from granpetsc_walls import warr_huntley
from granpetsc_walls.kumaran import KumaranWall
from granpetsc_walls.richman import RichmanWall
from granpetsc_walls.warr_huntley import WarrHuntleyWall

E, V = 0.70, 0.2616        # ch. 5: particle–base restitution, rms base velocity (V_b* = 1.74)
FACTOR = 4.0 * math.sqrt(2.0 * math.pi)


def direct_energy_integral(theta, v_rms, e):
    """I_e = 2⟨∫_{−∞}^{V(ψ)} exp(−w²/2θ) c Δ(v²) dw⟩_ψ by scipy's adaptive quadrature of the raw
    integrand (no closed forms), V(ψ) = √2 V sin ψ, c = V(ψ) − w."""
    s = math.sqrt(theta)

    def over_velocities(psi):
        vb = math.sqrt(2.0) * v_rms * math.sin(psi)
        lo, hi = -12.0 * s, min(vb, 12.0 * s)
        if hi <= lo:
            return 0.0

        def f(w):
            c = vb - w
            return math.exp(-w * w / (2.0 * theta)) * c * (2 * (1 + e) * vb * c - (1 - e * e) * c * c)

        return quad(f, lo, hi, epsabs=0.0, epsrel=1e-12, limit=200)[0]

    mean = quad(over_velocities, 0.0, 2.0 * math.pi, points=[math.pi], epsabs=0.0, epsrel=1e-11,
                limit=400)[0] / (2.0 * math.pi)
    return 2.0 * mean


@pytest.mark.parametrize("theta, v_rms, e", [(1.0, 0.0, 0.7), (1.0, 0.1, 0.7), (0.1, 0.3, 0.9),
                                             (1e-3, 0.3, 0.7), (1e-6, 0.3, 0.5), (4.0, 1.0, 1.0)])
def test_warr_huntley_against_an_independent_quadrature(theta, v_rms, e):
    value = warr_huntley.energy_integral(theta, v_rms, e)
    assert value == pytest.approx(direct_energy_integral(theta, v_rms, e),
                                  rel=1e-8, abs=1e-10 * (theta + v_rms ** 2) ** 2)


def test_warr_huntley_limits():
    theta = np.array([0.5, 1.0, 2.0])
    # static wall: I_e = −4(1 − e²)θ² (the kinetic loss (m/2)(1 − e²)c² at the flux-weighted c²)
    np.testing.assert_allclose(warr_huntley.energy_integral(theta, 0.0, E),
                               -4 * (1 - E * E) * theta ** 2, rtol=1e-10)
    # slow wall: 2θV²(1 + e)(1 + 3e) − 4(1 − e²)θ² + O(V⁴)
    small = 1e-3
    expansion = 2 * theta * small ** 2 * (1 + E) * (1 + 3 * E) - 4 * (1 - E * E) * theta ** 2
    np.testing.assert_allclose(warr_huntley.energy_integral(theta, small, E), expansion,
                               rtol=1e-9)
    # at e = 1 the slow-wall input 16 θ V² is Richman's and Kumaran's too
    for wall in (RichmanWall(None, restitution=1.0, rms_velocity=small),
                 KumaranWall(None, restitution=1.0, rms_velocity=small)):
        np.testing.assert_allclose(wall.energy_integral(theta), 16 * theta * small ** 2, rtol=1e-5)
    np.testing.assert_allclose(warr_huntley.energy_integral(theta, small, 1.0),
                               16 * theta * small ** 2, rtol=1e-5)
    # cold gas (grains at rest): J → n m (1 + e)²⟨max(V(ψ), 0)³⟩/2, ⟨·⟩ = 4√2 V³/(3π), P = n m θ
    wall = WarrHuntleyWall(None, restitution=E, rms_velocity=V)
    cold, nm = 1e-9, 3.0
    expected = nm * (1 + E) ** 2 * 4 * math.sqrt(2) * V ** 3 / (3 * math.pi) / 2
    assert wall.heat_flux(0.1, cold, nm * cold, 0.0) == pytest.approx(expected, rel=1e-3)


def test_warr_huntley_flux_is_eq_5_3():
    """J = 3mηG/(d³(2π)^{3/2}) (m/T)^{1/2} I_e with ηG = φχ, T = mθ, is P I_e/(4√(2π)θ^{3/2}) for
    P = ρ_p φ χ θ."""
    d, rho_p, phi, chi, theta = 2.3e-3, 1014.0, 0.2, 1.6, 0.04
    m = rho_p * math.pi * d ** 3 / 6
    wall = WarrHuntleyWall(None, restitution=E, rms_velocity=V)
    eq_5_3 = 3 * m * phi * chi / (d ** 3 * (2 * math.pi) ** 1.5) * (m / (m * theta)) ** 0.5
    assert wall.heat_flux(phi, theta, rho_p * phi * chi * theta, 0.0) == pytest.approx(
        eq_5_3 * wall.energy_integral(theta), rel=1e-12)
    assert warr_huntley.reduced_table.cache_info().currsize >= 1     # tabulated once per e


def test_kumaran_closed_form_and_energy_extraction():
    wall = KumaranWall(None, restitution=E, rms_velocity=V)
    theta, p = np.array([1e-3, 0.01, 0.1, 1.0]), np.array([50.0, 20.0, 5.0, 1.0])
    expected = p * (4 * (1 + E) ** 2 * V ** 2 / np.sqrt(theta)
                    - 2 * (1 - E * E) * np.sqrt(theta)) / FACTOR
    np.testing.assert_allclose(wall.heat_flux(0.1, theta, p, 0.0), expected, rtol=1e-13)
    # Eq. 5.4 in starred units, with T0² in its second term (the thesis prints T0, line 941)
    gd = GRAVITY * 2.3e-3
    t_star, v_star = theta / gd, V / math.sqrt(gd)
    np.testing.assert_allclose(wall.energy_integral(theta) / gd ** 2,
                               4 * t_star * (1 + E) ** 2 * v_star ** 2
                               + 2 * (E * E - 1) * t_star ** 2, rtol=1e-13)
    # it takes energy out of a gas hotter than 2(1 + e)V²/(1 − e)
    critical = 2 * (1 + E) * V ** 2 / (1 - E)
    assert wall.heat_flux(0.1, 0.99 * critical, 1.0, 0.0) > 0 > wall.heat_flux(0.1, 1.01 * critical,
                                                                               1.0, 0.0)


def test_richman_energy_integral_is_its_flux():
    wall = RichmanWall(None, restitution=E, rms_velocity=V)
    theta, p = np.array([1e-3, 0.05, 2.0]), np.array([30.0, 10.0, 2.0])
    np.testing.assert_allclose(wall.heat_flux(0.1, theta, p, 0.0),
                               p * wall.energy_integral(theta) / (FACTOR * theta ** 1.5),
                               rtol=1e-13)


def test_fig_5_15_richman_and_warr_huntley_agree_hot_and_part_cold():
    """Thesis line 946: at V_b* = 1.74 the Warr model is comparable with Richman's at high T*, with
    substantial discrepancies at low T*."""
    gd = GRAVITY * 2.3e-3
    richman = RichmanWall(None, restitution=E, rms_velocity=V)
    warr = WarrHuntleyWall(None, restitution=E, rms_velocity=V)
    hot, cold = np.array([50.0, 100.0]) * gd, np.array([0.01, 0.05]) * gd
    ratio_hot = warr.energy_integral(hot) / richman.energy_integral(hot)
    ratio_cold = warr.energy_integral(cold) / richman.energy_integral(cold)
    assert np.all(np.abs(ratio_hot - 1) < 0.2) and np.all(ratio_cold > 3), (ratio_hot, ratio_cold)


# ------------------------------------------------------------------------- base pressure
def steady_scene(**base):
    d = copy.deepcopy(SCENE_38HZ)
    d["walls"]["base"] = {"model": "richman", "restitution": 0.7, "rms_velocity": 0.26, **base}
    d["forcing"] = {"model": "none"}
    return d


@pytest.mark.parametrize("model", ["richman", "warr_huntley", "kumaran"])
def test_steady_base_takes_the_weight_of_the_bed(model):
    """Eq. 3.35: P = N_g m g/(π R²) on the base of a steady scene (``auto``), whatever p is."""
    d = steady_scene()
    d["walls"]["base"]["model"] = model
    scene = scene_from_dict(d)
    wall = build_wall(scene, "base")
    g = scene.grains
    weight = g.count * g.mass * GRAVITY / (math.pi * scene.cell.radius ** 2)
    assert wall.base_pressure == "weight" and wall.weight_pressure == pytest.approx(weight)
    theta = np.array([0.01, 0.05])
    np.testing.assert_allclose(wall.heat_flux(0.1, theta, np.array([1.0, 99.0]), 0.0),
                               wall.heat_flux(0.1, theta, weight, 0.0), rtol=1e-14)
    assert wall.heat_flux(0.0, 0.05, 0.0, 0.0) == 0.0                    # no gas, no flux
    d["walls"]["base"]["base_pressure"] = "local"
    local = build_wall(scene_from_dict(d), "base")
    assert local.base_pressure == "local"
    assert local.heat_flux(0.1, 0.05, 2.0, 0.0) == pytest.approx(
        wall.heat_flux(0.1, 0.05, 2.0, 0.0) * 2.0 / weight)


def test_base_pressure_stays_local_where_the_thesis_takes_the_local_pressure():
    # time-dependent (shaking-frame) scene: Eq. 4.1's local p; a side wall (Eq. 3.36); no cell
    d = copy.deepcopy(SCENE_38HZ)
    d["walls"]["base"] = {"model": "richman", "restitution": 0.7}
    d["walls"]["side"] = {"model": "richman", "restitution": 0.6, "rms_velocity": 0.0}
    scene = scene_from_dict(d)
    assert build_wall(scene, "base").base_pressure == "local"
    assert build_wall(scene, "side").base_pressure == "local"
    assert RichmanWall(None, NoForcing(), restitution=0.7, rms_velocity=0.2).base_pressure == "local"
    assert RichmanWall(None, SineForcing(frequency=50, velocity=0.3), restitution=0.7,
                       boundary="base").base_pressure == "local"


@pytest.mark.parametrize("change, key", [
    ({"walls.side": {"model": "richman", "restitution": 0.6, "rms_velocity": 0.0,
                     "base_pressure": "weight"}}, "walls.side.base_pressure"),
    ({"walls.base": {"model": "richman", "restitution": 0.7, "rms_velocity": 0.26,
                     "base_pressure": "bed"}}, "walls.base.base_pressure"),
    ({"walls.base": {"model": "richman", "restitution": 0.7, "rms_velocity": 0.26,
                     "cell": 1.0}}, "walls.base.cell"),
    ({"walls.lid": {"model": "adiabatic", "boundary": "lid"}}, "walls.lid.boundary"),
])
def test_base_pressure_errors_name_the_key(change, key):
    d = steady_scene()
    for path, spec in change.items():
        d["walls"][path.split(".")[1]] = spec
    with pytest.raises(InputError) as info:
        scene_from_dict(d)
    assert info.value.key == key, str(info.value)


def test_weight_needs_the_cell():
    with pytest.raises(ParameterError) as info:
        RichmanWall(None, restitution=0.7, rms_velocity=0.2, base_pressure="weight")
    assert info.value.name == "base_pressure"


@pytest.mark.parametrize("mode", ["local", "weight"])
def test_richman_compiled_flux_is_eq_3_34(mode):
    """The compiled flux equals Eq. 3.34 written out with numpy and the pressure of
    ``wall_pressure``, bit for bit, on scalars, broadcast shapes, p = 0 and NaN."""
    from granpetsc_walls.vibrating import wall_pressure

    d = steady_scene()
    d["walls"]["base"]["base_pressure"] = mode
    wall = build_wall(scene_from_dict(d), "base")
    rng = np.random.default_rng(3)
    theta = np.concatenate([rng.uniform(1e-4, 0.2, 6), [0.05, np.nan]]).reshape(2, 4)
    p = np.concatenate([rng.uniform(-1.0, 50.0, 6), [0.0, 3.0]]).reshape(2, 4)
    for phi, th, pr in ((0.1, theta, p), (np.ones((2, 4)), theta[0], p), (0.2, 0.03, 7.0),
                        (np.ones(3), np.full(3, 0.02), np.array([0.0, np.nan, 4.0]))):
        pressure = wall_pressure(wall.base_pressure, wall.weight_pressure, pr)
        th_b = np.broadcast_to(th, np.broadcast_shapes(np.shape(phi), np.shape(th), np.shape(pr)))
        v2 = wall.velocity_at(0.0) ** 2
        s = np.sqrt(th_b + v2)
        want = (wall.flux_factor * math.sqrt(2.0 / math.pi)) * pressure * (
            2.0 * v2 / s - (1.0 - wall.restitution) * s)
        got = wall.heat_flux(phi, th, pr, 0.0)
        assert np.shape(got) == np.shape(want)
        np.testing.assert_array_equal(got, want)
