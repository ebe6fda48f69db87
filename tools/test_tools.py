"""Unit tests of the benchmark tools' pure parts (no simulation is run).

Run by `make test` (tools/ is in pytest's testpaths).
"""

import csv
import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _simrun  # noqa: E402
import calibrate_amplitude  # noqa: E402
import ch4_table  # noqa: E402
import memory_check  # noqa: E402
import stress  # noqa: E402
import work_precision  # noqa: E402

LOG_VIEW = """\
Time (sec):           4.000e+00     1.000   4.000e+00
Event                Count      Time (sec)     Flop                              --- Global ---  --- Stage ----  Total
                   Max Ratio  Max     Ratio   Max  Ratio  Mess   AvgLen  Reduct  %T %F %M %L %R  %T %F %M %L %R Mflop/s
------------------------------------------------------------------------------------------------------------------------

--- Event Stage 0: Main Stage

MatSolve              18 1.0 2.5081e-02 1.2 1.10e+07 3.4 2.2e+02 2.2e+02 9.0e+01  1 92 13 21 20   1 92 13 21 21   569
MatLUFactorNum        18 1.0 4.5989e-02 1.1 1.62e+05 2.8 0.0e+00 0.0e+00 0.0e+00  1  1  0  0  0   1  1  0  0  0     5
SNESJacobianEval      18 1.0 2.2960e+00 1.0 3.34e+05 1.0 1.3e+03 1.3e+02 1.8e+02 57  4 80 72 39  57  4 80 72 41     0
TSStep                 3 1.0 2.0000e+00 1.0 1.17e+07 3.1 1.6e+03 1.4e+02 3.7e+02 63 100 99 98 82  63 100 99 98 86     6

--- Event Stage 1: Unknown

TSStep                 1 1.0 1.0000e+00 1.0 1.17e+07 3.1 1.6e+03 1.4e+02 3.7e+02 63 100 99 98 82  63 100 99 98 86     6
------------------------------------------------------------------------------------------------------------------------
Object Type          Creations   Destructions. Reports information only for process 0.
--- Event Stage 0: Main Stage
TSStep     1              1
"""


def test_parse_grids_forms():
    assert _simrun.parse_grids(["4x16", "8,32"]) == [(4, 16), (8, 32)]
    assert _simrun.parse_grids(["[4,16],[8,32]"]) == [(4, 16), (8, 32)]
    assert _simrun.parse_grid("[16, 64]") == (16, 64)
    with pytest.raises(ValueError):
        _simrun.parse_grid("4x16 8x32")
    assert _simrun.parse_floats(["1e-2,3e-3", "1e-3"]) == [1e-2, 3e-3, 1e-3]


def test_parse_log_view_sums_stages_and_stops_at_objects():
    p = work_precision.parse_log_view(LOG_VIEW)
    assert p["total_s"] == 4.0
    assert p["events"]["TSStep"]["count"] == 4
    assert p["events"]["TSStep"]["time_s"] == pytest.approx(3.0)
    assert p["events"]["TSStep"]["percent"] == pytest.approx(75.0)
    assert p["events"]["MatLUFactorNum"]["count"] == 18
    assert "Object" not in p["events"]


def test_profile_error_interpolates_reference():
    z_ref = [0.0, 1.0, 2.0, 3.0]
    T_ref = [4.0, 3.0, 2.0, 1.0]
    assert work_precision.profile_error([0.5, 1.5], [3.5, 2.5], z_ref, T_ref) == pytest.approx(0.0)
    assert work_precision.profile_error([0.5, 1.5], [3.5, 2.9], z_ref, T_ref) == pytest.approx(0.1)
    assert math.isnan(work_precision.profile_error([0.5], [None], z_ref, T_ref))


def test_choose_best_prefers_fastest_meeting_target():
    runs = [{"returncode": 0, "error": 0.005, "wall_time_s": 50.0, "name": "a"},
            {"returncode": 0, "error": 0.008, "wall_time_s": 20.0, "name": "b"},
            {"returncode": 0, "error": 0.02, "wall_time_s": 5.0, "name": "c"},
            {"returncode": 3, "error": math.nan, "wall_time_s": 1.0, "name": "d"}]
    assert work_precision.choose_best(runs, 0.01)["name"] == "b"
    assert work_precision.choose_best(runs, 0.001)["name"] == "a"


def test_load_summary_flags_nan_literals(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text('{"a": 1.0, "b": [1.0, NaN], "c": {"d": Infinity}}')
    summary, bad = _simrun.load_summary(path)
    assert bad == ["b[1]", "c.d"]


def _result(tmp_path, rc, stderr="", summary=None, **kw):
    res = _simrun.RunResult(cmd=["x"], outdir=str(tmp_path), returncode=rc, stderr=stderr, **kw)
    res.summary = summary
    return res


GOOD = {"wall_time_s": 1.0, "steps": 3, "grains": {"initial": 1.0, "final": 1.0, "relative_drift": 0.0},
        "sound_speed_star_mean": 1.0, "base": {"T_star": 1.0, "phi": 0.1, "heat_flux": -1.0},
        "energy_budget": None, "profiles": {"z_star": [0.5], "T_star": [1.0]}, "cycle_change": None}


def test_classify(tmp_path):
    (tmp_path / "result.h5").write_bytes(b"")  # unreadable h5 -> reported, but only if h5py exists
    assert stress.classify(_result(tmp_path, 2, "granpetsc: error: cell.height: too many grains."))[0] == "invalid"
    cls, reason = stress.classify(_result(tmp_path, 3, "granpetsc: error: the solver failed: DIVERGED."))
    assert cls == "failed" and "DIVERGED" in reason
    assert stress.classify(_result(tmp_path, 1, "granpetsc: internal error: KeyError"))[0] == "crashed"
    assert stress.classify(_result(tmp_path, -9))[0] == "crashed"
    assert stress.classify(_result(tmp_path, 3, "Traceback (most recent call last):\n  x\nValueError: y"))[0] == "crashed"
    assert stress.classify(_result(tmp_path, None, timed_out=True))[0] == "timeout"
    assert stress.classify(_result(tmp_path, 0, summary=None))[0] == "crashed"
    bad = json.loads(json.dumps(GOOD))
    bad["profiles"]["T_star"] = [None]
    assert stress.classify(_result(tmp_path, 0, summary=bad))[0] == "crashed"
    bad = json.loads(json.dumps(GOOD))
    bad["base"]["T_star"] = None
    assert stress.classify(_result(tmp_path, 0, summary=bad))[0] == "crashed"


def test_classify_finished(tmp_path):
    h5py = pytest.importorskip("h5py")
    import numpy as np

    with h5py.File(tmp_path / "result.h5", "w") as f:
        f["final/T_star"] = np.ones((2, 2))
    assert stress.classify(_result(tmp_path, 0, summary=GOOD)) == ("finished", "")
    with h5py.File(tmp_path / "result.h5", "a") as f:
        f["final/phi"] = np.array([[1.0, np.nan]])
    cls, reason = stress.classify(_result(tmp_path, 0, summary=GOOD))
    assert cls == "crashed" and "final/phi" in reason


SCENE = {"grains": {"diameter": 2.04e-3}, "cell": {"radius": 4.5e-3, "height": 8 * 2.04e-3},
         "forcing": {"frequency": 38.2}}


def test_stress_matrix_covers_the_extremes():
    """Issue 9: ≥ 50 variants over e 0.3–1, φ̄ to 0.6, 10 Hz – 20 kHz, Γ 2–50, lids 4d–200d,
    grids 4×16 … 64×256 (256×1024 for a few steps) and the DEM near its dt limit."""
    m = stress.build_matrix()
    assert len(m) >= 50
    assert len({v.name for v in m}) == len(m)
    assert {v.restitution for v in m} >= {0.3, 0.6, 0.9, 1.0}
    assert min(v.gamma for v in m) == 2 and max(v.gamma for v in m) == 50
    freqs = {v.frequency for v in m if v.frequency}
    assert min(freqs) == 10 and max(freqs) == 20000
    assert max(v.packing or 0 for v in m if v.expect is None) == pytest.approx(0.6)
    lids = {v.lid_d for v in m if v.lid_d and v.expect is None}
    assert min(lids) == 4 and max(lids) == 200
    assert any(v.lid_d and v.expect == "invalid" for v in m if not v.dem)   # an over-full cell
    grids = {v.grid for v in m if not v.dem}
    assert {(4, 16), (64, 256), (256, 1024)} <= grids
    assert all(v.end_steps for v in m if v.grid == (256, 1024))
    assert {v.dt_factor for v in m if v.dem} >= {0.5, 0.9, 1.1}
    v = stress._v(0.6, 110, 8.8, (4, 16))
    a0 = v.amplitude(38.2)
    assert a0 * (2 * math.pi * 38.2) ** 2 / 9.81 == pytest.approx(8.8)
    assert "forcing={model: sine, frequency: 38.2, acceleration: 8.8}" in v.sets(SCENE, 2)
    dense = stress._v(0.6, None, 8.8, (4, 16), packing=0.6)
    count = int(next(s for s in dense.sets(SCENE, 2) if s.startswith("grains.count=")).split("=")[1])
    assert count * (2.04e-3) ** 3 / 6 / (4.5e-3 ** 2 * 8 * 2.04e-3) == pytest.approx(0.6, rel=0.01)
    assert len(stress.quick_matrix()) == 4


def test_classify_truncated_run(tmp_path):
    h5py = pytest.importorskip("h5py")
    import numpy as np

    with h5py.File(tmp_path / "result.h5", "w") as f:
        f["final/T_star"] = np.ones((2, 2))
    done = dict(GOOD, t_end_s=0.05, status="end_time")
    assert stress.classify(_result(tmp_path, 0, summary=done), end_time=0.05)[0] == "finished"
    cls, reason = stress.classify(_result(tmp_path, 0, summary=done), end_time=0.1)
    assert cls == "crashed" and "truncated" in reason


def test_memory_collect_prefers_larger_reading(tmp_path):
    (tmp_path / "rank0.json").write_text(json.dumps({"rank": 0, "ru_maxrss_kb": 1000, "time_v_maxrss_kb": 1200}))
    recs = memory_check.collect(tmp_path, 2)
    assert recs[0]["peak_rss_gb"] == pytest.approx(1200 * 1024 / 1e9)
    assert math.isnan(recs[1]["peak_rss_gb"])


def test_help_of_every_tool(capsys):
    for mod in (work_precision, memory_check, stress, calibrate_amplitude, ch4_table):
        with pytest.raises(SystemExit) as exc:
            mod.main(["--help"])
        assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_sanity_warnings_flags_wrong_initial_grains(tmp_path):
    v = stress._v(1.0, 5, 50, (4, 16))
    summary = json.loads(json.dumps(GOOD))
    summary["grains"]["initial"] = 134.3
    stderr = "/x/granpetsc/hydro/discretisation.py:175: RuntimeWarning: invalid value encountered in subtract\n"
    warns = stress.sanity_warnings(v, _result(tmp_path, 0, stderr=stderr, summary=summary))
    assert any("grains.count = 5" in w for w in warns)
    assert any("discretisation.py:175: RuntimeWarning" in w for w in warns)
    assert stress.sanity_warnings(stress._v(1.0, 1, 50, (4, 16)), _result(tmp_path, 0, summary=GOOD)) == []


def test_error_paragraph_drops_petsc_stack():
    err = ("granpetsc: error: the solver failed: stopped (PETSc error code 76\n"
           "[0] KSPSolve() at ./src/ksp/ksp/interface/itfunc.c:1071\n"
           "[0] Error reported by MUMPS) at t = 1 s.\n"
           "-----\n")
    assert _simrun.error_paragraph(err) == ("granpetsc: error: the solver failed: stopped (PETSc error code 76 "
                                            "[0] Error reported by MUMPS) at t = 1 s.")


def test_overlay_profiles_drops_empty_bins_and_tabulates(tmp_path):
    import overlay_profiles

    summary = {"model": "dem", "closure": None, "status": "end_time",
               "profiles": {"z_star": [0.5, 1.5, 2.5], "T_star": [2.0, None, 1.0],
                            "phi": [0.1, 0.05, None]},
               "base": {"T_star": 2.25, "phi": 0.11, "heat_flux": 3.857}}
    run = tmp_path / "dem11k"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps(summary))
    label, loaded = overlay_profiles.load_run(run)
    assert label == "dem11k (dem, —)" and loaded == summary
    assert overlay_profiles.profile(summary, "T_star") == ([0.5, 2.5], [2.0, 1.0])
    assert overlay_profiles.profile(summary, "phi") == ([0.5, 1.5], [0.1, 0.05])
    table = overlay_profiles.base_table([(label, summary)])
    assert "| dem11k (dem, —) | end_time | 2.25 | 0.11 | 3.857 |" in table
    out = tmp_path / "o.png"
    assert overlay_profiles.main([str(run), "-o", str(out)]) == 0 and out.stat().st_size > 0


def test_dem_sweep_table_with_and_without_the_continuum_column():
    import dem_frequency_sweep

    rows = [{"frequency_hz": 1000.0, "heat_flux_W_m2": 4.582, "base_work_W_m2": 6.25,
             "richman_W_m2": 2.942, "ratio": 1.557, "base_T_star": 4.016}]
    plain = dem_frequency_sweep.table(rows, None)
    assert "DEM / continuum" not in plain and "| 1.00 | 4.582 | 6.25 | 2.942 | 1.557 | 4.016 |" in plain
    cont = {"heat_flux_W_m2": 3.85, "status": "steady", "base_T_star": 2.089, "scene": "s.yaml"}
    with_c = dem_frequency_sweep.table(rows, cont)
    assert "| 1.00 | 4.582 | 6.25 | 2.942 | 1.557 | 4.016 | 1.190 |" in with_c
    assert "Q_b = 3.85 W/m²" in with_c


def test_am_response_phases_average_on_the_circle_and_tabulate():
    import dem_am_response

    mean, sd = dem_am_response.circular_mean_std([0.1, 2 * math.pi - 0.1])
    assert min(mean, 2 * math.pi - mean) == pytest.approx(0.0, abs=1e-12)
    assert sd == pytest.approx(0.1, rel=1e-2)
    assert math.copysign(1.0, dem_am_response.circular_mean_std([1.0])[1]) == 1.0  # one seed: +0
    rows = [{"duty": d, "modulation_hz": 20.0, "amplitude_J": a, "mean_J": 2.0, "phase_lag_rad": lag,
             "phase_from_onset_rad": lag + 2 * math.pi * 20.0 * d / 40.0}
            for d, a, lag in ((0.4, 0.5, 1.0), (0.4, 0.7, 1.2), (0.2, 0.4, 1.6))]
    summary = dem_am_response.summarise(rows)
    assert [s["duty"] for s in summary] == [0.2, 0.4]
    dc40 = summary[1]
    assert dc40["seeds"] == 2 and dc40["relative_amplitude"] == pytest.approx(0.3)
    assert dc40["phase_lag_rad"] == pytest.approx(1.1, abs=1e-12)
    assert dc40["lag_time_s"] == pytest.approx(1.1 / (2 * math.pi * 20.0))
    text = dem_am_response.table(summary)
    assert "| 0.40 | 2 | 0.300 ± 0.050 | 1.10 ± 0.10 | 8.8 |" in text and "| 2.55 |" in text
    assert "| 0.20 | 1 |" in text and "| – |" in text


def test_fig5_15_table_sign_changes_are_the_closed_forms(tmp_path):
    import fig5_15_wall_flux as fig

    vb, e = 1.74, 0.70
    rows, zeros = fig.table(vb, e, [0.01, 1.0, 100.0])
    assert zeros["richman"] == pytest.approx(vb ** 2 * (1 + e) / (1 - e), rel=1e-10)
    assert zeros["kumaran"] == pytest.approx(2 * (1 + e) * vb ** 2 / (1 - e), rel=1e-10)
    assert 0.9 < zeros["warr_huntley"] / zeros["richman"] < 1.0
    assert rows[0]["warr_huntley"] > rows[0]["kumaran"] > rows[0]["richman"] > 0
    assert all(r < 0 for r in (rows[-1]["richman"], rows[-1]["warr_huntley"], rows[-1]["kumaran"]))
    assert fig.main(["--points", "3", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "fig5_15.json").read_text())
    assert data["V_b_star"] == vb and len(data["rows"]) == 3


def test_calibrate_amplitude_interpolates_per_cell_and_reports_unbracketed(tmp_path, capsys):
    """Two cells (grouped by cell.radius, numerics.grid) of a zip sweep's table.csv: a0 linear
    between the bracketing amplitudes; a failed run is left out; a target outside → exit 1."""
    header = ["point", "hash", "cell.radius", "numerics.grid", "forcing.amplitude", "status",
              "run_status", "sound_speed_star_mean", "sound_speed_star_mean_column"]
    rows = [[0, "a", 4.5e-3, "[8, 32]", 1.0e-3, "done", "periodic", 1.0, 1.0],
            [1, "b", 4.5e-3, "[8, 32]", 2.0e-3, "done", "periodic", 1.2, 1.3],
            [2, "c", 4.5e-3, "[8, 32]", 1.5e-3, "failed", "", "", ""],
            [3, "d", 9.0e-3, "[16, 32]", 3.0e-3, "done", "periodic", 0.9, 1.0],
            [4, "e", 9.0e-3, "[16, 32]", 1.0e-3, "done", "periodic", 0.5, 0.6]]
    table = tmp_path / "table.csv"
    with open(table, "w", newline="") as f:
        csv.writer(f).writerows([header, *rows])
    params, got = calibrate_amplitude.read_table(table)
    assert params == ["cell.radius", "numerics.grid", "forcing.amplitude"]
    recs = {(r["group"]["cell.radius"], r["column"]): r
            for r in calibrate_amplitude.calibrate(params, got, 0.95)}
    assert recs[("0.0045", "sound_speed_star_mean_column")]["amplitude"] is None   # 1.0–1.3
    assert recs[("0.0045", "sound_speed_star_mean")]["amplitude"] is None          # 1.0–1.2
    assert recs[("0.009", "sound_speed_star_mean_column")]["amplitude"] == pytest.approx(
        1e-3 + 2e-3 * (0.95 - 0.6) / 0.4)
    assert recs[("0.009", "sound_speed_star_mean")]["bracket"] is None              # 0.5–0.9
    assert calibrate_amplitude.main([str(table), "--target", "1.1"]) == 1   # 9 mm: not reached
    out = capsys.readouterr().out
    assert "a0 = 1.5000e-03 m" in out and "a0 = 1.3333e-03 m" in out and "not bracketed" in out
    assert calibrate_amplitude.main([str(table), "--target", "1.0", "--column",
                                     "sound_speed_star_mean_column"]) == 0
    out = capsys.readouterr().out
    assert "a0 = 1.0000e-03 m" in out and "a0 = 3.0000e-03 m" in out


def test_ch4_figures_of_a_summary():
    """Phase at π on the circle, continuum-height and axis/wall ranges, the settled cycle (the
    first cycle change below 1e-2: changes[k] is between cycles k + 1 and k + 2) and t*."""
    phases = [{"phase_rad": 2 * math.pi * k / 4, "continuum_limit_z_star": 4.0 + k,
               "axis_wall_T_ratio": 1.0 + 0.1 * k, "radial_cumulative_T_gradient": 0.1,
               "vorticity_star_peak": 1.0} for k in range(4)]
    summary = {"phases": phases, "cycle_changes": [0.1, 0.05, 0.005, 0.0005], "status": "periodic",
               "drive": {"period_s": 0.02}, "sound_speed_star_mean_column": 1.2,
               "sound_speed_star_mean": 1.1, "continuum_limit_z_star": 5.0, "cycles_run": 5,
               "t_end_s": 0.1, "wall_time_s": 3.0, "ranks": 2}
    scene = {"grains": {"diameter": 9.81e-4}, "forcing": {"amplitude": 1e-3}}
    x = ch4_table.figures(summary, scene)
    unit = math.sqrt(9.81e-4 / ch4_table.GRAVITY)
    assert x["axis_wall_at_pi"] == pytest.approx(1.2)
    assert (x["continuum_height_min"], x["continuum_height_max"]) == (4.0, 7.0)
    assert (x["axis_wall_min"], x["axis_wall_max"]) == pytest.approx((1.0, 1.3))
    assert x["cycles_settled"] == 4
    assert x["t_star_settled"] == pytest.approx(4 * 0.02 / unit)
    assert x["t_star_periodic"] == pytest.approx(0.1 / unit)
    assert x["amplitude_m"] == 1e-3


def test_dem_sweep_flux_factor_rows_average_the_seeds():
    import dem_frequency_sweep

    rows = [{"frequency_hz": 5000.0, "ratio": r} for r in (0.8, 0.9)] + [
        {"frequency_hz": 1000.0, "ratio": 1.0}]
    out = dem_frequency_sweep.flux_factor_rows(rows)
    assert [r["frequency_hz"] for r in out] == [1000.0, 5000.0]
    assert out[1]["flux_factor"] == pytest.approx(0.85) and out[1]["flux_factor_sd"] == pytest.approx(0.05)
    assert out[1]["seeds"] == 2 and out[0]["flux_factor_sd"] == 0.0


def test_am_compare_help_and_table(capsys):
    import am_response_compare

    with pytest.raises(SystemExit) as exc:
        am_response_compare.main(["--help"])
    assert exc.value.code == 0 and "--onset-cycles" in capsys.readouterr().out
    fit = {"tau_s": 0.0122, "r2": 0.997, "lag_rad": 0.99}
    result = {"amplitude_J": 0.229, "mean_J": 1.0, "phase_lag_rad": 0.99, "lag_time_s": 0.0079,
              "phase_from_onset_rad": 2.25, "fit": fit,
              "table_6_1_phases": {10.3: 0.75, 20.1: 2.88, 40.05: 2 * math.pi - 1.98}}
    text = am_response_compare.table({"continuum": result}, 20.0)
    assert "| continuum | 0.229 | 0.99 | 7.9 | 2.25 | 0.75 | 2.88 | -1.98 | 12.2 | 0.997 | 0.99 |" in text
    assert f"| {math.atan(2 * math.pi * 20 * 0.015):.2f} |" in text and "21.9 (line 1117)" in text


def test_fig5_21_atd_path_runs_the_drive_it_is_given():
    """tools/edmd_frequency_series.py --atd: one 55 Hz run of the Fig. 5.21 ATD scene on a 3×10
    grid, two cycles, the settle time asking for at least two cycles (a few seconds)."""
    import edmd_frequency_series as fs

    a = fs.atd_profile(fs.sr.REPO / "configs" / "highfreq_atd_jenkins.yaml", 80, 55.0, 0.25,
                       2.0 / 55.0, ("numerics.grid=[3,10]", "numerics.min_cycles=1",
                                    "numerics.cycles=1"))
    assert a["min_cycles"] == 2 and a["cycles"] == 4   # cycles raised to 2 × min_cycles
    assert a["status"] in ("periodic", "end_time") and a["source"] == "cycle_average"
    assert a["simulated_s"] == pytest.approx(a["cycles"] / 55.0, rel=1e-9)
    assert len(a["z_star"]) == len(a["T_star"]) == 10
    assert all(t > 0.0 for t in a["T_star"])
    lines = fs.trend_table([], None, [a]).splitlines()
    assert lines[2].startswith("| ATD-Jenkins 55 Hz |") and f"{a['cycles']} cycles" in lines[2]


def test_fig5_21_trend_of_a_linear_profile():
    import edmd_frequency_series as fs

    z = [0.5 + k for k in range(12)]
    t1, t3, t6, mean = fs.trend(z, [2.0 * x for x in z])
    assert (t1, t3, t6) == pytest.approx((2.0, 6.0, 12.0))
    assert mean == pytest.approx(2.0 * sum(x for x in z if x <= fs.MEAN_TOP) / 7)
