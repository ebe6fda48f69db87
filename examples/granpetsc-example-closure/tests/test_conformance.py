"""The example closure against granpetsc's conformance kit (fixture from granpetsc's pytest plugin)."""

import math

import numpy as np
import pytest

from granpetsc_example_closure import DiluteBoltzmann


def test_passes_conformance_kit(closure_conformance):
    report = closure_conformance(DiluteBoltzmann)
    assert "derivatives" in report.passed  # this closure declares its derivatives
    closure_conformance(DiluteBoltzmann, diameter=2.04e-3, particle_density=2600.0)


def test_dilute_values():
    c = DiluteBoltzmann(restitution=0.7, diameter=5e-3, particle_density=2500.0)
    k = c.coefficients(np.array([1e-3, 0.1]), 0.4)
    eta0 = 5 * math.sqrt(math.pi) / 96 * 2500.0 * 5e-3 * math.sqrt(0.4)
    np.testing.assert_allclose(k["eta"], eta0, rtol=1e-14)
    np.testing.assert_allclose(k["kappa"], 3.75 * eta0, rtol=1e-14)
    np.testing.assert_allclose(k["p"], 2500.0 * np.array([1e-3, 0.1]) * 0.4, rtol=1e-14)
    # Haff: ζ0 = 8(1 − e²)φ√θ/(d√π), Jenkins–Richman's with χ = 1
    np.testing.assert_allclose(k["zeta0"], 8 * 0.51 * np.array([1e-3, 0.1]) * math.sqrt(0.4)
                               / (5e-3 * math.sqrt(math.pi)), rtol=1e-13)


def test_registered_entry_point():
    from importlib.metadata import entry_points

    eps = {ep.name: ep.value for ep in entry_points(group="granpetsc.closures")}
    assert eps.get("example_dilute") == "granpetsc_example_closure.dilute:DiluteBoltzmann"


@pytest.mark.parametrize("bad", [{"restitution": 1.5}, {"diameter": 0.0}, {"particle_density": "x"}])
def test_rejects_unphysical_parameters(bad):
    args = {"restitution": 0.7, "diameter": 5e-3, "particle_density": 2500.0, **bad}
    with pytest.raises(ValueError):
        DiluteBoltzmann(**args)
