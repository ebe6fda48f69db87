"""The closure conformance kit (granpetsc.testing): built-in closures pass, broken closures fail."""

import numpy as np
import pytest

from granpetsc.errors import ParameterError
from granpetsc.testing import CHECKS, check_closure
from granpetsc_closures.garzo_dufty import GarzoDufty
from granpetsc_closures.jenkins_richman import JenkinsRichman
from granpetsc_closures.radial_distribution import RADIAL_DISTRIBUTIONS

G0S = sorted(RADIAL_DISTRIBUTIONS)


@pytest.mark.parametrize("g0", G0S)
@pytest.mark.parametrize("cls", [JenkinsRichman, GarzoDufty], ids=lambda c: c.__name__)
def test_builtin_closures_conform(cls, g0):
    report = check_closure(cls, g0=g0)
    if cls is JenkinsRichman:   # declares its exact derivatives, which the kit checks
        assert set(report.passed) == set(CHECKS) and report.skipped == []
    else:
        assert set(report.passed) == set(CHECKS) - {"derivatives"}
        assert report.skipped == ["derivatives"]
    assert cls.__name__ in str(report)


def test_fixture_from_pytest11_plugin(closure_conformance):
    """The `closure_conformance` fixture comes from the installed pytest11 entry point."""
    assert closure_conformance is check_closure
    closure_conformance(GarzoDufty, diameter=2.04e-3, particle_density=2600.0)


# ---------------------------------------------------------------- closures with derivatives
class JRWithPressureDerivatives(JenkinsRichman):
    """Jenkins–Richman declaring dp/dφ and dp/dθ (dp/dφ has a kink at φ = 0.49 with the default g0)."""

    def derivatives(self, phi, theta):
        phi, theta = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float))
        chi, dchi = self.chi(phi)
        a = 2.0 * (1.0 + self.restitution)
        rho_p = self.particle_density
        return {
            "dp_dphi": rho_p * theta * (1.0 + a * phi * chi) + rho_p * phi * theta * a * (chi + phi * dchi),
            "dp_dtheta": rho_p * phi * (1.0 + a * phi * chi),
        }


class JRWrongDerivative(JRWithPressureDerivatives):
    def derivatives(self, phi, theta):
        d = super().derivatives(phi, theta)
        d["dp_dtheta"] = d["dp_dtheta"] * 1.001
        return d


class JRUnknownDerivativeKey(JRWithPressureDerivatives):
    def derivatives(self, phi, theta):
        return {"dpressure_dphi": np.zeros(np.broadcast_shapes(np.shape(phi), np.shape(theta)))}


def test_declared_derivatives_checked_and_kink_skipped():
    report = check_closure(JRWithPressureDerivatives)
    assert "derivatives" in report.passed
    # the default g0 branch switch at φ = 0.49 is a kink of dp/dφ: detected and skipped, not failed
    assert any("dp_dphi" in n and "not smooth" in n for n in report.notes)
    check_closure(JRWithPressureDerivatives, g0="carnahan_starling")


def test_wrong_derivative_fails():
    with pytest.raises(AssertionError, match=r"'derivatives'.*'dp_dtheta'.*phi=.*theta=.*e="):
        check_closure(JRWrongDerivative)
    with pytest.raises(AssertionError, match=r"'derivatives'.*dpressure_dphi"):
        check_closure(JRUnknownDerivativeKey)


# ----------------------------------------------------------------------- broken closures
class BrokenBase(JenkinsRichman):
    """Jenkins–Richman without its derivatives() (each subclass breaks one coefficient)."""

    derivatives = None


class EtaLinearInTheta(BrokenBase):
    """The deliberately broken closure: η ∝ θ instead of √θ."""

    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        k["eta"] = k["eta"] * np.sqrt(np.asarray(theta, float) / 1.0)
        return k


class MissingZetaU(BrokenBase):
    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        del k["zeta_U"]
        return k


class ScalarDufour(BrokenBase):
    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        k["mu_phi"] = 0.0
        return k


class NotVectorised(BrokenBase):
    """Evaluates χ at the mean packing fraction of the array."""

    def coefficients(self, phi, theta):
        phi = np.asarray(phi, float)
        k = super().coefficients(np.full(phi.shape, phi.mean()), theta)
        return k


class NegativeDenseConductivity(BrokenBase):
    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        k["kappa"] = np.where(np.asarray(phi) > 0.5, -k["kappa"], k["kappa"])
        return k


class NaNWhenDilute(BrokenBase):
    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        k["eta"] = np.where(np.asarray(phi) < 1e-3, np.nan, k["eta"])
        return k


class DissipatesWhenElastic(BrokenBase):
    def coefficients(self, phi, theta):
        k = super().coefficients(phi, theta)
        k["zeta0"] = k["zeta0"] + 1e-3 * np.sqrt(theta) * np.asarray(phi)
        return k


class LyingZeroTerms(BrokenBase):
    zero_terms = frozenset({"mu_phi", "zeta_U", "zeta0"})


class MisspelledZeroTerm(BrokenBase):
    zero_terms = frozenset({"mu"})


class NoValidation(BrokenBase):
    def __init__(self, restitution, diameter, particle_density, g0="carnahan_starling_torquato"):
        super().__init__(min(abs(restitution), 1.0), abs(diameter), abs(particle_density), g0)


class ConstructorFails(BrokenBase):
    def __init__(self, restitution, diameter, particle_density, g0="carnahan_starling_torquato"):
        if restitution < 0.4:
            raise ParameterError("restitution", "too inelastic for me")
        super().__init__(restitution, diameter, particle_density, g0)


@pytest.mark.parametrize(
    "cls, check, key",
    [
        (EtaLinearInTheta, "theta_scaling", "eta"),
        (MissingZetaU, "keys", "zeta_U"),
        (ScalarDufour, "shapes", "mu_phi"),
        (NotVectorised, "vectorisation", None),
        (NegativeDenseConductivity, "positivity", "kappa"),
        (NaNWhenDilute, "finite", "eta"),
        (DissipatesWhenElastic, "elastic_limit", "zeta0"),
        (LyingZeroTerms, "zero_terms", "zeta0"),
        (MisspelledZeroTerm, "zero_terms", "mu"),
        (NoValidation, "parameters", "restitution"),
        (ConstructorFails, "construct", None),
    ],
    ids=lambda x: getattr(x, "__name__", x),
)
def test_broken_closure_fails(cls, check, key):
    with pytest.raises(AssertionError) as info:
        check_closure(cls)
    msg = str(info.value)
    assert f"check '{check}' failed" in msg, msg
    assert cls.__name__ in msg, msg
    if key is not None:
        assert f"key {key!r}" in msg, msg
    if check not in ("parameters",):
        assert "e=" in msg, msg


def test_broken_eta_message_names_the_point():
    with pytest.raises(AssertionError) as info:
        check_closure(EtaLinearInTheta)
    msg = str(info.value)
    assert "theta_scaling" in msg and "'eta'" in msg and "theta^0.5" in msg
    assert "phi=" in msg and "theta=" in msg and "e=" in msg
    # skipping the failing check lets the rest pass: the kit pinpoints, it does not just fail
    report = check_closure(EtaLinearInTheta, skip=["theta_scaling"])
    assert "theta_scaling" in report.skipped


def test_grid_options_and_errors():
    report = check_closure(GarzoDufty, phi_grid=[0.01, 0.3, 0.55], theta_grid=[0.1, 2.0],
                           restitution_grid=[0.6, 1.0])
    assert "elastic_limit" in report.passed
    with pytest.raises(ValueError, match="unknown conformance checks"):
        check_closure(GarzoDufty, skip=["nonsense"])
    with pytest.raises(TypeError, match="restitution"):
        check_closure(GarzoDufty, restitution=0.7)
