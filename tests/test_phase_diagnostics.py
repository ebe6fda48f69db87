"""Issue 11 §2: the figures' diagnostics — vorticity Ω* in result.h5, per-phase continuum height,
axis/wall T* ratio, radial cumulative T* gradient and peak |Ω*|, sound speed over the whole
column and over the continuum region, and profiles at chosen radii r* = r/d."""

import copy

import h5py
import numpy as np
import pytest

from conftest import SCENE_38HZ, shared_dir
from granpetsc.config import scene_from_dict
from granpetsc.diagnostics import profiles
from granpetsc.errors import InputError
from granpetsc.hydro.model import KineticRZModel


def test_profile_functions_on_closed_forms():
    r = (np.arange(8) + 0.5) * 0.5
    z = (np.arange(6) + 0.5) * 0.25
    T = 1.0 + np.outer(np.ones_like(z), r ** 2)          # T* = 1 + r*²: monotone in r
    rows = np.ones(len(z), bool)
    assert profiles.radial_cumulative_gradient(T, r, rows) == pytest.approx(r[-1] ** 2 - r[0] ** 2)
    assert profiles.axis_wall_ratio(T, rows) == pytest.approx((1 + r[0] ** 2) / (1 + r[-1] ** 2))
    np.testing.assert_allclose(profiles.at_radius(T, r, 1.1), 1 + np.interp(1.1, r, r ** 2))
    # solid-body-like field u = z, v = −r: Ω* = ½(∂u/∂z − ∂v/∂r) = 1 away from the edges
    dr, dz = 0.5, 0.25
    r_east = (np.arange(8) + 1.0) * dr
    z_north = (np.arange(6) + 1.0) * dz
    u_face = np.outer(z, np.ones(8))
    v_face = -np.outer(np.ones(6), r)
    del r_east, z_north
    omega = profiles.vorticity(u_face, v_face, dr, dz)
    np.testing.assert_allclose(omega[2:-2, 2:-2], 1.0)


def test_velocity_gradient_squared_on_closed_forms():
    """u = z·r, v = r² + z²: (∇u)² = z² + r² + (2r)² + (2z)² + z², exact for the staggered
    differences away from the edges (the centred ones of linear-in-the-stencil fields)."""
    dr, dz = 0.5, 0.25
    r = (np.arange(8) + 0.5) * dr
    z = (np.arange(6) + 0.5) * dz
    r_east, z_north = r + 0.5 * dr, z + 0.5 * dz
    u_face = np.outer(z, r_east)
    v_face = np.add.outer(z_north ** 2, r ** 2)
    got = profiles.velocity_gradient_squared(u_face, v_face, r, dr, dz)
    R, Z = np.meshgrid(r, z)
    want = Z ** 2 + R ** 2 + 4 * R ** 2 + 4 * Z ** 2 + Z ** 2
    # v's centred r-difference of r² is exact, the cell-centred v = z² + r² + dz²/4: dv/dz exact
    np.testing.assert_allclose(got[1:-1, 1:-1], want[1:-1, 1:-1], rtol=1e-12)


def test_continuum_height_is_the_top_of_the_highest_continuum_cell():
    z = np.arange(8) + 0.5
    T = np.full(8, 1.0)                       # limit √π/24 = 0.0739
    bed = np.array([0.30, 0.30, 0.20, 0.10, 0.05, 0.02, 0.01, 0.005])
    top = profiles.continuum_limit_height(z, bed, T)
    assert 3.5 < top < 4.5
    flight = bed.copy()
    flight[0] = 0.01                          # a dilute gap under a bed in flight
    assert profiles.continuum_limit_height(z, flight, T) == pytest.approx(top)
    assert profiles.continuum_limit_height(z, np.full(8, 0.3), T) == 8.0
    assert profiles.continuum_limit_height(z, np.full(8, 0.01), T) == 0.0


def test_smoke_run_reports_the_phase_figures(tmp_path):
    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"].update(grid=[4, 16], cycles=2, min_cycles=2)
    d["output"] = {"profiles_at_r_star": [0.0, 1.5]}
    model = KineticRZModel(scene_from_dict(d))
    out = shared_dir(tmp_path)
    summary = model.run(str(out))
    phases = summary["phases"]
    assert len(phases) == model.scene.numerics.output_phases
    for k, p in enumerate(phases):
        assert p["phase_rad"] == pytest.approx(2 * np.pi * k / len(phases))
        assert p["axis_wall_T_ratio"] > 0 and p["radial_cumulative_T_gradient"] >= 0
        assert p["vorticity_star_peak"] >= 0
    assert summary["sound_speed_star_mean_column"] > 0
    from mpi4py import MPI

    MPI.COMM_WORLD.barrier()                # rank 0 writes result.h5 after the summary
    with h5py.File(out / "result.h5", "r") as h5:
        T = h5["cycle_average/T_star"][...]
        r = h5["grid/r"][...] / model.scales.length
        assert "vorticity_star" in h5["phase_00"]
        grad_u_sq = h5["cycle_average/velocity_gradient_sq_star"][...]
        phase_mean = np.mean([profiles.velocity_gradient_squared(
            h5[f"{k}/u_face"][...] / model.scales.velocity,
            h5[f"{k}/v_face"][...] / model.scales.velocity, r, model.grid.dr, model.grid.dz)
            for k in h5 if k.startswith("phase_")], axis=0)
    assert np.max(grad_u_sq) > 0
    np.testing.assert_allclose(grad_u_sq, phase_mean, rtol=1e-10)
    np.testing.assert_allclose(summary["profiles"]["velocity_gradient_sq_star"],
                               profiles.radial_average(grad_u_sq, r), rtol=1e-10)
    got = {p["r_star"]: p for p in summary["profiles_at_r_star"]}
    np.testing.assert_allclose(got[1.5]["T_star"], [np.interp(1.5, r, row) for row in T])
    np.testing.assert_allclose(got[0.0]["T_star"], T[:, 0])


def test_radius_outside_the_cell_is_refused():
    d = copy.deepcopy(SCENE_38HZ)
    d["output"] = {"profiles_at_r_star": [50.0]}
    with pytest.raises(InputError) as err:
        scene_from_dict(d)
    assert err.value.key == "output.profiles_at_r_star"
