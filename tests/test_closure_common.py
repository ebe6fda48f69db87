"""What every built-in kinetic closure must do alike: vectorise and reject bad parameters by name."""

import numpy as np
import pytest

from granpetsc.errors import ParameterError
from granpetsc_closures.garzo_dufty import GarzoDufty
from granpetsc_closures.jenkins_richman import JenkinsRichman

D = 5e-3  # m
RHO_P = 2500.0  # kg/m^3
CLOSURES = [JenkinsRichman, GarzoDufty]


@pytest.mark.parametrize("closure", CLOSURES)
@pytest.mark.parametrize(
    "phi_shape, theta_shape",
    [((), ()), ((7,), (7,)), ((3, 4), (3, 4)), ((2, 3, 4), ()), ((5, 1), (1, 6))],
)
def test_vectorisation(closure, phi_shape, theta_shape):
    rng = np.random.default_rng(3)
    phi = rng.uniform(0.01, 0.6, phi_shape)
    theta = rng.uniform(0.01, 2.0, theta_shape)
    c = closure(0.7, D, RHO_P)
    k = c.coefficients(phi, theta)
    shape = np.broadcast_shapes(np.shape(phi), np.shape(theta))
    assert set(k) >= {"p", "eta", "lambda_b", "kappa", "mu_phi", "zeta0", "zeta_U", "chi"}
    for name, arr in k.items():
        assert isinstance(arr, np.ndarray) and arr.shape == shape, name
        assert np.all(np.isfinite(arr)), name
    # element-wise equals scalar evaluation
    pb, tb = np.broadcast_arrays(phi, theta)
    for idx in [tuple(0 for _ in shape), tuple(s - 1 for s in shape)]:
        ks = c.coefficients(float(pb[idx]), float(tb[idx]))
        for name in k:
            assert k[name][idx] == pytest.approx(float(ks[name]), rel=1e-14), name


@pytest.mark.parametrize("closure", CLOSURES)
@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"restitution": 0.0}, "restitution"),
        ({"restitution": 1.2}, "restitution"),
        ({"restitution": -0.5}, "restitution"),
        ({"restitution": "x"}, "restitution"),
        ({"restitution": True}, "restitution"),
        ({"diameter": 0.0}, "diameter"),
        ({"diameter": -1e-3}, "diameter"),
        ({"diameter": float("nan")}, "diameter"),
        ({"diameter": float("inf")}, "diameter"),
        ({"particle_density": 0.0}, "particle_density"),
        ({"particle_density": -1.0}, "particle_density"),
        ({"g0": "percus_yevick"}, "g0"),
    ],
)
def test_parameter_errors(closure, kwargs, key):
    args = {"restitution": 0.7, "diameter": D, "particle_density": RHO_P}
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        closure(**args)
    assert info.value.name == key
    assert str(info.value)
