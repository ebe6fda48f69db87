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
    # a rare visit below z* = 1/2 (an overlap with the base) is not the first occupied bin
    assert ch7_cphi_fit.base_values(z, np.where(z < 0.5, 1e-6, phi)) == pytest.approx(
        0.2 + 0.05 - 0.0025, rel=1e-10)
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
    assert math.isfinite(res["fits"]["dem"]["0.85"]["extrapolated"]["a"])
    assert math.isfinite(res["fits"]["dem"]["0.85"]["weight"]["a"])


def _synthetic_run(d, source, e, count, theta_star0, eta0, J):
    """A run directory holding the scene of a C_φ run and a summary with the fields the fit
    reads: φ(z*) and T*(z*) linear in z* (empty first bin), base heat flux J [W/m²]."""
    from granpetsc.config import scene_from_dict

    args = ch7_cphi_fit.parse_args(["--source", source])
    raw = (ch7_cphi_fit.edmd_scene(e, count, args) if source == "edmd"
           else ch7_cphi_fit.dem_scene(e, 1.0, count, args))
    d.mkdir(parents=True)
    (d / "scene.yaml").write_text(scene_from_dict(raw).to_yaml())
    z = (np.arange(120) + 0.5) * 0.5
    summary = {"model": source,
               "profiles": {"z_star": z.tolist(),
                            "phi": np.where(z < 0.5, 0.0, eta0 * (1.2 - 0.4 * z)).tolist(),
                            "T_star": [None] + (theta_star0 * (1.1 - 0.2 * z[1:])).tolist()},
               "base": {"heat_flux": J}, "drive": {"rms_velocity_m_s": 0.5 / math.sqrt(2.0)}}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def test_cphi_reads_edmd_and_dem_summaries_alike(tmp_path):
    """The EDMD path reads J, η0, θ0 as the DEM path does; fits are kept apart per model."""
    d, m, grav, V2 = 2.3e-3, 6.47e-6, 9.81, 0.125
    pts = []
    for i, (eta0, T0) in enumerate([(0.05, 12.0), (0.15, 8.0), (0.25, 5.0)]):
        for src, scale in (("edmd", 1.0), ("dem", 1.3)):
            J = 3.0 * i + 2.0
            run = _synthetic_run(tmp_path / f"{src}{i}", src, 0.85, 40 + 20 * i, T0, eta0,
                                 J * scale)
            p = ch7_cphi_fit.measure_run(run)
            theta0 = T0 * grav * d
            assert p["source"] == src and p["e"] == 0.85 and p["grains"] == 40 + 20 * i
            assert p["eta0"] == pytest.approx(eta0, rel=1e-9)
            assert p["theta0_m2_s2"] == pytest.approx(theta0, rel=1e-9)
            expect = J * scale * d**3 / (m * eta0 * V2 * math.sqrt(theta0))
            assert p["C_phi"] == pytest.approx(expect, rel=1e-9)
            assert p["J_b_star"] / (p["eta0"] * p["Fr"]) == pytest.approx(p["C_phi"], rel=1e-9)
            pts.append(p)
    fits = ch7_cphi_fit.group_fits(pts)
    assert set(fits) == {"dem", "edmd"} and all(set(v) == {0.85} for v in fits.values())
    for src in fits:
        alone = ch7_cphi_fit.fit([p for p in pts if p["source"] == src])
        assert fits[src][0.85]["extrapolated"]["a"] == pytest.approx(alone["a"], rel=1e-12)
    assert fits["dem"][0.85]["extrapolated"]["a"] != fits["edmd"][0.85]["extrapolated"]["a"]
    assert "| edmd | 0.85 | extrapolated | 3 |" in ch7_cphi_fit.report(pts, fits)


def test_cphi_tool_with_tiny_edmd_runs(tmp_path):
    """--run --source edmd: two tiny hard-sphere MD runs (60 and 120 grains, e = 0.85, constant
    restitution, elastic walls), dealt over the ranks, measured and fitted."""
    out = _shared(tmp_path) / "cphi_md"
    assert ch7_cphi_fit.main(["--run", "--source", "edmd", "--out", str(out), "--e", "0.85",
                              "--grains", "60", "120", "--warmup-collisions", "5000",
                              "--collisions", "20000", "--no-plots"]) == 0
    MPI.COMM_WORLD.Barrier()
    res = json.loads((out / "cphi_fit.json").read_text())
    assert [p["grains"] for p in res["points"]] == [60, 120]
    for p in res["points"]:
        s = json.loads((Path(p["run"]) / "summary.json").read_text())
        assert s["model"] == "edmd" and s["cphi_run"] == {"source": "edmd", "e_target": 0.85}
        assert s["collisions"] == 20000 and s["edmd"]["lid"] is False
        assert p["source"] == "edmd" and p["J_W_m2"] == s["base"]["heat_flux"] > 0
        assert 0 < p["eta0"] < 0.64 and p["C_phi"] > 0
        assert p["Fr"] == pytest.approx(0.5**2 / 2 / (9.81 * 2.3e-3))
    # the denser bed has the denser base
    assert res["points"][1]["eta0"] > res["points"][0]["eta0"]
    assert math.isfinite(res["fits"]["edmd"]["0.85"]["extrapolated"]["a"])


def test_ch7_profile_cases_against_tiny_edmd_runs(tmp_path):
    """tools/edmd_ch7_profiles.py: two profile cases, each a tiny hard-sphere MD run (dealt over
    the ranks) of the bed of its N* and the drive of its Fr, compared with the column's solve."""
    import edmd_ch7_profiles as prof

    out = _shared(tmp_path) / "ch7_md"
    assert prof.main(["--out", str(out), "--cases", "N1_Fr4", "N0.3_Fr0.25",
                      "--warmup-collisions", "5000", "--collisions", "20000", "--no-plots"]) == 0
    MPI.COMM_WORLD.Barrier()
    res = json.loads((out / "ch7_profiles.json").read_text())
    cases = res["cases"]
    assert list(cases) == ["N0.3_Fr0.25", "N1_Fr4"]            # in order of (N*, Fr)
    solved = {c["scene"]: c for c in ch7_scaling.profile_cases()}
    for name, c in cases.items():
        root = math.sqrt(1.0 - c["e"] ** 2)
        assert c["grains"] == round(c["N_star"] * math.pi * 100.0 / root)
        s = json.loads((Path(c["run"]) / "summary.json").read_text())
        assert s["model"] == "edmd" and s["collisions"] == 20000 and s["edmd"]["lid"] is False
        assert s["drive"]["rms_velocity_m_s"] ** 2 == pytest.approx(c["Fr"] * 9.81 * 2.3e-3)
        assert c["model"]["T0_star"] == solved[c["scene"]]["T0_star"]
        md = c["md"]
        z = np.array(md["profile"]["z_star"])
        np.testing.assert_allclose(z, (np.array(s["profiles"]["z_star"]) - 0.5) * root)
        assert md["T0_star"] > 0 and 0 < md["phi0"] < 0.64 and md["phi_max"] > 0
        assert md["C_phi"] == ch7_cphi_fit.measure_run(c["run"], c["e"])["C_phi"] > 0
        assert c["difference"]["bins"] > 3
        assert math.isfinite(c["difference"]["T_rms_over_T0"])
        # the column whose a makes its C_φ the MD's
        assert c["model_md_cphi"]["C_phi"] == pytest.approx(md["C_phi"], rel=1e-8)
        # more flux than the scene's a = 5.31 gives needs a larger a
        assert (c["model_md_cphi"]["a"] > 5.31) == (md["C_phi"] > c["model"]["C_phi"])
        assert math.isfinite(c["difference_md_cphi"]["eta_rms_over_eta_max"])
        law = c["state_law"]
        assert len(law["phi"]) == len(law["pT"]) > 3 and min(law["pT"]) > 0
    assert "N* 0.3, Fr 0.25" in (out / "ch7_profiles.md").read_text()


def test_ch7_profile_differences_of_a_known_profile():
    """The MD profile in the column's variables and its RMS difference from the model: an MD
    profile equal to the model's (on z* from a grain touching the base) differs by 0."""
    import edmd_ch7_profiles as prof

    e, root = 0.85, math.sqrt(1.0 - 0.85**2)
    zc = np.linspace(0.0, 8.0, 400)
    model = {"T0_star": 2.0, "phi_max": 0.3,
             "profile": {"z_star": zc.tolist(), "T_star": (2.0 + 0.1 * zc).tolist(),
                         "phi": (0.3 * np.exp(-zc)).tolist()}}
    z_d = np.arange(0.25, 20.0, 0.5)                  # MD bin centres, in d from the base
    zs = (z_d - 0.5) * root
    summary = {"profiles": {"z_star": z_d.tolist(),
                            "T_star": ((2.0 + 0.1 * zs) / root).tolist(),
                            "phi": np.where(zs >= 0, 0.3 * np.exp(-zs), 0.0).tolist()},
               "base": {"C_phi": 4.0}}
    d = prof.differences(model, summary, e)
    assert d["bins"] > 10
    assert d["T_rms_over_T0"] < 1e-12 and d["eta_rms_over_eta_max"] < 1e-3   # linear interp.
    fig = prof.md_figures(summary, e, {"eta0": 0.3, "C_phi": 4.0})
    assert fig["T0_star"] == pytest.approx(2.0, rel=1e-12)    # the quadratic is exact on a line
    assert fig["z_star_max"] == 0.0              # densest in the first bin above contact
    assert fig["C_phi"] == 4.0


def test_ch7_state_law_of_an_isothermal_dilute_bed():
    """An isothermal bed η = η0 exp(−z*/L) has m(z*) = Lη exactly, so with T* = Lη/(ηZ(η)) it
    obeys the equation of state; the tool's midpoint mass on 0.5 d bins finds it to the midpoint
    rule's (Δz/L)²/12, and twice the vertical temperature gives p'_T half as large."""
    import edmd_ch7_profiles as prof
    from granpetsc_column.closures import ColumnClosure

    e, L = 0.85, 2.0
    root = math.sqrt(1.0 - e * e)
    z_d = np.arange(0.75, 60.0, 0.5)                       # bin centres above contact, in d
    zs = (z_d - 0.5) * root
    eta = 0.05 * np.exp(-zs / L)
    T = L * eta / ColumnClosure().reduced_pressure(eta)[0]
    summary = {"profiles": {"z_star": z_d.tolist(), "phi": eta.tolist(),
                            "T_star": (T / root).tolist(), "Tz_star": (2 * T / root).tolist()}}
    law = prof.state_law(summary, e)
    dz = 0.5 * root
    # the midpoint mass of an exponential is Lη(1 + (Δz/L)²/12 + ...)
    assert law["max_pT_over_law"] == pytest.approx((dz / L) ** 2 / 12, rel=0.02)
    assert law["rms_pTz_over_law"] == pytest.approx(0.5, rel=3e-3)
