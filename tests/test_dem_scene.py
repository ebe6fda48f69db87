"""DEM scene section, CLI (dem-restitution, run) and output conventions (issue 4)."""

import json
import math
import subprocess

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from granpetsc.config import scene_from_dict
from granpetsc_dem.scene import Dem
from granpetsc.errors import InputError

DEM_SCENE = {
    "model": "dem",
    "grains": {"count": 20, "diameter": 2.3e-3, "mass": 6.47e-6, "restitution": 0.66},
    "cell": {"radius": 7e-3, "height": "20d"},
    "walls": {"base": {"model": "jenkins_louge", "restitution": 0.70},
              "side": {"model": "jenkins_louge", "restitution": 0.74}},
    "forcing": {"model": "sine", "frequency": 11110.0, "velocity": 0.37},
    "numerics": {"grid": [4, 10], "output_phases": 4},
    "dem": {"dt": 1e-6, "warmup": 3e-3, "duration": 1e-3, "sample_interval": 1e-5},
}


def dem_scene(**dem):
    d = json.loads(json.dumps(DEM_SCENE))
    d["dem"].update(dem)
    return d


def test_dem_section_defaults_and_round_trip():
    scene = scene_from_dict(dem_scene())
    assert scene.model == "dem"
    assert scene.section("dem").grain_base.k == 1.47e7 and scene.section("dem").grain_base.gamma == 58.0
    assert scene.section("dem").skin == pytest.approx(0.2 * 2.3e-3)
    assert scene.section("dem").tension is True
    d = scene.to_dict()
    assert scene_from_dict(d).to_dict() == d


def test_scene_without_dem_section_has_none(scene_dict):
    scene = scene_from_dict(scene_dict)
    assert scene.section("dem") is None
    assert "dem" not in scene.to_dict()


@pytest.mark.parametrize(
    "dem, key",
    [
        ({"grain_base": {"k": -1.0}}, "dem.grain_base.k"),
        ({"grain_wall": {"k": 1e7, "stiffness": 3}}, "dem.grain_wall.stiffness"),
        ({"grain_grain": {"gamma": -2}}, "dem.grain_grain.gamma"),
        ({"sample_interval": 1e-9}, "dem.sample_interval"),
        ({"tension": "yes"}, "dem.tension"),
        ({"skin": "-1d"}, "dem.skin"),
        ({"timestep": 1e-7}, "dem.timestep"),
    ],
)
def test_dem_section_errors_name_the_key(dem, key):
    with pytest.raises(InputError) as err:
        scene_from_dict(dem_scene(**dem))
    assert err.value.key == key


def test_skin_accepts_diameters():
    assert scene_from_dict(dem_scene(skin="0.1d")).section("dem").skin == pytest.approx(2.3e-4)
    assert Dem().to_dict()["grain_grain"] == {"k": 5.6e6, "gamma": 25.0}


def test_model_run_summary_and_result_conventions(tmp_path_factory):
    """Summary keys and result.h5 layout as the continuum model's (DESIGN §11), 1 or 2 ranks."""
    from granpetsc_dem.model import DEMModel

    comm = MPI.COMM_WORLD
    out = comm.bcast(str(tmp_path_factory.mktemp("demrun")) if comm.rank == 0 else None)
    summary = DEMModel(scene_from_dict(dem_scene()), comm).run(out)
    for key in ("status", "grains", "profiles", "base", "cycles_run", "periodic_state",
                "energy_budget", "kinetic_energy", "sound_speed_star_mean"):
        assert key in summary
    assert summary["grains"] == {"initial": 20, "final": 20, "relative_drift": 0.0,
                                 "ids_conserved": True}
    prof = summary["profiles"]
    assert len(prof["z_star"]) == len(prof["T_star"]) == len(prof["phi"]) == 10
    assert prof["z_star"][0] == pytest.approx(1.0)  # H = 20d in 10 rows
    # 4 ms from rest is a transient: the heat flux may have either sign, but the base's damped
    # contacts always take more work than they pass on to the grains
    assert summary["base"]["base_work_flux"] > max(summary["base"]["heat_flux"], 0.0)
    assert summary["kinetic_energy"]["drive"][0]["frequency_hz"] == pytest.approx(11110.0)
    assert summary["dem"]["restitution_base_at_peak_velocity"] == pytest.approx(0.75, abs=0.05)
    comm.Barrier()
    if comm.rank == 0:
        with h5py.File(f"{out}/result.h5", "r") as f:
            assert f["cycle_average/phi"].shape == (10, 4)
            assert {"phase_00", "phase_03", "grid", "timeseries"} <= set(f)
            assert f["timeseries/kinetic_energy"].shape == (100,)
            # φ integrates back to the grains in the bins
            r_e, z_e = f["grid/r_edges"][()], f["grid/z_edges"][()]
            vol = (z_e[1:] - z_e[:-1])[:, None] * math.pi * (r_e[1:] ** 2 - r_e[:-1] ** 2)[None, :]
            grains = (f["cycle_average/phi"][()] * vol).sum() / (math.pi * 2.3e-3**3 / 6)
            assert 0 < grains <= 20 + 1e-9


def test_modulated_drive_phases_over_the_modulation_and_lags_at_both_lines(tmp_path_factory):
    """An amplitude-modulated base (thesis ch. 6) drives the DEM through the same forcing
    contract: phases span the modulation cycle and the KE lag is reported at f_m and f_c."""
    from granpetsc_dem.model import DEMModel

    comm = MPI.COMM_WORLD
    out = comm.bcast(str(tmp_path_factory.mktemp("demam")) if comm.rank == 0 else None)
    d = dem_scene()
    d["forcing"] = {"model": "square_am", "frequency": 11110.0, "modulation_frequency": 1000.0,
                    "duty": 0.4, "velocity": 0.37}
    summary = DEMModel(scene_from_dict(d), comm).run(out)
    assert summary["drive"]["period_s"] == pytest.approx(1e-3)
    lines = summary["kinetic_energy"]["drive"]
    assert [round(x["frequency_hz"]) for x in lines] == [1000, 11110]
    assert [x["reference"] for x in lines] == ["base_velocity_squared", "base_position"]
    assert all(0 <= x["phase_from_onset_rad"] < 2 * math.pi for x in lines)


@pytest.mark.serial_only
def test_cli_dem_restitution(granpetsc_exe, tmp_path):
    from conftest import write_scene

    path = write_scene(tmp_path, dem_scene())
    proc = subprocess.run([str(granpetsc_exe), "dem-restitution", str(path), "--contact", "grain-base",
                           "--speed", "0.74", "--json", "--set", "dem.dt=1e-7"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["e"] == pytest.approx(0.6943, abs=2e-4)
    assert got["contact_time_s"] == pytest.approx(40.75e-6, rel=1e-3)
    text = subprocess.run([str(granpetsc_exe), "dem-restitution", str(path), "--contact", "grain-wall",
                           "--speed", "0.5"], capture_output=True, text=True, timeout=120)
    assert text.returncode == 0 and "e = 0.7" in text.stdout
    bad = subprocess.run([str(granpetsc_exe), "dem-restitution", str(path), "--contact", "grain-sky",
                          "--speed", "0.5"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2


@pytest.mark.serial_only
def test_cli_run_smoke_scene(granpetsc_exe, tmp_path):
    proc = subprocess.run([str(granpetsc_exe), "run", "configs/dem_smoke.yaml", "-o", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["model"] == "dem" and summary["status"] == "end_time"
    assert {"result.h5", "result.xdmf", "checkpoint.h5", "scene.yaml", "summary.json"} <= {
        p.name for p in tmp_path.iterdir()}
    check = subprocess.run([str(granpetsc_exe), "check", "configs/dem_highfreq_11khz.yaml"],
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stderr


@pytest.mark.serial_only
def test_11khz_scene_profiles_equal_on_1_2_4_ranks(tmp_path):
    """configs/dem_highfreq_11khz.yaml (shortened) through the CLI: the same coarse-grained
    profiles and base heat flux on 1, 2 and 4 ranks (empty upper bins are null in summary.json)."""
    from conftest import ROOT, run_granpetsc

    short = ("--set", "dem.warmup=0.002", "--set", "dem.duration=0.004")
    runs = {n: run_granpetsc(ROOT / "configs" / "dem_highfreq_11khz.yaml", tmp_path / f"n{n}",
                             ranks=n, extra=short) for n in (1, 2, 4)}
    ref = runs[1]
    assert ref["grains"]["final"] == ref["grains"]["initial"] == 40
    for n in (2, 4):
        s = runs[n]
        assert s["ranks"] == n
        for key in ("T_star", "phi"):
            got, want = (np.array(r["profiles"][key], dtype=float) for r in (s, ref))
            assert np.isfinite(want[:3]).all()
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-14)
        assert s["base"]["heat_flux"] == pytest.approx(ref["base"]["heat_flux"], rel=1e-10)


def test_cycle_sums_average_the_phase_temperatures():
    """The cycle-average θ is Σ_p n_p θ_p / Σ n_p, not the pooled variance, which counts the
    mean velocity's swing over the cycle (here ±0.3 m/s in v_z) as temperature."""
    from granpetsc_dem import measure

    rng = np.random.default_rng(3)
    bins = np.zeros((3, 1, 1, 6))
    samples = []
    for p, (mean, sigma, n) in enumerate([(0.3, 0.1, 4000), (-0.3, 0.2, 6000)]):
        c = rng.normal(0.0, sigma, (n, 3))
        c[:, 2] += mean
        samples.append(c)
        for q in (p, 2):
            bins[q, 0, 0] += [n, *c.sum(axis=0), (c**2).sum(), (c[:, 2] ** 2).sum()]
    geometry = (np.ones((1, 1)), 1.0, 1.0, 1.0)

    def theta(c):
        return np.sum(c.var(axis=0)) / 3.0

    expected = (4000 * theta(samples[0]) + 6000 * theta(samples[1])) / 10000
    got = measure.fields(measure.cycle_sums(bins), 10000, *geometry)
    assert got["theta"][0, 0] == pytest.approx(expected, rel=1e-12)
    assert got["theta_z"][0, 0] == pytest.approx(
        (4000 * samples[0][:, 2].var() + 6000 * samples[1][:, 2].var()) / 10000, rel=1e-12)
    assert got["v"][0, 0] == pytest.approx(np.concatenate(samples)[:, 2].mean(), rel=1e-12)
    pooled = measure.fields(bins[-1], 10000, *geometry)["theta"][0, 0]
    assert pooled == pytest.approx(theta(np.concatenate(samples)), rel=1e-12)
    assert pooled - expected > 0.02  # ≈ 0.3² · 0.96 / 3
    partial = bins.copy()
    partial[0] = 0.0  # phases that miss samples: the pooled sums
    np.testing.assert_array_equal(measure.cycle_sums(partial), bins[-1])


def test_phase_window_warning_of_a_coarse_phase_grid():
    """The within-window swing of the base velocity (⟨v_b²⟩ Δ²/36 in θ for a sine, Δ = 2π/nphase):
    6 phases of the 11.1 kHz, 0.37 m/s drive leave 2.1e-3 m²/s² in θ, a warning against a base
    θ of 0.02 m²/s² and none at 24 phases; an AM carrier swings within any window of the
    modulation."""
    from granpetsc_dem import measure
    from granpetsc_forcing.modulated import SineAMForcing
    from granpetsc_forcing.sine import SineForcing

    sine = SineForcing(frequency=11110.0, velocity=0.37)
    bias = sine.rms_velocity**2 * (2 * math.pi / 6) ** 2 / 36
    assert bias == pytest.approx(2.09e-3, rel=1e-2)
    (text,) = measure.phase_window_warnings(sine, 6, 0.02)
    assert f"{bias:.3g} m²/s²" in text and "numerics.output_phases" in text
    assert measure.phase_window_warnings(sine, 24, 0.02) == []
    assert measure.phase_window_warnings(sine, 6, 1.0) == []
    am = SineAMForcing(frequency=11110.0, modulation_frequency=40.0, velocity=0.37)
    (text,) = measure.phase_window_warnings(am, 8, 0.02)
    assert "amplitude-modulated carrier" in text
