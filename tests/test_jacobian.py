"""The assembled analytic IJacobian against directional and column-by-column differences of the residual.

Runs serially and under mpiexec -n 2 (the rank-boundary ghost columns are then exercised).
"""

import numpy as np
import pytest

from conftest import SCENE_38HZ
from granpetsc.config import scene_from_dict
from granpetsc.hydro.model import KineticRZModel


#: scene variants that exercise every term group and ghost rule of the analytic Jacobian: the
#: Garzó–Dufty closure (Dufour term, first-order cooling ζ_U, no derivatives(): differenced
#: closure), slip walls (even reflections), a vibrating Richman base (a flux depending on p_w)
VARIANTS = {
    "jenkins_richman": {},
    "garzo_dufty_slip_richman": {
        "closure": {"model": "garzo_dufty", "g0": "carnahan_starling_torquato"},
        "walls": {"base": {"model": "richman", "restitution": 0.9},
                  "side": {"model": "adiabatic", "slip": True},
                  "lid": {"model": "jenkins_louge", "restitution": 0.9}},
    },
}


def perturbed_model_state(grid_shape, variant="jenkins_richman"):
    d = {**SCENE_38HZ, "numerics": {**SCENE_38HZ["numerics"], "grid": list(grid_shape)},
         **VARIANTS[variant]}
    model = KineticRZModel(scene_from_dict(d))
    X = model.hydrostatic_state()
    g = model.grid
    R, Z = g.owned_coordinates()
    with X as a:
        x = a.reshape(g.ny, g.nx, 4)
        x[..., 1] += 0.05 * np.sin(3.0 * Z)
        x[..., 2] += 0.1 * np.sin(R) * np.cos(Z)
        x[..., 3] += 0.1 * np.cos(R + Z)
    return model, X


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("grid_shape", [(6, 10), (5, 12)])
def test_jacobian_matches_directional_difference(grid_shape, variant):
    model, X = perturbed_model_state(grid_shape, variant)
    g, disc = model.grid, model.disc
    Xdot = X.duplicate()
    Xdot.set(0.3)
    shift, t = 10.0, 0.1
    J = g.da.createMatrix()
    disc.ijacobian(None, t, X, Xdot, shift, J, J)
    R, Z = g.owned_coordinates()
    W = X.duplicate()
    with W as a:
        a.reshape(g.ny, g.nx, 4)[...] = np.cos(2 * R + Z)[..., None] * np.array([0.01, 0.1, 0.3, 0.2])
    JW = X.duplicate()
    J.mult(W, JW)
    F0, F1 = X.duplicate(), X.duplicate()
    disc.ifunction(None, t, X, Xdot, F0)
    h = 1e-6
    Y, Ydot = X.copy(), Xdot.copy()
    Y.axpy(h, W)
    Ydot.axpy(h * shift, W)
    disc.ifunction(None, t, Y, Ydot, F1)
    F1.axpy(-1.0, F0)
    F1.scale(1.0 / h)
    F1.axpy(-1.0, JW)
    assert F1.norm() / JW.norm() < 1e-5


@pytest.mark.serial_only
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_jacobian_equals_column_differences(variant):
    """Every entry of the assembled matrix against column-by-column differences (tiny grid)."""
    model, X = perturbed_model_state((4, 6), variant)
    disc = model.disc
    Xdot = X.duplicate()
    Xdot.set(0.3)
    shift, t = 7.0, 0.2
    J = model.grid.da.createMatrix()
    disc.ijacobian(None, t, X, Xdot, shift, J, J)
    dense = J.convert("dense").getDenseArray()
    n = X.getSize()
    F0 = disc.residual_arrays(t, X, model.grid.owned(Xdot)).ravel()
    h = 1e-7
    columns = np.empty((n, n))
    for k in range(n):
        Y, Ydot = X.copy(), Xdot.copy()
        with Y as a:
            a[k] += h
        with Ydot as a:
            a[k] += h * shift
        columns[:, k] = (disc.residual_arrays(t, Y, model.grid.owned(Ydot)).ravel() - F0) / h
    assert np.abs(dense - columns).max() < 1e-5 * np.abs(columns).max()
    assert np.array_equal(dense != 0, np.abs(columns) > 0) or np.all(
        np.abs(dense[(dense != 0) != (np.abs(columns) > 0)]) < 1e-6 * np.abs(columns).max())


def test_declared_closure_derivatives_equal_differenced_ones():
    """Jenkins–Richman's derivatives() enter the Jacobian; they agree with the core's own
    differencing of the closure (the path a closure without derivatives() takes)."""
    model, X = perturbed_model_state((4, 10))
    disc = model.disc
    P = model.grid.padded_patch(X).copy()
    disc.fill_boundaries(P)
    phi, theta = P[..., 0], P[..., 1]
    K, d_phi, d_theta = disc.linearised_coefficients(phi, theta)
    assert disc._declared_derivatives(phi, theta) is not None
    derivatives = type(disc.closure).derivatives
    try:
        type(disc.closure).derivatives = None
        K2, e_phi, e_theta = disc.linearised_coefficients(phi, theta)
    finally:
        type(disc.closure).derivatives = derivatives
    np.testing.assert_array_equal(K, K2)
    for a, b in ((d_phi, e_phi), (d_theta, e_theta)):
        scale = np.abs(b).max(axis=(0, 1))
        assert np.all(np.abs(a - b).max(axis=(0, 1)) <= 1e-5 * scale + 1e-300)


class DifferencedDerivatives:
    """A closure with ``derivatives()`` taken by central differences of another's coefficients
    (every key, the Dufour coefficient μ_φ and ζ_U included)."""

    KEYS = ("p", "eta", "lambda_b", "kappa", "zeta0", "mu_phi", "zeta_U")

    def __init__(self, closure):
        self.closure = closure

    def coefficients(self, phi, theta):
        return self.closure.coefficients(phi, theta)

    def derivatives(self, phi, theta):
        out = {}
        for name, (dphi, dtheta) in (("phi", (1e-7 * phi, 0.0)), ("theta", (0.0, 1e-7 * theta))):
            up = self.closure.coefficients(phi + dphi, theta + dtheta)
            down = self.closure.coefficients(phi - dphi, theta - dtheta)
            step = 2.0 * (dphi if name == "phi" else dtheta)
            for key in self.KEYS:
                out[f"d{key}_d{name}"] = (up[key] - down[key]) / step
        return out


def test_declared_dufour_and_first_order_derivatives_equal_differenced_ones():
    """A closure with the Dufour term (Garzó–Dufty) that declares derivatives: the product rule
    of the packed φμ_φ, in scaled units, and ζ_U agree with the core's own differencing."""
    model, X = perturbed_model_state((4, 10), "garzo_dufty_slip_richman")
    disc = model.disc
    assert disc.has_dufour and disc.has_first_order_cooling
    P = model.grid.padded_patch(X).copy()
    disc.fill_boundaries(P)
    phi, theta = P[..., 0], P[..., 1]
    K, e_phi, e_theta = disc.linearised_coefficients(phi, theta)
    disc.closure = DifferencedDerivatives(disc.closure)
    K2, d_phi, d_theta = disc.linearised_coefficients(phi, theta)
    np.testing.assert_array_equal(K, K2)
    for a, b in ((d_phi, e_phi), (d_theta, e_theta)):
        scale = np.abs(b).max(axis=(0, 1))
        assert np.all(np.abs(a - b).max(axis=(0, 1)) <= 1e-5 * scale + 1e-300)
