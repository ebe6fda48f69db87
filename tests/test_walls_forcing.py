"""Wall (thesis Eq. 4.1/4.2, adiabatic) and forcing (thesis §4.2 sine, static) plugins."""

import inspect
import math
from types import SimpleNamespace

import numpy as np
import pytest

from granpetsc.errors import ParameterError
from granpetsc_forcing.sine import G_STANDARD, NoForcing, SineForcing
from granpetsc_walls.adiabatic import AdiabaticWall
from granpetsc_walls.jenkins_louge import JenkinsLougeWall

GRAINS = SimpleNamespace(diameter=2.04e-3, mass=5.66e-6, density=5.66e-6 / (math.pi * 2.04e-3**3 / 6),
                         restitution=0.68, count=110)


def test_jenkins_louge_formula_and_sign():
    wall = JenkinsLougeWall(GRAINS, None, restitution=0.58)
    assert wall.velocity_condition == "no_slip"
    phi = np.array([[0.1, 0.3], [0.5, 0.05]])
    theta = np.array([[0.01, 0.02], [0.005, 0.1]])
    p = np.array([[10.0, 25.0], [3.0, 0.5]])
    J = wall.heat_flux(phi, theta, p, 0.0)
    ref = -p * np.sqrt(3 * theta) * math.sqrt(math.pi / 6) * (2 / math.pi) * (1 - 0.58)
    assert J.shape == phi.shape
    np.testing.assert_allclose(J, ref, rtol=1e-14)
    assert np.all(J < 0)  # energy leaves the gas
    # hand value: p=1 Pa, θ=1 m²/s², e_w=0.5 → −√3 √(π/6) (2/π)/2
    J1 = JenkinsLougeWall(GRAINS, restitution=0.5).heat_flux(0.2, 1.0, 1.0, 0.3)
    assert float(J1) == pytest.approx(-math.sqrt(3) * math.sqrt(math.pi / 6) / math.pi, rel=1e-14)


def test_jenkins_louge_elastic_and_broadcast():
    wall = JenkinsLougeWall(GRAINS, restitution=1.0)
    J = wall.heat_flux(np.full(5, 0.2), 0.3, np.linspace(1, 2, 5), 1.0)
    assert J.shape == (5,)
    np.testing.assert_array_equal(J, 0.0)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.01, float("nan"), "high"])
def test_jenkins_louge_bad_restitution(bad):
    with pytest.raises(ParameterError) as info:
        JenkinsLougeWall(GRAINS, None, restitution=bad)
    assert info.value.name == "restitution"


def test_jenkins_louge_restitution_required():
    sig = inspect.signature(JenkinsLougeWall)
    assert sig.parameters["restitution"].default is inspect.Parameter.empty
    with pytest.raises(TypeError):
        JenkinsLougeWall(GRAINS)


def test_adiabatic_wall():
    wall = AdiabaticWall(GRAINS)
    assert wall.velocity_condition == "no_slip"
    J = wall.heat_flux(np.ones((3, 2)), np.ones((3, 2)), np.ones((3, 2)), 0.5)
    assert J.shape == (3, 2)
    np.testing.assert_array_equal(J, 0.0)
    assert AdiabaticWall(GRAINS, None, slip=True).velocity_condition == "slip"
    with pytest.raises(ParameterError) as info:
        AdiabaticWall(GRAINS, slip="yes")
    assert info.value.name == "slip"


def test_sine_derivatives_vs_finite_differences():
    f = SineForcing(38.2, amplitude=1.5e-3)
    t = np.linspace(0.0, 2 * f.period, 101)
    h = 1e-7
    np.testing.assert_allclose(
        f.velocity(t), (f.position(t + h) - f.position(t - h)) / (2 * h), rtol=1e-6, atol=1e-8
    )
    np.testing.assert_allclose(
        f.acceleration(t), (f.velocity(t + h) - f.velocity(t - h)) / (2 * h), rtol=1e-6, atol=1e-5
    )
    # z_b = a0 cos ωt: the frame force −z_b'' = +a0ω² cos ωt (thesis §4.2)
    w = 2 * math.pi * 38.2
    np.testing.assert_allclose(f.position(t), 1.5e-3 * np.cos(w * t), rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(-f.acceleration(t), 1.5e-3 * w**2 * np.cos(w * t), rtol=1e-12,
                               atol=1e-12)
    assert f.position(0.0) == pytest.approx(1.5e-3)
    assert np.shape(f.position(np.zeros((2, 3)))) == (2, 3)


def test_sine_rms_peak_and_period():
    f = SineForcing(50.0, amplitude=1e-3)
    w = 2 * math.pi * 50.0
    assert f.period == pytest.approx(0.02)
    assert f.periods == (f.period,)
    assert f.rms_velocity == pytest.approx(1e-3 * w / math.sqrt(2))
    assert f.peak_acceleration == pytest.approx(1e-3 * w**2)
    # rms over one cycle by quadrature
    t = np.linspace(0, f.period, 20001)[:-1]
    assert np.sqrt(np.mean(f.velocity(t) ** 2)) == pytest.approx(f.rms_velocity, rel=1e-10)


def test_sine_alternative_parameters():
    w = 2 * math.pi * 38.2
    fa = SineForcing(38.2, acceleration=3.0)
    assert fa.amplitude == pytest.approx(3.0 * G_STANDARD / w**2)
    assert fa.peak_acceleration == pytest.approx(3.0 * 9.81)
    fv = SineForcing(38.2, velocity=0.4)
    assert fv.amplitude == pytest.approx(0.4 / w)
    assert fv.rms_velocity == pytest.approx(0.4 / math.sqrt(2))


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"amplitude": 1e-3, "velocity": 0.3}, {"amplitude": 1e-3, "acceleration": 2.0},
     {"amplitude": 1e-3, "acceleration": 2.0, "velocity": 0.3}],
)
def test_sine_exactly_one_of(kwargs):
    with pytest.raises(ParameterError) as info:
        SineForcing(38.2, **kwargs)
    msg = str(info.value)
    assert "amplitude" in msg and "acceleration" in msg and "velocity" in msg


@pytest.mark.parametrize(
    "args, kwargs, key",
    [
        ((0.0,), {"amplitude": 1e-3}, "frequency"),
        ((-5.0,), {"amplitude": 1e-3}, "frequency"),
        ((38.2,), {"amplitude": 0.0}, "amplitude"),
        ((38.2,), {"amplitude": -1e-3}, "amplitude"),
        ((38.2,), {"acceleration": -2.0}, "acceleration"),
        ((38.2,), {"velocity": 0.0}, "velocity"),
    ],
)
def test_sine_bad_values(args, kwargs, key):
    with pytest.raises(ParameterError) as info:
        SineForcing(*args, **kwargs)
    assert info.value.name == key


def test_no_forcing():
    f = NoForcing()
    t = np.linspace(0, 1, 7)
    for fn in (f.position, f.velocity, f.acceleration):
        out = fn(t)
        assert out.shape == t.shape
        np.testing.assert_array_equal(out, 0.0)
    assert f.period is None and f.periods == ()
    assert f.rms_velocity == 0.0 and f.peak_acceleration == 0.0


def test_richman_wall_eq_3_34_and_static_limit():
    from granpetsc_forcing.sine import SineForcing
    from granpetsc_walls.jenkins_louge import JenkinsLougeWall
    from granpetsc_walls.richman import RichmanWall

    theta, p = np.array([0.01, 0.09, 1.0]), np.array([16.5, 10.0, 3.0])
    wall = RichmanWall(None, restitution=0.7, rms_velocity=0.26)
    v2 = 0.26 ** 2
    expected = np.sqrt(2 / np.pi) * p * (2 * v2 / np.sqrt(theta + v2) - 0.3 * np.sqrt(theta + v2))
    np.testing.assert_allclose(wall.heat_flux(0.1, theta, p, 0.0), expected, rtol=1e-14)
    # hot gas, slow wall: the wall takes energy out; cold gas: it puts energy in
    assert wall.heat_flux(0.1, 10.0, 1.0, 0.0) < 0 < wall.heat_flux(0.1, 1e-4, 1.0, 0.0)
    static = RichmanWall(None, restitution=0.6, rms_velocity=0.0)
    np.testing.assert_allclose(static.heat_flux(0.2, theta, p, 0.0),
                               JenkinsLougeWall(None, restitution=0.6).heat_flux(0.2, theta, p, 0.0),
                               rtol=1e-14)
    from_forcing = RichmanWall(None, SineForcing(frequency=50.0, velocity=0.37), restitution=0.7)
    assert from_forcing.rms_velocity == pytest.approx(0.37 / np.sqrt(2))
    with pytest.raises(ParameterError) as info:
        RichmanWall(None, restitution=0.7)
    assert info.value.name == "rms_velocity"
    with pytest.raises(ParameterError):
        RichmanWall(None, restitution=1.3, rms_velocity=0.2)


def test_richman_wall_in_a_static_frame_needs_its_velocity():
    from granpetsc_forcing.sine import NoForcing
    from granpetsc_walls.richman import RichmanWall

    with pytest.raises(ParameterError) as info:
        RichmanWall(None, NoForcing(), restitution=0.7)
    assert info.value.name == "rms_velocity"


def test_jenkins_louge_slip_flag():
    """``slip: true`` makes the Jenkins–Louge wall free-slip with the same heat flux; a non-bool is
    refused naming the key."""
    no_slip = JenkinsLougeWall(GRAINS, restitution=0.74)
    slip = JenkinsLougeWall(GRAINS, restitution=0.74, slip=True)
    assert (no_slip.velocity_condition, slip.velocity_condition) == ("no_slip", "slip")
    phi, theta, p = np.array([0.1, 0.3]), np.array([0.02, 0.05]), np.array([3.0, 9.0])
    assert np.array_equal(slip.heat_flux(phi, theta, p, 0.0), no_slip.heat_flux(phi, theta, p, 0.0))
    with pytest.raises(ParameterError) as info:
        JenkinsLougeWall(GRAINS, restitution=0.74, slip="yes")
    assert info.value.name == "slip"


def test_core_never_calls_a_zero_flux_walls_heat_flux():
    """Walls whose plugin declares ``zero_heat_flux`` (the closed cell's adiabatic ones) are
    never asked for a flux: the residual and the Jacobian still evaluate with a plugin whose
    heat_flux raises, and give the same values as with the plugin's own zero flux."""
    from verification_helpers import build_model, still_cell_scene

    model = build_model(still_cell_scene(count=200, radius_d=4, height_d=12, theta_star=1.0,
                                         grid=(4, 12)))
    disc, g = model.disc, model.grid
    X = model.hydrostatic_state()
    Xdot = X.duplicate()
    Xdot.set(0.0)
    walls = disc.boundaries.owned_walls
    assert walls and all(w.zero_flux for w in walls)
    before = disc.residual_arrays(0.0, X, g.owned(Xdot)).copy()
    J = g.jacobian_matrix()

    def refuse(*args):
        raise AssertionError("the core called a zero-flux wall's heat_flux")

    for wall in walls:
        wall.plugin.heat_flux = refuse
    np.testing.assert_array_equal(disc.residual_arrays(0.0, X, g.owned(Xdot)), before)
    disc.ijacobian(None, 0.0, X, Xdot, 1.0, J, J)
    assert all(np.all(flux == 0.0) for flux in disc.terms(0.0, X)["wall_flux"].values())
