"""DEM velocity distributions in r–z regions (issue 11 §6, thesis Figs. 5.5, 6.4–6.5).

The compiled accumulator against numpy, the Gaussian fit against sampled Maxwellians, the scene
section's errors, a smoke run's result.h5/summary.json, a restart that continues the histograms,
and the same counts on 1 and 2 ranks (serially and under ``mpiexec -n 2``).
"""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError
from granpetsc_dem import kernels as K
from granpetsc_dem import vdist
from granpetsc_dem.model import DEMModel, initial_state
from granpetsc_dem.scene import DEM_CONTACTS
from granpetsc_dem.system import DEMSystem, make_params
from granpetsc_forcing.sine import SineForcing

D, M, R = 2.3e-3, 6.47e-6, 7e-3
BOXES = np.array([[0.0, R, 0.0, 3 * D], [2e-3, 5e-3, 1e-3, 8e-3]])


def _numpy_histograms(pos, vel, vb, frame, boxes, lo, width, nbins):
    """(nreg, 3, nbins + 2) counts and (nreg, 3, 4) power sums by np.histogram."""
    c = vdist.components(vel, pos, vb * frame)
    r = np.hypot(pos[:, 0], pos[:, 1])
    edges = np.concatenate([[-np.inf], lo + width * np.arange(nbins + 1), [np.inf]])
    hist = np.zeros((len(boxes), 3, nbins + 2))
    mom = np.zeros((len(boxes), 3, 4))
    for g, (r0, r1, z0, z1) in enumerate(boxes):
        inside = (r >= r0) & (r < r1) & (pos[:, 2] >= z0) & (pos[:, 2] < z1)
        for k in range(3):
            v = c[inside, k]
            hist[g, k] = np.histogram(v, edges)[0]
            mom[g, k] = [np.sum(v**p) for p in (1, 2, 3, 4)]
    return hist, mom


@pytest.mark.parametrize("frame", [0.0, 1.0])
def test_accumulator_matches_numpy(frame):
    rng = np.random.default_rng(3)
    n, nbins, lo, width = 4000, 30, -0.6, 0.04
    pos = np.column_stack([rng.uniform(-R, R, n), rng.uniform(-R, R, n), rng.uniform(0, 1e-2, n)])
    vel = rng.normal(0.0, 0.2, (n, 3))
    vb = 0.3
    period, nphase, dt = 1.0, 4, 0.01
    windows = np.array([[0.10, 0.30], [0.25, 0.35]])        # overlapping on purpose
    hist = np.zeros((2, nphase + 2 + 1, 3, nbins + 2))
    mom = np.zeros(hist.shape[:3] + (4,))
    k = 27                                                  # t = 0.27: phase 1, both windows
    K.sample_velocities(pos, vel, n, 0.0, vb, k, dt, period, nphase, BOXES, windows, lo, width,
                        frame, hist, mom)
    want_h, want_m = _numpy_histograms(pos, vel, vb, frame, BOXES, lo, width, nbins)
    assert want_h[:, :, [0, -1]].sum() > 0                  # the test exercises both overflows
    for slot in (1, nphase, nphase + 1, nphase + 2):
        np.testing.assert_array_equal(hist[:, slot], want_h)
        np.testing.assert_allclose(mom[:, slot], want_m, rtol=1e-12, atol=1e-15)
    for slot in (0, 2, 3):
        assert not hist[:, slot].any()
    k = 50                                                  # t = 0.5: phase 2, no window
    K.sample_velocities(pos, vel, n, 0.0, vb, k, dt, period, nphase, BOXES, windows, lo, width,
                        frame, hist, mom)
    np.testing.assert_array_equal(hist[:, 2], want_h)
    np.testing.assert_array_equal(hist[:, nphase], want_h)
    np.testing.assert_array_equal(hist[:, -1], 2 * want_h)


def test_moments_of_power_sums():
    rng = np.random.default_rng(5)
    v = rng.gamma(3.0, 0.1, 50_000) - 0.2
    hist = np.array([[v.size - 3, 3]], float)
    mom = np.array([[np.sum(v**p) for p in (1, 2, 3, 4)]])
    n, mean, var, skew, kurt = vdist.moments(hist, mom)
    from scipy import stats

    assert n[0] == v.size
    assert mean[0] == pytest.approx(v.mean(), rel=1e-10)
    assert var[0] == pytest.approx(v.var(), rel=1e-9)
    assert skew[0] == pytest.approx(stats.skew(v), rel=1e-7)
    assert kurt[0] == pytest.approx(stats.kurtosis(v), rel=1e-7)


def test_gaussian_fit_recovers_sigma_within_its_error():
    """Maxwellian samples (σ = 0.2 m/s): σ_fit within 3 σ_error, and σ_error is the real scatter."""
    sigma, n, nbins = 0.2, 20_000, 60
    edges = np.linspace(-5 * sigma, 5 * sigma, nbins + 1)
    fits = []
    for seed in range(20):
        v = np.random.default_rng(seed).normal(0.03, sigma, n)
        counts, _ = np.histogram(v, edges)
        fits.append(vdist.gaussian_fit(edges, counts, n))
    est = np.array([f["sigma"] for f in fits])
    err = np.array([f["sigma_error"] for f in fits])
    assert np.all(np.abs(est - sigma) < 3 * err)
    assert 0.5 < est.std() / err.mean() < 2.0             # the quoted error is the scatter
    assert abs(est.mean() - sigma) < 3 * est.std() / np.sqrt(len(est))   # no bias (bin averaging)
    assert fits[0]["amplitude"] == pytest.approx(1.0, abs=0.02)
    assert fits[0]["mean"] == pytest.approx(0.03, abs=0.01)


SCENE = {
    "model": "dem",
    "grains": {"count": 20, "diameter": D, "mass": M, "restitution": 0.66},
    "cell": {"radius": R, "height": "20d"},
    "walls": {"base": {"model": "jenkins_louge", "restitution": 0.70},
              "side": {"model": "jenkins_louge", "restitution": 0.74}},
    "forcing": {"model": "sine", "frequency": 11110.0, "velocity": 0.37},
    "numerics": {"grid": [4, 10], "output_phases": 4},
    "dem": {"dt": 1e-6, "warmup": 1e-3, "duration": 2e-3, "sample_interval": 1e-5,
            "velocity_distributions": {"regions": {"low": {"r": [0, "7mm"], "z": [0, "3d"]},
                                                   "ring": {"r": ["1mm", "5mm"], "z": ["1d", "4d"]}},
                                       "bins": 40, "phases": {"early": [0, 3e-5]}}},
}


def _scene(**vd):
    d = json.loads(json.dumps(SCENE))
    d["dem"]["velocity_distributions"].update(vd)
    return d


def test_section_round_trip_and_lengths():
    scene = scene_from_dict(_scene())
    spec = scene.section("dem").velocity_distributions
    assert spec.regions["low"].z == (0.0, pytest.approx(3 * D))
    assert spec.regions["ring"].r == (pytest.approx(1e-3), pytest.approx(5e-3))
    assert spec.frame == "lab" and spec.bins == 40 and spec.range is None
    d = scene.to_dict()
    assert scene_from_dict(d).to_dict() == d


@pytest.mark.parametrize("change, key", [
    ({"regions": {}}, "dem.velocity_distributions.regions"),
    ({"regions": {"a": {"r": [0, R]}}}, "dem.velocity_distributions.regions.a.z"),
    ({"regions": {"a": {"r": [0, R], "z": ["4d", "2d"]}}}, "dem.velocity_distributions.regions.a.z"),
    ({"regions": {"a/b": {"r": [0, R], "z": [0, "2d"]}}}, "dem.velocity_distributions.regions"),
    ({"bins": 2}, "dem.velocity_distributions.bins"),
    ({"frame": "moving"}, "dem.velocity_distributions.frame"),
    ({"range": -1.0}, "dem.velocity_distributions.range"),
    ({"phases": {"all": [0, 1e-5]}}, "dem.velocity_distributions.phases"),
    ({"phases": {"phase_01": [0, 1e-5]}}, "dem.velocity_distributions.phases.phase_01"),
    ({"phases": {"TR1": [0.0, 1.0]}}, "dem.velocity_distributions.phases.TR1"),   # > period
    ({"regions": {"a": {"r": [0, R], "z": ["25d", "30d"]}}}, "dem.velocity_distributions.regions.a"),
    ({"width": 3}, "dem.velocity_distributions.width"),
])
def test_section_errors_name_the_key(change, key):
    with pytest.raises(InputError) as err:
        DEMModel.validate(scene_from_dict(_scene(**change)))
    assert err.value.key == key


def _shared_dir(tmp_path_factory, name):
    comm = MPI.COMM_WORLD
    root = Path(comm.bcast(str(tmp_path_factory.mktemp(name)) if comm.rank == 0 else None))
    return comm, root


def _run(comm, root, name, d):
    if comm.rank == 0:
        (root / name).mkdir()
    comm.Barrier()
    summary = DEMModel(scene_from_dict(d), comm).run(str(root / name))
    comm.Barrier()
    return summary


def test_smoke_run_writes_groups_and_keys(tmp_path_factory):
    comm, root = _shared_dir(tmp_path_factory, "vdsmoke")
    summary = _run(comm, root, "run", _scene())
    vd = summary["velocity_distributions"]
    assert vd["frame"] == "lab" and vd["bins"] == 40 and vd["half_range_m_s"] > 0.37
    slots = ["phase_00", "phase_01", "phase_02", "phase_03", "early", "all"]
    low = vd["regions"]["low"]
    assert list(low["slots"]) == slots
    entry = low["slots"]["all"]
    assert entry["samples"] > 0 and entry["theta_fields"] > 0
    for comp in vdist.COMPONENTS:
        e = entry[comp]
        for key in ("mean", "variance", "sigma_fit", "kurtosis_excess", "samples",
                    "sigma2_over_theta", "sigma2_over_theta_region"):
            assert e[key] is not None, (comp, key)
        assert e["samples"] == entry["samples"]
    # phases partition the samples; the window is within them
    assert sum(low["slots"][s]["samples"] for s in slots[:4]) == entry["samples"]
    assert 0 < low["slots"]["early"]["samples"] < entry["samples"]
    if comm.rank != 0:
        return
    with h5py.File(root / "run" / "result.h5", "r") as h5:
        g = h5["velocity_distributions/low/all"]
        counts, pdf, edges = g["counts"][...], g["pdf"][...], g["edges"][...]
        assert counts.shape == (3, 40) and g["fit_pdf"].shape == (3, 40) and edges.shape == (3, 41)
        inside = counts.sum(axis=1)
        assert np.all(inside + g["outside"][...].sum(axis=1) == entry["samples"])
        np.testing.assert_allclose(np.sum(pdf * np.diff(edges), axis=1), inside / entry["samples"])
        # edges are of the fluctuation: the mean of c over the histogram is ~0
        centres = 0.5 * (edges[:, 1:] + edges[:, :-1])
        assert np.all(np.abs(np.sum(centres * counts, 1) / inside) < np.diff(edges)[:, 0])
        assert g.attrs["v_z.sigma_fit"] == pytest.approx(entry["v_z"]["sigma_fit"])
        assert set(h5["velocity_distributions"]) == {"low", "ring"}


def test_restart_continues_the_histograms(tmp_path_factory):
    """A 2 ms run equals a 1 ms run restarted from its checkpoint for 1 ms more."""
    comm, root = _shared_dir(tmp_path_factory, "vdrestart")
    d = _scene()
    out = {"long": _run(comm, root, "long", d)}
    d["dem"]["duration"] = 1e-3
    _run(comm, root, "short", d)
    d["dem"].update(duration=2e-3, restart=str(root / "short" / "checkpoint.h5"))
    out["restarted"] = _run(comm, root, "restarted", d)
    with h5py.File(root / "long" / "checkpoint.h5", "r") as a, \
            h5py.File(root / "restarted" / "checkpoint.h5", "r") as b:
        np.testing.assert_array_equal(b["vd_hist"][()], a["vd_hist"][()])
        np.testing.assert_allclose(b["vd_mom"][()], a["vd_mom"][()], rtol=1e-12, atol=1e-15)
    assert out["restarted"]["velocity_distributions"] == out["long"]["velocity_distributions"]
    d["dem"]["velocity_distributions"]["bins"] = 30
    with pytest.raises(InputError) as err:
        _run(comm, root, "wrong_bins", d)
    assert err.value.key == "dem.restart"


def _decomposed(comm, nsteps=6000):
    P = make_params(diameter=D, mass=M, contacts=DEM_CONTACTS, cell_radius=R, lid_height=30e-3,
                    skin=0.1 * D)
    s = DEMSystem(P, SineForcing(frequency=11110.0, velocity=0.37), comm, bins=(10, 4), nphase=4,
                  decompose=True)
    s.set_state(*initial_state(40, D, R, 30e-3, seed=7, sigma=1.0))
    s.set_velocity_histograms(BOXES, [[0.1, 0.4]], -3.0, 0.1, True, 60)
    s.start_sampling(nsteps, 50)
    s.advance(nsteps, sampling=True)
    return s


def test_same_counts_on_one_and_two_ranks():
    """Decomposed over COMM_WORLD (2 slabs under mpiexec -n 2) = serial, as the fields in
    test_dem_parallel: counts exactly, power sums to rounding."""
    h1, m1 = _decomposed(MPI.COMM_SELF).reduced_velocities()
    par = _decomposed(MPI.COMM_WORLD)
    assert par.decomposed == (MPI.COMM_WORLD.size > 1)
    h2, m2 = par.reduced_velocities()
    assert h1[:, -1].sum() > 0
    np.testing.assert_array_equal(h2, h1)
    np.testing.assert_allclose(m2, m1, rtol=1e-12, atol=1e-15)


@pytest.mark.serial_only
def test_plot_velocity_distributions(tmp_path):
    from granpetsc.plot import figures

    DEMModel(scene_from_dict(_scene()), MPI.COMM_SELF).run(str(tmp_path))
    path = figures.velocity_distributions(tmp_path)
    assert path.name == "plot_velocity_distributions.png" and path.stat().st_size > 10_000
    (tmp_path / "result.h5").unlink()
    DEMModel(scene_from_dict({**SCENE, "dem": {k: v for k, v in SCENE["dem"].items()
                                              if k != "velocity_distributions"}}),
             MPI.COMM_SELF).run(str(tmp_path))
    with pytest.raises(InputError, match="no velocity distributions"):
        figures.velocity_distributions(tmp_path)


def test_region_of_one_bin_matches_the_coarse_grained_fields(tmp_path):
    """In the base frame a region that is exactly one r–z bin of numerics.grid sees the bin's
    grains: its v_z variance is the field θ_z and its mean variance the field θ (two independent
    accumulators, measure.fields and the histogram power sums)."""
    d = _scene(frame="base", regions={"bin": {"r": [0.75 * R, R], "z": [0, "2d"]}})  # grid [4, 10]
    summary = DEMModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path))
    for slot in ("all", "phase_02"):
        e = summary["velocity_distributions"]["regions"]["bin"]["slots"][slot]
        assert e["samples"] > 40
        assert e["v_z"]["variance"] == pytest.approx(e["theta_z_fields"], rel=1e-9)
        assert e["theta_region"] == pytest.approx(e["theta_fields"], rel=1e-9)
        assert e["v_z"]["variance_over_theta"] * e["theta_fields"] == pytest.approx(
            e["v_z"]["variance"], rel=1e-12)
