"""Issue 9 item 4: φ stays non-negative. The mass fluxes cannot empty a cell below zero (donor-
capped face values) and Newton's iterates are kept at φ ≥ 0, θ > 0 without changing the grain
count (serial and on 2 ranks)."""

import copy

import numpy as np
import pytest

from conftest import SCENE_38HZ
from granpetsc.config import scene_from_dict
from granpetsc.grid import PHI, THETA, V
from granpetsc.hydro import stencil
from granpetsc.hydro.model import KineticRZModel


def test_donor_capped_face_value():
    cap = stencil.donor_capped
    assert cap(0.30, 0.20, 1.0) == pytest.approx(0.25)      # smooth: central, either direction
    assert cap(0.30, 0.20, -1.0) == pytest.approx(0.25)
    assert cap(0.40, 0.01, -1.0) == pytest.approx(0.02)      # leaving a dilute cell: 2φ_donor
    assert cap(0.40, 0.01, 1.0) == pytest.approx(0.205)      # leaving the dense one: central
    assert cap(0.40, 0.0, -1.0) == 0.0                       # an empty cell loses nothing
    assert cap(0.40, -1e-9, -1.0) == 0.0 and cap(-1e-9, -1e-9, 1.0) == 0.0
    assert np.isnan(cap(np.nan, 0.1, 1.0))


def _model(grid=(4, 16)):
    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"]["grid"] = list(grid)
    return KineticRZModel(scene_from_dict(d))


def test_empty_cell_only_receives():
    """A cell with φ = 0 under a falling dense layer: its mass balance gives ∂φ/∂t ≥ 0, where
    central face values made it lose the dense neighbour's φ·v."""
    model = _model()
    X = model.hydrostatic_state()
    g = model.grid
    with X as a:
        x = a.reshape(g.ny, g.nx, 4)
        x[...] = 0.0
        x[..., THETA] = 1.0
        x[..., PHI] = np.where(np.arange(g.ys, g.ye)[:, None] < g.nz // 2, 0.4, 0.0)
        x[..., V] = -0.5          # everything falls: the empty cells' fluxes point out of them
    T = model.disc.terms(0.0, X)
    empty = T["phi"] == 0.0
    assert np.all(-T["mass"][empty] >= -1e-15)


def test_positive_step_keeps_phi_theta_and_the_grain_count():
    model = _model()
    disc, g = model.disc, model.grid
    X = model.hydrostatic_state()
    Y = X.duplicate()
    rng = np.random.default_rng(7 + g.comm.getRank())
    with Y as b:
        y = b.reshape(g.ny, g.nx, 4)
        y[...] = rng.normal(0.0, 0.3, y.shape)          # overshoots of φ and θ in many cells
    x = g.owned(X).copy()
    new_before = x - g.owned(Y)
    assert (new_before[..., PHI] < 0).any() or g.comm.getSize() > 1
    volume = g.cell_volumes()

    def solid(arr):
        return g.sum(float(np.sum(arr[..., PHI] * volume)))

    disc.positive_step(X, Y)
    new = x - g.owned(Y)
    assert np.all(new[..., PHI] >= 0.0)
    assert np.all(new[..., THETA] >= 0.1 * x[..., THETA] * (1 - 1e-15))
    assert solid(new) == pytest.approx(solid(new_before), rel=1e-13)
    np.testing.assert_array_equal(new[..., V], new_before[..., V])


@pytest.mark.serial_only
def test_dilute_high_frequency_bed_stays_positive(tmp_path):
    """Issue 9's reproducer: highfreq_11khz_steady.yaml with 60 grains and a 0.17575 m/s base
    ended with the radially averaged φ at −0.011 (exit 0), later stalled (exit 3). Now it reaches
    its steady state with φ ≥ 0 everywhere and no negative-value warning (here on a 4 × 20 grid
    to keep the test short; the scene's 7 × 40 grid also ended positive when measured)."""
    import h5py

    from conftest import ROOT
    from granpetsc.config import load_scene

    scene = load_scene(ROOT / "configs" / "highfreq_11khz_steady.yaml",
                       ["grains.count=60", "walls.base.rms_velocity=0.17575",
                        "numerics.grid=[4,20]"])
    summary = KineticRZModel(scene).run(str(tmp_path))
    assert summary["status"] == "steady"
    assert min(summary["profiles"]["phi"]) >= 0.0
    assert not [w for w in summary["warnings"] if "negative" in w]
    with h5py.File(tmp_path / "result.h5", "r") as h5:
        assert h5["final/phi"][...].min() >= 0.0 and h5["final/T_star"][...].min() > 0.0
