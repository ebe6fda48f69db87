"""``granpetsc plot`` and the default PNGs of a run (issue 10 §4); ``sweep collect`` of a sweep
directory made by hand (no runs)."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, mpi_env

from granpetsc.config import load_scene
from granpetsc.plot import figures
from granpetsc.sweep import collect, state
from granpetsc.sweep.spec import load_sweep, validate_points

SMOKE = ROOT / "configs" / "smoke.yaml"
PNG = b"\x89PNG\r\n\x1a\n"


def is_png(path):
    return Path(path).is_file() and Path(path).read_bytes()[:8] == PNG


def granpetsc(*args):
    exe = str(Path(sys.executable).with_name("granpetsc"))
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, env=mpi_env(),
                          cwd=ROOT, timeout=600)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot") / "run"
    proc = granpetsc("run", SMOKE, "-o", out, "--set", "numerics.cycles=1",
                     "--set", "numerics.min_cycles=1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.mark.serial_only
def test_a_run_writes_the_default_plots(smoke_run):
    for name in figures.DEFAULT_PLOTS.values():
        assert is_png(smoke_run / name), name


@pytest.mark.serial_only
def test_output_plots_false_writes_none(tmp_path):
    out = tmp_path / "run"
    proc = granpetsc("run", SMOKE, "-o", out, "--set", "numerics.cycles=1", "--set",
                     "numerics.min_cycles=1", "--set", "output.plots=false")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not list(out.glob("*.png"))
    assert yaml.safe_load((out / "scene.yaml").read_text())["output"]["plots"] is False


@pytest.mark.serial_only
@pytest.mark.parametrize("what, extra", [("profiles", ()), ("fields", ("--phase", "3")),
                                         ("timeseries", ())])
def test_plot_command_one_figure(smoke_run, tmp_path, what, extra):
    png = tmp_path / f"{what}.png"
    proc = granpetsc("plot", smoke_run, "--what", what, *extra, "-o", png)
    assert proc.returncode == 0, proc.stderr
    assert is_png(png) and f"wrote {png}" in proc.stdout


@pytest.mark.serial_only
def test_plot_errors_exit_2(smoke_run, tmp_path):
    assert granpetsc("plot", tmp_path / "nothing").returncode == 2
    bad = granpetsc("plot", smoke_run, "--what", "fields", "--phase", "99")
    assert bad.returncode == 2 and "--phase 99" in bad.stderr
    assert granpetsc("plot", smoke_run, "--what", "sweep").returncode == 2


def test_vorticity_of_solid_body_rotation_like_shear():
    f = figures.Fields.__new__(figures.Fields)
    f.d = 1.0 / 9.81          # so that sqrt(g d) = 1 and lengths are in units of d * 9.81
    f.r = (pytest.importorskip("numpy").arange(4) + 0.5) * f.d
    f.z = (pytest.importorskip("numpy").arange(6) + 0.5) * f.d
    import numpy as np

    R, Z = np.meshgrid(f.r / f.d, f.z / f.d)
    w = figures.vorticity_star(f, u=2.0 * Z, v=-4.0 * R)   # du/dz = 2, dv/dr = -4
    assert np.allclose(w, 0.5 * (2.0 + 4.0))


# ----------------------------------------------------------------------------- sweep directory


def fake_sweep(tmp_path, parameters, mode="product"):
    """A sweep directory whose points look finished: scene.yaml of each point and a summary whose
    base.T_star is a function of the parameters."""
    spec = {"scene": str(SMOKE), "parameters": parameters, "mode": mode}
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text(yaml.safe_dump(spec, sort_keys=False))
    sweep = load_sweep(sweep_file)
    validate_points(sweep)
    out = tmp_path / "out"
    out.mkdir()
    state.write_manifest(out, sweep)
    for p in sweep.points[:-1]:           # the last point is still to do
        d = out / p.dirname
        d.mkdir()
        scene = load_scene(sweep.scene, p.overrides)
        (d / "scene.yaml").write_text(scene.to_yaml())
        value = sum(float(v) for v in p.values.values())
        (d / "summary.json").write_text(json.dumps(
            {"status": "periodic", "model": "kinetic_rz", "base": {"T_star": value, "phi": 0.5},
             "profiles": {"z_star": [0.5], "T_star": [value]}, "wall_time_s": 1.0}))
    return sweep, out


def test_collect_writes_table_and_dataset(tmp_path):
    sweep, out = fake_sweep(tmp_path, {"grains.restitution": [0.6, 0.8],
                                       "forcing.amplitude": [1.0e-3, 2.0e-3, 3.0e-3]})
    collect.collect(out, out=lambda s: None)
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [r["status"] for r in rows] == ["done"] * 5 + ["todo"]
    assert rows[0]["base.T_star"] == repr(0.6 + 1.0e-3) and rows[-1]["base.T_star"] == ""
    assert "profiles.z_star" not in rows[0]          # lists are not scalars
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds["base.T_star"].dims == ("grains.restitution", "forcing.amplitude")
        assert float(ds["base.T_star"].sel({"grains.restitution": 0.8, "forcing.amplitude": 1e-3})) \
            == pytest.approx(0.801)
        assert bool(ds["base.T_star"].isnull()[-1, -1])


def test_collect_zip_sweep_has_a_point_dimension(tmp_path):
    _, out = fake_sweep(tmp_path, {"grains.restitution": [0.6, 0.7, 0.8],
                                   "forcing.amplitude": [1.0e-3, 2.0e-3, 3.0e-3]}, mode="zip")
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(collect.write_dataset(out)) as ds:
        assert ds["base.T_star"].dims == ("point",)
        assert list(ds["grains.restitution"].values) == [0.6, 0.7, 0.8]


@pytest.mark.parametrize("parameters", [{"grains.restitution": [0.6, 0.7, 0.8]},
                                        {"grains.restitution": [0.6, 0.8],
                                         "forcing.amplitude": [1.0e-3, 2.0e-3]}])
def test_sweep_figure_line_or_map(tmp_path, parameters):
    _, out = fake_sweep(tmp_path, parameters)
    path = figures.sweep(out, tmp_path / "sweep.png", y="base.T_star")
    assert is_png(path)
    assert is_png(figures.sweep(out))                 # default y: a base value
