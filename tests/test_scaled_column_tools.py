"""The chapter-7 study tools (issue 12 part 2): tools/ch7_scaling.py and tools/ch7_cphi_fit.py."""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))

import ch7_cphi_fit  # noqa: E402
import ch7_scaling  # noqa: E402


def _shared(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def test_scaling_sweep_spreads_over_ranks(tmp_path):
    """A small grid through the tool's main(): every point, the profile cases, Figs. 7.13–7.15."""
    out = _shared(tmp_path) / "ch7"
    assert ch7_scaling.main(["--out", str(out), "--nstar", "3", "--nfr", "3", "--e", "0.70", "0.98",
                             "--no-limits", "--no-plots"]) == 0
    MPI.COMM_WORLD.Barrier()
    res = json.loads((out / "ch7_scaling.json").read_text())
    assert res["ranks"] == MPI.COMM_WORLD.size
    pts = res["points"]
    assert len(pts) == 18 and all("error" not in p for p in pts)
    assert {p["e"] for p in pts} == {0.70, 0.98}
    assert sorted({round(p["N_star"], 6) for p in pts}) == pytest.approx([0.3, math.sqrt(3.0), 10.0])
    assert sorted({round(p["Fr"], 6) for p in pts}) == pytest.approx([0.25, math.sqrt(0.25 * 361), 361.0])
    assert [c["scene"] for c in res["profile_cases"]] == [
        "ch7_column_N0.3_Fr0.25.yaml", "ch7_column_N1_Fr4.yaml", "ch7_column_N2_Fr25.yaml",
        "ch7_column_N3_Fr36.yaml", "ch7_column_N3.7_Fr36.yaml"]
    assert set(res["figure_lines"]) == {"fig7_13", "fig7_14", "fig7_15"}
    # the grid's e enters through a: the more elastic fit (larger a) gives the hotter base
    hot = {p["e"]: p["T0_star"] for p in pts if p["N_star"] == 10.0 and p["Fr"] == 361.0}
    assert hot[0.98] > hot[0.70]
    assert "Profile cases" in (out / "ch7_scaling.md").read_text()


def test_cphi_fit_recovers_a_known_line():
    from granpetsc_closures.radial_distribution import carnahan_starling

    rng = np.random.default_rng(3)
    eta = np.linspace(0.02, 0.3, 8)
    chi = carnahan_starling(eta)[0]
    pts = [{"eta0": e, "chi0": c, "C_phi": 1.0 + 5.31 * e * c + 0.01 * rng.standard_normal()}
           for e, c in zip(eta, chi)]
    f = ch7_cphi_fit.fit(pts)
    assert f["a"] == pytest.approx(5.31, abs=3 * f["sigma_a"] + 1e-3) and 0 < f["sigma_a"] < 0.05
    assert f["free_intercept"] == pytest.approx(1.0, abs=0.05)
    exact = ch7_cphi_fit.fit([{**p, "C_phi": 1.0 + 4.14 * p["eta0"] * p["chi0"]} for p in pts])
    assert exact["a"] == pytest.approx(4.14, rel=1e-12) and exact["sigma_a"] < 1e-10


def test_base_extrapolation_and_calibration():
    z = np.arange(120) * 0.5 + 0.25
    phi = np.where(z < 0.5, 0.0, 0.2 + 0.1 * z - 0.01 * z**2)
    assert ch7_cphi_fit.base_values(z, phi) == pytest.approx(0.2 + 0.05 - 0.0025, rel=1e-10)
    gamma, e = ch7_cphi_fit.calibrate_gamma(0.85, 0.5)
    assert e == pytest.approx(0.85, abs=1e-6) and gamma > 0


@pytest.mark.serial_only
def test_cphi_tool_with_short_dem_runs(tmp_path):
    """--run: two very short DEM runs (20 and 40 grains, e = 0.85), measured and fitted."""
    out = tmp_path / "cphi"
    assert ch7_cphi_fit.main(["--run", "--out", str(out), "--e", "0.85", "--grains", "20", "40",
                              "--warmup", "0.01", "--duration", "0.01", "--no-plots"]) == 0
    res = json.loads((out / "cphi_fit.json").read_text())
    assert len(res["points"]) == 2
    for p in res["points"]:
        assert p["J_W_m2"] > 0 and 0 < p["eta0"] < 0.64 and p["C_phi"] > 0
        assert 0 < p["eta0_hydrostatic"] < 0.64
        assert p["Fr"] == pytest.approx(0.5**2 / 2 / (9.81 * 2.3e-3))
    assert math.isfinite(res["fits"]["0.85"]["extrapolated"]["a"])
    assert math.isfinite(res["fits"]["0.85"]["weight"]["a"])
