"""Garzó–Dufty closure against closures.md §5 and §6, and against Jenkins–Richman at e = 1."""

import math

import numpy as np
import pytest

from granpetsc import plugins
from granpetsc.testing import reduced_coefficients
from granpetsc_closures.garzo_dufty import GarzoDufty, c_star
from granpetsc_closures.jenkins_richman import JenkinsRichman
from granpetsc_closures.radial_distribution import RADIAL_DISTRIBUTIONS

D = 5e-3  # m
RHO_P = 2500.0  # kg/m^3
G0S = sorted(RADIAL_DISTRIBUTIONS)


# closures.md §6, dilute limit: e -> (c*, η*, κ*, μ*, ζ0*), printed to 5 decimals
DILUTE = {
    0.5: (0.10492, 1.28506, 1.91142, 1.17491, 0.31557),
    0.7: (0.00261, 1.14786, 1.35797, 0.48373, 0.21255),
    0.9: (-0.02912, 1.04332, 1.06849, 0.11570, 0.07895),
}
# closures.md §6, φ = 0.3, e = 0.7, Carnahan–Starling, printed to 6 decimals
TABLE_GD = {
    "p": 3.527697,
    "eta": 3.303165,
    "lambda": 3.089377,
    "kappa": 3.328808,
    "mu": 1.017592,
    "zeta0": 0.526732,
    "zeta_U": -0.752740,
    "chi": 2.478134,
}


def bdks98_dilute(e):
    """closures.md §6 closed forms of the dilute limit (BDKS98), computed independently with χ = 1."""
    cs = 32 * (1 - e) * (1 - 2 * e**2) / (81 - 17 * e + 30 * e**2 * (1 - e))
    z0 = 5 / 12 * (1 - e**2) * (1 + 3 * cs / 32)
    nu_eta = (1 - (1 - e) ** 2 / 4) * (1 - cs / 64)
    nu_kappa = (1 + e) / 3 * (1 + 33 / 16 * (1 - e) + (19 - 3 * e) * cs / 1024)
    eta = 1 / (nu_eta - z0 / 2)
    kappa = 2 / 3 * (1 + cs) / (nu_kappa - 2 * z0)
    mu = 2 * (z0 * kappa + cs / 3) / (2 * nu_kappa - 3 * z0)
    return cs, eta, kappa, mu, z0


@pytest.mark.parametrize("g0", G0S)
@pytest.mark.parametrize("e", sorted(DILUTE))
@pytest.mark.parametrize("theta", [1e-3, 0.7])
def test_dilute_limit_rows(e, g0, theta):
    c = GarzoDufty(restitution=e, diameter=D, particle_density=RHO_P, g0=g0)
    red = reduced_coefficients(c, 1e-9, theta)
    got = (c.c_star, red["eta"], red["kappa"], red["mu"], red["zeta0"])
    exact = bdks98_dilute(e)
    names = ("c*", "eta*", "kappa*", "mu*", "zeta0*")
    for name, g, x, t in zip(names, got, exact, DILUTE[e]):
        # the BDKS98 closed forms to 1e-6 relative (φ = 1e-9 is within O(φ) of the limit) ...
        assert float(g) == pytest.approx(x, rel=1e-6), name
        # ... and the printed table to its 5 decimals
        assert float(g) == pytest.approx(t, abs=5e-6), name
    assert float(red["p"]) == pytest.approx(1.0, rel=1e-6)
    assert float(red["lambda"]) == pytest.approx(0.0, abs=1e-6)
    assert c_star(e) == c.c_star


@pytest.mark.parametrize("theta", [1e-4, 0.3, 7.0])
@pytest.mark.parametrize("g0", G0S)
def test_table_row_phi03_e07(theta, g0):
    # both g0 options are Carnahan–Starling below φ = 0.49
    c = GarzoDufty(restitution=0.7, diameter=D, particle_density=RHO_P, g0=g0)
    red = reduced_coefficients(c, 0.3, theta)
    for key, ref in TABLE_GD.items():
        assert float(red[key]) == pytest.approx(ref, rel=1e-6), key


def test_mu_star_returned_and_consistent():
    c = GarzoDufty(0.7, D, RHO_P, g0="carnahan_starling")
    k = c.coefficients(0.3, 0.5)
    assert float(k["mu_star"]) == pytest.approx(1.017592, rel=1e-6)
    phi = np.array([1e-8, 1e-3, 0.2, 0.45, 0.55])
    k = c.coefficients(phi, 0.4)
    kappa0 = 15 / 4 * (5 * math.sqrt(math.pi) / 96) * RHO_P * D * math.sqrt(0.4)
    np.testing.assert_allclose(k["mu_star"] * 0.4 * kappa0, phi * k["mu_phi"], rtol=1e-13)
    np.testing.assert_allclose(k["mu_star"], c.reduced(phi)["mu_star"], rtol=1e-14)
    assert np.all(np.isfinite(k["mu_star"])) and np.all(np.isfinite(k["mu_phi"]))
    # μ_φ ∝ 1/φ in the dilute limit; at φ = 0 it is inf but μ* stays finite
    k0 = c.coefficients(0.0, 0.4)
    assert np.isinf(k0["mu_phi"]) and np.isfinite(k0["mu_star"]) and float(k0["mu_star"]) > 0
    for name in ("p", "eta", "lambda_b", "kappa", "zeta0", "zeta_U", "chi"):
        assert np.isfinite(k0[name]), name


def test_reduced_matches_public_call():
    c = GarzoDufty(0.85, D, RHO_P)
    phi = np.concatenate([np.linspace(0.01, 0.48, 20), np.linspace(0.5, 0.62, 7)])
    a = reduced_coefficients(c, phi, 0.2)
    b = c.reduced(phi)
    names = {"p": "p_star", "eta": "eta_star", "lambda": "lambda_star", "kappa": "kappa_star",
             "mu": "mu_star", "zeta0": "zeta0_star", "zeta_U": "zeta_U", "chi": "chi"}
    for key, name in names.items():
        np.testing.assert_allclose(a[key], b[name], rtol=1e-12, err_msg=key)


@pytest.mark.parametrize("g0", G0S)
def test_elastic_equals_jenkins_richman(g0):
    phi = np.concatenate([[1e-9, 1e-6, 1e-3], np.linspace(0.01, 0.63, 125)])
    if g0 == "carnahan_starling":
        phi = np.concatenate([phi, [0.7, 0.9]])
    theta = np.array([1e-5, 0.02, 0.3, 4.0])[:, None]
    gd = GarzoDufty(1.0, D, RHO_P, g0=g0)
    jr = JenkinsRichman(1.0, D, RHO_P, g0=g0)
    a, b = gd.coefficients(phi, theta), jr.coefficients(phi, theta)
    for key in ("p", "eta", "lambda_b", "kappa", "chi"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=0, err_msg=key)
    for key in ("mu_phi", "mu_star", "zeta0", "zeta_U"):
        np.testing.assert_array_equal(a[key], 0.0, err_msg=key)
    r = gd.reduced(phi)
    for key in ("mu_star", "zeta0_star", "zeta_U", "mu_k_star"):
        np.testing.assert_array_equal(r[key], 0.0, err_msg=key)
    assert gd.zero_terms == frozenset({"mu_phi", "zeta_U"})


def test_near_elastic_is_continuous():
    """e → 1 approaches the elastic closure (the e == 1 zeros are not a discontinuity)."""
    phi = np.linspace(0.01, 0.6, 30)
    a = GarzoDufty(1.0 - 1e-9, D, RHO_P).coefficients(phi, 0.3)
    b = GarzoDufty(1.0, D, RHO_P).coefficients(phi, 0.3)
    for key in ("p", "eta", "lambda_b", "kappa"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-7, err_msg=key)
    assert np.max(np.abs(a["mu_star"])) < 1e-6 and np.max(np.abs(a["zeta_U"])) < 1e-6
    assert GarzoDufty(0.7, D, RHO_P).zero_terms == frozenset()


def test_haff_rate_factor():
    """ζ0 = ν0 ζ0*, Γ0 = (3/2)ρθζ0 = (144/5)ρ_pφ²θ^{3/2}ζ0*/(d√π); JR's Γ times (1 + 3c*/32)."""
    e, phi, theta = 0.6, np.array([0.05, 0.3, 0.55]), 0.25
    gd, jr = GarzoDufty(e, D, RHO_P), JenkinsRichman(e, D, RHO_P)
    k = gd.coefficients(phi, theta)
    gamma = 1.5 * RHO_P * phi * theta * k["zeta0"]
    ref = 144 / 5 * RHO_P * phi**2 * theta**1.5 * gd.reduced(phi)["zeta0_star"] / (D * math.sqrt(math.pi))
    np.testing.assert_allclose(gamma, ref, rtol=1e-13)
    np.testing.assert_allclose(k["zeta0"], jr.coefficients(phi, theta)["zeta0"] * (1 + 3 * c_star(e) / 32),
                               rtol=1e-13)


def test_dufour_uses_dlnchi():
    """μ* changes where dχ/dφ jumps (φ = 0.49, default g0) while the other coefficients are continuous."""
    c = GarzoDufty(0.7, D, RHO_P)
    lo, hi = c.reduced(0.49 - 1e-12), c.reduced(0.49)
    for key in ("p_star", "eta_star", "kappa_star", "zeta0_star", "zeta_U"):
        assert float(lo[key]) == pytest.approx(float(hi[key]), rel=1e-9), key
    assert abs(float(hi["mu_star"]) - float(lo["mu_star"])) > 1e-3
    # Φ = φχ'/χ: with a g0 whose ∂ln χ/∂φ is zero the Φ terms drop out
    flat = GarzoDufty(0.7, D, RHO_P, g0=lambda phi: (np.full(np.shape(phi), 2.0), np.zeros(np.shape(phi))))
    r = flat.reduced(0.3)
    e, cs, G = 0.7, c_star(0.7), 0.6
    ps = 1 + 2 * 1.7 * G
    manual = 2 / (2 * 2 / 3 * 1.7 * (1 + 33 / 16 * 0.3 + 16.9 * cs / 1024) - 3 * float(r["zeta0_star"])) * (
        float(r["zeta0_star"] * r["kappa_k_star"]) + (ps + 2 * 1.7 * 0.3 * 2) * cs / 3
        - 0.8 * G * 1.7 * (e * 0.3 + 0.25 * (4 / 3 + e * 0.3) * cs))
    assert float(r["mu_k_star"]) == pytest.approx(manual, rel=1e-12)


def test_entry_point_and_repr():
    cls = plugins.load("granpetsc.closures", "garzo_dufty")
    assert cls is GarzoDufty
    c = cls(restitution=0.7, diameter=D, particle_density=RHO_P, g0="carnahan_starling_torquato")
    assert c.mass == pytest.approx(RHO_P * math.pi * D**3 / 6)
    assert "GarzoDufty" in repr(c) and c.name == "garzo_dufty"


def test_atd_garzo_scene_matches_jenkins_scene():
    """configs/nmr_38hz_garzo.yaml is configs/nmr_38hz.yaml with only the closure changed."""
    from pathlib import Path

    import yaml

    from granpetsc.config import load_scene

    configs = Path(__file__).resolve().parents[1] / "configs"
    jr = yaml.safe_load((configs / "nmr_38hz.yaml").read_text(encoding="utf-8"))
    gd = yaml.safe_load((configs / "nmr_38hz_garzo.yaml").read_text(encoding="utf-8"))
    assert gd.pop("closure") == {"model": "garzo_dufty", "g0": "carnahan_starling_torquato"}
    jr.pop("closure")
    assert gd == jr, "keep nmr_38hz_garzo.yaml in step with nmr_38hz.yaml (only the closure differs)"
    scene = load_scene(configs / "nmr_38hz_garzo.yaml")
    assert scene.closure.model == "garzo_dufty"
