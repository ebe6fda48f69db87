"""Jenkins–Richman closure and g0 functions against closures.md §3, §4, §6."""

import math

import numpy as np
import pytest

from granpetsc.testing import reduced_coefficients
from granpetsc_closures.jenkins_richman import JenkinsRichman
from granpetsc_closures.radial_distribution import (
    CHI_FREEZE,
    RADIAL_DISTRIBUTIONS,
    carnahan_starling,
    carnahan_starling_torquato,
)

D = 5e-3  # m
RHO_P = 2500.0  # kg/m^3


TABLE_JR = {"p": 3.527697, "eta": 4.115406, "lambda": 3.634858, "kappa": 4.582137, "zeta0": 0.526603}


@pytest.mark.parametrize("theta", [1e-4, 0.3, 7.0])
def test_table_row_phi03_e07(theta):
    c = JenkinsRichman(restitution=0.7, diameter=D, particle_density=RHO_P, g0="carnahan_starling")
    red = reduced_coefficients(c, 0.3, theta)
    assert red["chi"] == pytest.approx(2.478134, rel=1e-6)
    for key, ref in TABLE_JR.items():
        assert red[key] == pytest.approx(ref, rel=1e-6), key
    assert red["mu"] == 0.0 and red["zeta_U"] == 0.0


def test_reduced_method_matches_table_and_public_call():
    c = JenkinsRichman(0.7, D, RHO_P, g0="carnahan_starling")
    r = c.reduced(0.3)
    names = {"p": "p_star", "eta": "eta_star", "lambda": "lambda_star", "kappa": "kappa_star",
             "zeta0": "zeta0_star"}
    for key, ref in TABLE_JR.items():
        assert r[names[key]] == pytest.approx(ref, rel=1e-6), key
    assert r["mu_star"] == 0.0 and r["zeta_U"] == 0.0
    phi = np.linspace(0.01, 0.6, 37)
    c2 = JenkinsRichman(0.85, D, RHO_P)
    a = reduced_coefficients(c2, phi, 0.2)
    b = c2.reduced(phi)
    for key, name in names.items():
        np.testing.assert_allclose(a[key], b[name], rtol=1e-12)


def test_torquato_default_equals_cs_below_049():
    a = JenkinsRichman(0.7, D, RHO_P).coefficients(0.3, 0.5)
    b = JenkinsRichman(0.7, D, RHO_P, g0="carnahan_starling").coefficients(0.3, 0.5)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-14)


@pytest.mark.parametrize("e", [0.3, 0.7, 1.0])
def test_dilute_limit(e):
    c = JenkinsRichman(e, D, RHO_P)
    for phi in (1e-8, 0.0):
        k = c.coefficients(phi, 0.4)
        eta0 = (5.0 * math.sqrt(math.pi) / 96.0) * RHO_P * D * math.sqrt(0.4)
        assert k["eta"] == pytest.approx(eta0, rel=1e-6)
        assert k["kappa"] == pytest.approx(15.0 / 4.0 * eta0, rel=1e-6)
        assert np.all(np.isfinite([k[n] for n in ("p", "eta", "lambda_b", "kappa", "zeta0")]))
    red = reduced_coefficients(c, 1e-9, 0.4)
    assert red["eta"] == pytest.approx(1.0, rel=1e-6)
    assert red["kappa"] == pytest.approx(1.0, rel=1e-6)
    assert red["zeta0"] == pytest.approx(5.0 / 12.0 * (1 - e * e), abs=1e-8)


def test_elastic_no_cooling():
    k = JenkinsRichman(1.0, D, RHO_P).coefficients(np.array([0.1, 0.4]), 1.0)
    np.testing.assert_array_equal(k["zeta0"], 0.0)


def test_theta_scaling():
    c = JenkinsRichman(0.7, D, RHO_P)
    phi = np.array([0.05, 0.3, 0.55])
    k1, k4 = c.coefficients(phi, 0.25), c.coefficients(phi, 1.0)
    np.testing.assert_allclose(k4["p"], 4.0 * k1["p"], rtol=1e-13)
    for name in ("eta", "lambda_b", "kappa", "zeta0"):
        np.testing.assert_allclose(k4[name], 2.0 * k1[name], rtol=1e-13)
    # Γ = (3/2)ρθζ0 ∝ θ^{3/2}, and equals 12(1−e²)ρGθ^{3/2}/(d√π) (closures.md §4)
    theta = 0.25
    gamma = 1.5 * RHO_P * phi * theta * k1["zeta0"]
    G = phi * k1["chi"]
    ref = 12.0 * (1 - 0.49) * RHO_P * phi * G * theta**1.5 / (D * math.sqrt(math.pi))
    np.testing.assert_allclose(gamma, ref, rtol=1e-13)


def test_zero_terms_declared():
    assert JenkinsRichman.zero_terms == frozenset({"mu_phi", "zeta_U"})
    k = JenkinsRichman(0.7, D, RHO_P).coefficients(np.full((2, 2), 0.3), 1.0)
    for name in JenkinsRichman.zero_terms:
        np.testing.assert_array_equal(k[name], np.zeros((2, 2)))


def test_g0_values_and_continuity():
    assert CHI_FREEZE == pytest.approx(5.69162, abs=1e-5)  # closures.md §3 (6 digits)
    chi_cs, _ = carnahan_starling(0.3)
    assert chi_cs == pytest.approx(2.478134, rel=1e-6)
    lo, dlo = carnahan_starling_torquato(0.49 - 1e-12)
    hi, dhi = carnahan_starling_torquato(0.49)
    assert lo == pytest.approx(hi, rel=1e-10)
    assert dlo == pytest.approx(29.7, abs=0.05)
    assert dhi == pytest.approx(37.9, abs=0.05)
    assert carnahan_starling_torquato(0.6)[0] == pytest.approx(CHI_FREEZE * 0.15 / 0.04, rel=1e-12)
    chi, dchi = carnahan_starling_torquato(np.array([0.64, 0.7]))
    assert np.all(np.isinf(chi)) and np.all(np.isinf(dchi))
    assert set(RADIAL_DISTRIBUTIONS) == {"carnahan_starling", "carnahan_starling_torquato"}


@pytest.mark.parametrize("name", sorted(RADIAL_DISTRIBUTIONS))
def test_g0_derivative_vs_finite_differences(name):
    f = RADIAL_DISTRIBUTIONS[name]
    # both Torquato-model branches, away from the kink at 0.49
    phi = np.concatenate([np.linspace(0.0, 0.48, 25), np.linspace(0.50, 0.63, 14)])
    h = 1e-6
    chi, dchi = f(phi)
    assert chi.shape == dchi.shape == phi.shape
    fd = (f(phi + h)[0] - f(phi - h)[0]) / (2 * h)
    np.testing.assert_allclose(dchi, fd, rtol=1e-6)
    assert f(0.0)[0] == pytest.approx(1.0)


def test_mass_and_repr():
    c = JenkinsRichman(0.7, D, RHO_P)
    assert c.mass == pytest.approx(RHO_P * math.pi * D**3 / 6)
    assert "jenkins" in repr(c).lower()


@pytest.mark.parametrize("name", ["carnahan_starling", "carnahan_starling_torquato"])
def test_user_g0_callable_gives_the_builtin_coefficients(name):
    """A g0 given as a callable (the closure's generic path) gives bitwise the coefficients and
    derivatives of the same built-in g0 (its compiled path), on arrays and on scalars."""
    from granpetsc_closures.radial_distribution import RADIAL_DISTRIBUTIONS

    g0 = RADIAL_DISTRIBUTIONS[name]
    builtin = JenkinsRichman(0.8, 2e-3, 2500.0, g0=name)
    user = JenkinsRichman(0.8, 2e-3, 2500.0, g0=lambda phi: g0(phi))
    phi = np.linspace(0.0, 0.62, 24).reshape(4, 6)
    theta = np.linspace(1e-4, 0.3, 24).reshape(4, 6)
    for args in ((phi, theta), (0.3, 0.05), (phi[:, :1], 0.2)):
        for method in ("coefficients", "derivatives"):
            a, b = getattr(builtin, method)(*args), getattr(user, method)(*args)
            assert a.keys() == b.keys()
            for key in a:
                assert a[key].shape == b[key].shape and np.array_equal(a[key], b[key]), key
