"""End to end through the real CLI: outputs, rank-count independence, grain count, energy budget.

These tests spawn ``granpetsc run`` (serially and under ``mpiexec -n 2``), so they are serial_only.
"""

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import ROOT, mpi_env, run_granpetsc
pytestmark = pytest.mark.serial_only

SUMMARY_KEYS = {"status", "model", "closure", "ranks", "wall_time_s", "steps", "grains",
                "cycles_run", "periodic_state", "cycle_change", "profiles", "base",
                "sound_speed_star_mean", "energy_budget"}


@pytest.fixture(scope="module", params=["jenkins_richman", "garzo_dufty"])
def smoke_runs(request, tmp_path_factory):
    """The smoke scene with each built-in closure, on 1 and on 2 ranks (decomposed: by default a
    grid this small would be solved on one rank)."""
    base = tmp_path_factory.mktemp(f"smoke_{request.param}")
    scene = ROOT / "configs" / "smoke.yaml"
    extra = ("--set", f"closure.model={request.param}", "--set", "numerics.min_cells_per_rank=1")
    one = run_granpetsc(scene, base / "n1", ranks=1, extra=extra)
    two = run_granpetsc(scene, base / "n2", ranks=2, extra=extra)
    assert one["closure"] == two["closure"] == request.param
    return base, one, two


def test_outputs_written(smoke_runs):
    base, one, two = smoke_runs
    for run, ranks in (("n1", 1), ("n2", 2)):
        out = base / run
        for name in ("result.h5", "result.xdmf", "summary.json", "scene.yaml", "run.log"):
            assert (out / name).is_file(), name
        summary = json.loads((out / "summary.json").read_text())
        assert SUMMARY_KEYS <= summary.keys()
        assert summary["ranks"] == ranks
        assert set(summary["profiles"]) >= {"z_star", "T_star", "phi"}
        assert set(summary["base"]) == {"T_star", "phi", "heat_flux"}
        assert not list(out.glob(".*tmp*")), "temporary files left behind"
        tree = ET.parse(out / "result.xdmf")
        with h5py.File(out / "result.h5", "r") as h5:
            for item in tree.iter("DataItem"):
                fname, _, dataset = item.text.strip().partition(":")
                assert fname == "result.h5"
                assert dataset in h5, dataset


def test_grain_count_conserved(smoke_runs):
    _, one, two = smoke_runs
    for summary in (one, two):
        assert summary["grains"]["relative_drift"] < 1e-10
        assert abs(summary["grains"]["initial"] - 110.0) < 1e-6


def test_same_result_on_one_and_two_ranks(smoke_runs):
    base, one, two = smoke_runs
    with h5py.File(base / "n1" / "result.h5", "r") as a, h5py.File(base / "n2" / "result.h5", "r") as b:
        groups = [g for g in a if g not in ("grid", "timeseries")]
        assert set(groups) == {g for g in b if g not in ("grid", "timeseries")}
        assert "cycle_average" in groups and "phase_00" in groups
        for group in groups:
            for name in ("phi", "theta", "u", "v", "p"):
                x, y = a[group][name][...], b[group][name][...]
                assert x.shape == y.shape
                assert np.max(np.abs(x - y)) <= 1e-8 * np.max(np.abs(x)), (group, name)
        np.testing.assert_allclose(a["timeseries/energy"][...], b["timeseries/energy"][...],
                                   rtol=1e-8)
    for key in ("T_star", "phi"):
        np.testing.assert_allclose(one["profiles"][key], two["profiles"][key], rtol=1e-8)
    for key in ("T_star", "phi", "heat_flux"):
        assert one["base"][key] == pytest.approx(two["base"][key], rel=1e-8)
    assert one["sound_speed_star_mean"] == pytest.approx(two["sound_speed_star_mean"], rel=1e-8)
    assert one["steps"] == two["steps"]


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["nmr_38hz.yaml", "nmr_38hz_garzo.yaml"])
def test_main_scene_reaches_periodic_state_with_closed_energy_budget(tmp_path, scene):
    """The README's main job (mpiexec -n 2 granpetsc run configs/nmr_38hz.yaml) and ATD-Garzo."""
    summary = run_granpetsc(ROOT / "configs" / scene, tmp_path / "nmr", ranks=2)
    assert summary["status"] == "periodic" and summary["periodic_state"]
    assert summary["ranks"] == 2 and summary["solved_on_ranks"] == 1   # 16 × 32: one rank is faster
    assert summary["grains"]["relative_drift"] < 1e-10
    budget = summary["energy_budget"]
    assert budget["base_input"] > 0
    assert budget["imbalance_rel"] < 0.01
    assert (tmp_path / "nmr" / "result.h5").is_file()
    with h5py.File(tmp_path / "nmr" / "result.h5", "r") as h5:
        phases = sorted(g for g in h5 if g.startswith("phase_"))
        assert len(phases) == 12


def test_static_cell_with_richman_base_reaches_a_steady_state(tmp_path):
    """configs/highfreq_11khz_steady.yaml (SSM-Jenkins, Richman base, no time-resolved drive):
    status steady, the energy budget closes, same result on 1 and 2 ranks."""
    scene = ROOT / "configs" / "highfreq_11khz_steady.yaml"
    decomposed = ("--set", "numerics.min_cells_per_rank=1")
    one = run_granpetsc(scene, tmp_path / "n1", ranks=1, extra=decomposed)
    two = run_granpetsc(scene, tmp_path / "n2", ranks=2, extra=decomposed)
    for s in (one, two):
        assert s["status"] == "steady" and s["periodic_state"]
        assert s["grains"]["relative_drift"] < 1e-10
        b = s["energy_budget"]
        # 4.4e-6: the positivity clip of the mass-flux face φ in the dilute top (stencil.
        # donor_capped) is not the central φ the momentum equation's gravity force uses, so the
        # discrete energy identity is off by Σ(φ_clip − φ_central) v V = 4.3e-6 of the input
        # there (measured); below 1e-6 without the clip
        assert b["imbalance_rel"] < 1e-5
        assert abs(b["energy_change"]) < 2e-3 * b["base_input"]     # steady: input = losses
        assert s["base"]["heat_flux"] > 0          # the vibrating base feeds the bed
    # this scene's steady residual stagnates at ~3e-7 of its initial value (the floors of its
    # dilute top; summary steady_stagnated), so 1 and 2 ranks agree to that accuracy, not 1e-8.
    # Since its base takes the bed's weight (issue 11, Eq. 3.35; it took the local pressure
    # before) it stagnates at ~4e-7 and T*(z*) on 1 and 2 ranks differ by up to 1.2e-4 (was < 1e-4)
    for s in (one, two):
        assert s["steady_residual"] <= 1e-6 * s["steady_residual_initial"]
    assert two["base"]["heat_flux"] == pytest.approx(one["base"]["heat_flux"], rel=1e-4)
    np.testing.assert_allclose(two["profiles"]["T_star"], one["profiles"]["T_star"], rtol=2.5e-4)
    with h5py.File(tmp_path / "n1" / "result.h5", "r") as h5:
        assert not [g for g in h5 if g.startswith("phase_")]   # no phases without a drive period


@pytest.mark.parametrize("side_restitution, roll", [(0.68, True), (1.0, False)])
def test_pept_convection_roll_needs_an_inelastic_side_wall(tmp_path, side_restitution, roll):
    """Thesis §3.6: the steady PEPT bed rolls (up at the axis, down at the wall) only when the side
    wall is inelastic; with an elastic side wall nothing flows down at the wall (what is left of
    the flow near the base, a slow expansion, is ten times weaker than the roll)."""
    summary = run_granpetsc(ROOT / "configs" / "pept_steady.yaml", tmp_path,
                            extra=("--set", "numerics.grid=[7,30]",
                                   "--set", f"walls.side.restitution={side_restitution}"))
    assert summary["status"] == "steady"
    with h5py.File(tmp_path / "result.h5", "r") as h5:
        v = h5["final/v"][...]                       # (nz, nr), m/s
    near_base = v[1:6]
    if roll:
        assert near_base[:, 0].min() > 1e-3 and near_base[:, -1].max() < -1e-3
    else:
        assert near_base.min() > -1e-6 and np.abs(near_base).max() < 1e-3


def test_scene_petsc_options_on_idle_ranks_are_not_reported_unused(tmp_path):
    """A small scene launched on 2 ranks is solved on one; the scene's PETSc options are read
    there, so no "not used" warning comes from the waiting rank; a misspelt one is reported once."""
    exe = str(Path(sys.executable).with_name("granpetsc"))
    base = [shutil.which("mpiexec") or "mpiexec", "-n", "2", exe, "run",
            str(ROOT / "configs" / "smoke.yaml"), "--set", "numerics.petsc.ts_rtol=1e-3",
            "--set", "output.plots=false"]
    good = subprocess.run([*base, "-o", str(tmp_path / "good")], capture_output=True, text=True,
                          env=mpi_env(), cwd=ROOT, timeout=600)
    assert good.returncode == 0, good.stderr[-2000:]
    assert "not used" not in good.stdout + good.stderr
    bad = subprocess.run([*base, "-o", str(tmp_path / "bad"), "-ts_rtoll", "3"],
                         capture_output=True, text=True, env=mpi_env(), cwd=ROOT, timeout=600)
    assert bad.returncode == 0, bad.stderr[-2000:]
    assert (bad.stdout + bad.stderr).count("not used by this run: -ts_rtoll") == 1
