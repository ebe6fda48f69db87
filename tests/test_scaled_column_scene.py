"""The ``scaled_column`` scene section, CLI and outputs (issue 12 part 1)."""

import json
import subprocess

import h5py
import numpy as np
import pytest
import yaml
from mpi4py import MPI

from granpetsc_column.scene import Column

from granpetsc.config import load_scene, scene_from_dict
from granpetsc.errors import InputError
from granpetsc.io.hdf5 import read_result

from conftest import ROOT, mpi_env, run_granpetsc, shared_dir, write_scene

COLUMN = {"model": "scaled_column",
          "column": {"N_star": 1.0, "Fr": 4.0, "restitution": 0.85, "gravity": "physical",
                     "collisional_conductivity": "printed"}}

SUMMARY_KEYS = ("T0_star", "T_inf_star", "T0_over_Tinf", "phi0", "phi_max", "z_star_max",
                "z_star_centre_of_mass", "base_heat_flux_star")


def column(**kw):
    d = json.loads(json.dumps(COLUMN))
    d["column"].update(kw)
    return d


def test_minimal_scene_defaults_and_round_trip():
    scene = scene_from_dict({"model": "scaled_column", "column": {}})
    assert scene.grains is None and scene.cell is None and scene.walls == {}
    c = scene.section("column")
    assert (c.N_star, c.Fr, c.restitution, c.a, c.gravity, c.collisional_conductivity) == (
        1.0, 4.0, 0.85, 5.31, "physical", "printed")
    d = scene.to_dict()
    assert set(d) == {"model", "column", "output"}
    assert scene_from_dict(d).to_dict() == d
    assert scene_from_dict(yaml.safe_load(scene.to_yaml())) == scene


@pytest.mark.parametrize("e, a", [(0.98, 5.97), (0.85, 5.31), (0.70, 4.14)])
def test_a_defaults_to_the_thesis_fit(e, a):
    c = scene_from_dict(column(restitution=e)).section("column")
    assert c.a == a and c.a_source.startswith("thesis fit")


def test_a_interpolated_between_fits_and_says_so():
    c = scene_from_dict(column(restitution=0.80)).section("column")
    assert c.a == pytest.approx(4.14 + (0.10 / 0.15) * (5.31 - 4.14))
    assert "interpolated" in c.a_source
    assert scene_from_dict(column(restitution=0.80, a=3.0)).section("column").a_source == "scene"


@pytest.mark.parametrize("change, key, words", [
    ({"gravity": "lit"}, "column.gravity", "physical, literal"),
    ({"collisional_conductivity": 72}, "column.collisional_conductivity", "printed, enskog"),
    ({"N_star": -1}, "column.N_star", "> 0"),
    ({"Fr": "fast"}, "column.Fr", "expected a number"),
    ({"restitution": 1.0}, "column.restitution", "0 < e < 1"),
    ({"restitution": 0.5}, "column.a", "give column.a"),
    ({"a": -1.0}, "column.a", ">= 0"),
    ({"nodes": 3}, "column.nodes", ">= 8"),
    ({"profile_points": 1}, "column.profile_points", ">= 2"),
    ({"profile_mass_fraction": 1.5}, "column.profile_mass_fraction", "< 1"),
    ({"tolerance": 0.1}, "column.tolerance", "<= 0.001"),
    ({"Nstar": 2}, "column.Nstar", "Did you mean 'N_star'"),
])
def test_invalid_column_values_name_the_key(change, key, words):
    with pytest.raises(InputError) as info:
        scene_from_dict(column(**change))
    assert info.value.key == key and words in str(info.value)


@pytest.mark.parametrize("section", ["grains", "cell", "walls", "forcing", "closure", "dem"])
def test_cell_sections_are_rejected(section, scene_dict):
    d = column()
    d[section] = scene_dict.get(section, {})
    with pytest.raises(InputError) as info:
        scene_from_dict(d)
    assert info.value.key == section and "scaled_column" in str(info.value)


def test_column_section_with_another_model(scene_dict):
    scene_dict["column"] = {"N_star": 1.0}
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    assert info.value.key == "column"


def test_cell_scene_still_needs_its_sections(scene_dict):
    del scene_dict["grains"]
    with pytest.raises(InputError) as info:
        scene_from_dict(scene_dict)
    assert info.value.key == "grains"


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("ch7_*.yaml")), ids=lambda p: p.name)
def test_bundled_ch7_scenes(path):
    scene = load_scene(path)
    assert scene.model_name == "scaled_column" and isinstance(scene.section("column"), Column)
    assert scene.section("column").gravity == "physical" and scene.section("column").collisional_conductivity == "printed"


def test_model_in_process_every_rank_gets_the_summary(tmp_path):
    """Serial and under mpiexec -n 2: the solve runs on rank 0, every rank gets the same summary."""
    from granpetsc_column.model import ScaledColumnModel

    comm = MPI.COMM_WORLD
    out = shared_dir(tmp_path)
    scene = load_scene(ROOT / "configs" / "ch7_column_N3_Fr36.yaml")
    summary = ScaledColumnModel(scene, comm).run(out)
    every = comm.allgather(json.dumps(summary, sort_keys=True))
    assert len(set(every)) == 1
    assert summary["status"] == "steady" and summary["ranks"] == comm.size
    for key in SUMMARY_KEYS:
        assert np.isfinite(summary[key]), key
    assert summary["grains"]["relative_drift"] < 1e-10
    assert summary["energy_budget"]["imbalance_rel"] < 1e-10
    comm.Barrier()
    res = read_result(out / "result.h5")
    prof = res["groups"]["profile"]
    assert prof["T_star"].shape == (scene.section("column").profile_points, 1)
    assert np.allclose(res["z"], summary["profiles"]["z_star"])
    assert prof["T_star"][0, 0] == pytest.approx(summary["T0_star"], rel=1e-10)
    assert prof["phi"][0, 0] == pytest.approx(summary["phi0"], rel=1e-10)
    assert res["attrs"]["model"] == "scaled_column"
    with h5py.File(out / "result.h5") as f:
        assert f["grid/z"].attrs["units"] != "m"


@pytest.mark.serial_only
def test_cli_run_serial_and_two_ranks(tmp_path):
    scene = ROOT / "configs" / "ch7_column_N1_Fr4.yaml"
    one = run_granpetsc(scene, tmp_path / "one")
    two = run_granpetsc(scene, tmp_path / "two", ranks=2)
    for key in SUMMARY_KEYS:
        assert one[key] == two[key]
    assert one["model"] == "scaled_column" and two["ranks"] == 2
    for name in ("result.h5", "result.xdmf", "scene.yaml", "run.log", "summary.json"):
        assert (tmp_path / "one" / name).exists()
    assert load_scene(tmp_path / "one" / "scene.yaml").section("column") == load_scene(scene).section("column")


@pytest.mark.serial_only
@pytest.mark.parametrize("command", ["run", "check"])
def test_cli_invalid_column_exits_2_naming_the_key(tmp_path, granpetsc_exe, command):
    path = write_scene(tmp_path, column(gravity="sideways"))
    out = tmp_path / "out"
    args = [str(granpetsc_exe), command, str(path)] + (["-o", str(out)] if command == "run" else [])
    proc = subprocess.run(args, capture_output=True, text=True, env=mpi_env())
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert err.startswith("granpetsc: error: column.gravity:") and "physical, literal" in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (out / "summary.json").exists()


@pytest.mark.serial_only
def test_cli_check_prints_the_column(granpetsc_exe):
    proc = subprocess.run([str(granpetsc_exe), "check", str(ROOT / "configs" / "ch7_scaling.yaml")],
                          capture_output=True, text=True, env=mpi_env())
    assert proc.returncode == 0, proc.stderr
    assert "N* = 1, Fr = 4, e = 0.85, a = 5.31" in proc.stdout and "gravity physical" in proc.stdout
