"""The ``edmd`` model end to end (issue 13): scene section, CLI run and outputs, exact restart,
clear errors for bad input."""

import json
import math
import subprocess

import h5py
import numpy as np
import pytest
import yaml
from mpi4py import MPI

from granpetsc.constants import GRAVITY
from granpetsc.config import load_scene, scene_from_dict
from granpetsc.errors import InputError
from granpetsc_edmd.model import EDMDModel, checkpoint_name
from granpetsc_forcing.sine import NoForcing

from conftest import ROOT, run_granpetsc, scene_with, write_scene

SMOKE = ROOT / "configs" / "edmd_smoke.yaml"


def smoke_dict(**edmd):
    return scene_with(SMOKE, "edmd", **edmd)


@pytest.mark.serial_only
def test_cli_run_smoke_scene_writes_dem_style_outputs(tmp_path):
    s = run_granpetsc(SMOKE, tmp_path)
    assert s["model"] == "edmd" and s["status"] == "end_time"
    assert {"result.h5", "result.xdmf", checkpoint_name(0), "scene.yaml", "summary.json"} <= {
        p.name for p in tmp_path.iterdir()}
    assert s["collisions"] == 50_000 and s["collisions_per_second"] > 0
    assert s["collisions_per_cpu_second"] > 0 and s["events_per_second"] > 0
    assert s["edmd"]["events_sampled"] >= 50_000
    assert set(s["energy"]) >= {"initial", "final", "relative_drift"}
    assert s["energy"]["initial"] > 0 and np.isfinite(s["energy"]["relative_drift"])
    assert s["base"]["heat_flux"] > 0 and s["base"]["heat_flux_richman"] > 0
    assert s["edmd"]["counts"]["overlaps"] == 0
    phi = np.array(s["profiles"]["phi"], dtype=float)
    nr, nz = s["grid"]
    assert phi.shape == (nz,) and phi.sum() > 0
    # grains counted in the bins: Σ φ V_bin / v_grain = N on average over samples
    d, r, h = 2.04e-3, 9.0e-3, 8 * 2.04e-3
    assert np.sum(phi) * np.pi * r**2 * h / nz / (np.pi * d**3 / 6) == pytest.approx(110, rel=1e-9)
    with h5py.File(tmp_path / "result.h5") as f:
        assert {"cycle_average", "phase_00", "phase_03", "timeseries"} <= set(f)
        assert f["cycle_average/theta"].shape == (nz, nr)
        assert f["timeseries/kinetic_energy"].size == f["timeseries/t"].size > 10
        counts = [f[f"phase_{p:02d}"].attrs["samples"] for p in range(4)]
        assert sum(counts) == f["cycle_average"].attrs["samples"]


def test_restart_continues_bit_for_bit(tmp_path):
    """A run stopped after 20 000 sampled collisions and continued to 50 000 equals an
    uninterrupted run of 50 000: fields, kinetic energy series, counts."""
    comm = MPI.COMM_SELF
    full = smoke_dict(collisions=50_000)
    for name in "abc":
        (tmp_path / name).mkdir()
    a = EDMDModel(scene_from_dict(full), comm).run(str(tmp_path / "a"))
    EDMDModel(scene_from_dict(smoke_dict(collisions=20_000)), comm).run(str(tmp_path / "b"))
    c = EDMDModel(scene_from_dict(smoke_dict(collisions=50_000, restart=str(tmp_path / "b"))),
                  comm).run(str(tmp_path / "c"))
    assert c["collisions"] == a["collisions"] == 50_000
    for key in ("T_star", "Tz_star", "phi", "v"):
        np.testing.assert_array_equal(c["profiles"][key], a["profiles"][key])
    assert c["base"]["heat_flux"] == a["base"]["heat_flux"]
    assert c["energy"]["final"] == a["energy"]["final"]
    assert c["edmd"]["counts"] == a["edmd"]["counts"]
    with h5py.File(tmp_path / "a" / "result.h5") as fa, h5py.File(tmp_path / "c" / "result.h5") as fc:
        np.testing.assert_array_equal(fa["timeseries/kinetic_energy"][()],
                                      fc["timeseries/kinetic_energy"][()])
        np.testing.assert_array_equal(fa["phase_02/theta"][()], fc["phase_02/theta"][()])
    with h5py.File(tmp_path / "a" / checkpoint_name(0)) as fa, \
            h5py.File(tmp_path / "c" / checkpoint_name(0)) as fc:
        for name in ("gs", "gi", "hkey"):
            np.testing.assert_array_equal(fa[name][()], fc[name][()])


def test_restart_with_other_settings_is_an_input_error(tmp_path):
    EDMDModel(scene_from_dict(smoke_dict(collisions=5_000)), MPI.COMM_SELF).run(str(tmp_path))
    d = smoke_dict(collisions=10_000, restart=str(tmp_path))
    d["grains"]["restitution"] = 0.7
    with pytest.raises(InputError, match="edmd.restart"):
        EDMDModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path / "x"))


def test_restart_from_an_older_record_layout_is_an_input_error(tmp_path):
    """A checkpoint of the loop before the per-grain records (separate cnt, cell, ... arrays, no
    gi) is refused with the reason, not misread."""
    EDMDModel(scene_from_dict(smoke_dict(collisions=5_000)), MPI.COMM_SELF).run(str(tmp_path))
    with h5py.File(tmp_path / checkpoint_name(0), "a") as f:
        f["cnt"] = np.zeros(len(f["gs"]), np.int64)
        del f["gi"]
    d = smoke_dict(collisions=10_000, restart=str(tmp_path))
    with pytest.raises(InputError, match="older layout"):
        EDMDModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path / "x"))


@pytest.mark.parametrize("key, value", [("tc", -1.0), ("collisions", 0), ("seed", "one"),
                                        ("sample_interval", 0.0), ("colisions", 5)])
def test_bad_edmd_keys_name_the_key(key, value):
    d = smoke_dict()
    d["edmd"][key] = value
    with pytest.raises(InputError) as err:
        scene_from_dict(d)
    assert f"edmd.{key}" in str(err.value) or (key == "colisions" and "colisions" in str(err.value))


def test_no_collapse_rule_is_an_input_error():
    with pytest.raises(InputError, match="edmd.tc"):
        EDMDModel(scene_from_dict(smoke_dict(tc=0.0, v_min=0.0)), MPI.COMM_SELF)


class RampForcing(NoForcing):
    """A forcing the event loop has not compiled: z_b = c t (no period, as the static base)."""

    name = "ramp"

    def __init__(self, rate=1e-3):
        self.rate = rate

    def position(self, t):
        return self.rate * np.asarray(t, dtype=float)

    def velocity(self, t):
        return np.full(np.shape(t), self.rate)


def test_unsupported_drive_is_an_input_error_naming_forcing():
    d = smoke_dict()
    d["forcing"] = {"model": RampForcing}
    with pytest.raises(InputError, match="forcing.model"):
        EDMDModel(scene_from_dict(d, check_plugins=False), MPI.COMM_SELF)


@pytest.mark.parametrize("scene", ["dem_am_square_dc40.yaml", "dem_am_sine_40hz.yaml"])
def test_am_drives_run(scene, tmp_path):
    """The ch. 6 AM drives run through the model (compiled z_b checked against the plugin)."""
    d = yaml.safe_load((ROOT / "configs" / scene).read_text())
    d.pop("dem")
    d.update(model="edmd", edmd={"warmup_collisions": 2000, "collisions": 5000, "debug": True,
                                 "sample_interval": 1e-3})
    s = EDMDModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path))
    assert s["collisions"] == 5000 and s["edmd"]["counts"]["overlaps"] == 0
    assert s["drive"]["period_s"] == pytest.approx(1.0 / d["forcing"]["modulation_frequency"])


@pytest.mark.serial_only
def test_cli_bad_input_exits_2_and_writes_nothing(granpetsc_exe, tmp_path):
    path = write_scene(tmp_path, smoke_dict(tc=-1.0))
    out = tmp_path / "out"
    proc = subprocess.run([str(granpetsc_exe), "run", str(path), "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "edmd.tc" in proc.stderr
    assert not (out / "summary.json").exists()


def test_scene_round_trips_with_edmd_section():
    scene = load_scene(SMOKE)
    ed = scene.section("edmd")
    assert ed.collisions == 50_000 and ed.tc == 1e-6 and ed.v_min == 0.01
    again = scene_from_dict(yaml.safe_load(scene.to_yaml()))
    assert again == scene
    json.dumps(scene.to_dict())


def test_base_row_when_half_a_diameter_is_a_bin_edge(tmp_path):
    """Bins d/2 tall (60d over 120 rows): the base row is the one holding the centres of grains on
    the base (row 1, z* ∈ [0.5, 1)), not the empty row 0 that round-off of 0.5d/dz once gave."""
    d = smoke_dict(warmup_collisions=2000, collisions=5000, realisations=1)
    d["grains"].update(diameter=2.3e-3, mass=6.47e-6)  # 0.5d/(60d/120) = 0.9999999999999998
    d["cell"]["height"] = "60d"
    d["numerics"]["grid"] = [2, 120]
    s = EDMDModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path))
    assert s["base"]["row"] == 1 and s["base"]["z_star"] == pytest.approx(0.75)
    assert s["profiles"]["phi"][0] == 0.0 and s["base"]["phi"] == s["profiles"]["phi"][1] > 0
    assert s["base"]["T_star"] > 0 and s["base"]["C_phi"] > 0
    # Eq. 7.15–7.16 as tools/ch7_cphi_fit.py reads them: J_b* = J d²/(m g √θ0), C_φ = J_b*/(η0 Fr)
    b, g = s["base"], d["grains"]
    theta0 = b["T_star"] * GRAVITY * g["diameter"]
    jb = b["heat_flux"] * g["diameter"] ** 2 / (g["mass"] * GRAVITY * math.sqrt(theta0))
    assert b["J_b_star"] == pytest.approx(jb, rel=1e-6)
    assert b["C_phi"] == pytest.approx(jb / (b["eta0"] * b["Fr"]), rel=1e-12)


def test_restart_after_the_cells_were_fitted_continues_bit_for_bit(tmp_path, caplog):
    """Under a lid at 40 d the first cells (sized by the box average) are wider than the bed
    needs, so the cells are fitted after the warm-up; a run stopped in the sampled part and
    continued equals the uninterrupted one."""
    import logging

    comm = MPI.COMM_SELF

    def tall(**edmd):
        d = smoke_dict(**edmd)
        d["cell"]["height"] = "40d"
        return d

    for name in "abc":
        (tmp_path / name).mkdir()
    with caplog.at_level(logging.INFO, logger="granpetsc.edmd"):
        a = EDMDModel(scene_from_dict(tall(collisions=30_000)), comm).run(str(tmp_path / "a"))
    assert "cells fitted to the bed" in caplog.text
    EDMDModel(scene_from_dict(tall(collisions=10_000)), comm).run(str(tmp_path / "b"))
    c = EDMDModel(scene_from_dict(tall(collisions=30_000, restart=str(tmp_path / "b"))),
                  comm).run(str(tmp_path / "c"))
    assert c["edmd"]["counts"] == a["edmd"]["counts"]
    np.testing.assert_array_equal(c["profiles"]["T_star"], a["profiles"]["T_star"])
    with h5py.File(tmp_path / "a" / checkpoint_name(0)) as fa, \
            h5py.File(tmp_path / "c" / checkpoint_name(0)) as fc:
        for name in ("gs", "gi", "head", "P"):
            np.testing.assert_array_equal(fa[name][()], fc[name][()])


def test_restart_within_the_warm_up_continues_bit_for_bit(tmp_path, monkeypatch):
    """A run stopped after three tenths of its warm-up (the cells fitted after each; with no
    tolerance every fit re-grids) and continued from that checkpoint equals the uninterrupted
    run: the tenths are counted from the stage's start, so the fits fall on the same
    collisions."""
    from granpetsc_edmd.system import EDMDSystem

    monkeypatch.setattr(EDMDSystem, "FIT_TOLERANCE", 0.0)
    comm = MPI.COMM_SELF

    def tall(**edmd):
        d = smoke_dict(**edmd)
        d["cell"]["height"] = "40d"
        return d

    class Stopped(Exception):
        pass

    class StopsInTheWarmUp(EDMDModel):
        writes = 0

        @staticmethod
        def write_checkpoint(path, system, meta):
            EDMDModel.write_checkpoint(path, system, meta)
            StopsInTheWarmUp.writes += 1
            if StopsInTheWarmUp.writes == 3:
                raise Stopped

    for name in "abc":
        (tmp_path / name).mkdir()
    a = EDMDModel(scene_from_dict(tall(collisions=20_000)), comm).run(str(tmp_path / "a"))
    with pytest.raises(Stopped):
        StopsInTheWarmUp(scene_from_dict(tall(collisions=20_000)), comm).run(str(tmp_path / "b"))
    with h5py.File(tmp_path / "b" / checkpoint_name(0)) as f:
        assert f.attrs["stage"] == "warmup"
    c = EDMDModel(scene_from_dict(tall(collisions=20_000, restart=str(tmp_path / "b"))),
                  comm).run(str(tmp_path / "c"))
    assert c["edmd"]["counts"] == a["edmd"]["counts"]
    np.testing.assert_array_equal(c["profiles"]["T_star"], a["profiles"]["T_star"])
