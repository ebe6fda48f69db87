"""The real `granpetsc` command on malformed input: exit 2, the key named, no traceback, nothing written.

Also the exit codes of `run` for a solver failure (3) and an internal error (1), and the outputs of a
successful run, using the small fake models below, registered for the subprocess as entry points
``test_ok``, ``test_failing``, ``test_buggy`` of ``granpetsc.models`` by a dist-info directory on
PYTHONPATH (:func:`fake_models_path`): a scene names plugins by registered names only.
"""

import copy
import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import delete_key as _delete, set_key as _set, write_scene

from granpetsc.errors import SolverError

pytestmark = pytest.mark.serial_only

HERE = Path(__file__).resolve().parent


# ----------------------------------------------------------------------------- fake models


class OkModel:
    """Writes nothing; reports the PETSc options it sees."""

    def __init__(self, scene, comm=None):
        from granpetsc.config import build_closure, build_walls

        self.scene, self.comm = scene, comm
        build_closure(scene)
        build_walls(scene)

    def run(self, outdir):
        from petsc4py import PETSc

        opts = PETSc.Options()
        Path(outdir, "result.h5").write_bytes(b"")
        return {
            "status": "end_time",
            "ts_type": opts.getString("ts_type", None),
            "snes_rtol": opts.getString("snes_rtol", None),
            "outdir_exists": Path(outdir).is_dir(),
        }


class FailingModel(OkModel):
    def run(self, outdir):
        raise SolverError("time step collapsed to 1e-12 s at t = 0.01 s (phi > 0.64 near the base)")


class BuggyModel(OkModel):
    def run(self, outdir):
        return {"x": 1 / 0}


class RejectingModel(OkModel):
    """Finds an input error only while running, after writing a partial file."""

    def run(self, outdir):
        from granpetsc.errors import InputError

        Path(outdir, "partial.h5").write_bytes(b"x")
        raise InputError("the initial state is not valid for this grid", key="numerics.grid")


# ----------------------------------------------------------------------------- helpers


FAKE_MODELS = {"test_ok": "OkModel", "test_failing": "FailingModel", "test_buggy": "BuggyModel",
               "test_rejecting": "RejectingModel"}


def fake_models_path(root: Path) -> Path:
    """A directory holding the dist-info of a tiny distribution registering :data:`FAKE_MODELS`
    (importlib.metadata finds it on sys.path, as it finds an installed package)."""
    info = Path(root) / "granpetsc_test_models-0.0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: granpetsc-test-models\nVersion: 0.0\n")
    (info / "entry_points.txt").write_text(
        "[granpetsc.models]\n" + "".join(f"{n} = test_cli_errors:{c}\n" for n, c in FAKE_MODELS.items()))
    return Path(root)


_FAKE_ROOT = None


def _env():
    global _FAKE_ROOT
    if _FAKE_ROOT is None:
        import atexit
        import shutil
        import tempfile

        _FAKE_ROOT = fake_models_path(tempfile.mkdtemp(prefix="granpetsc-test-models-"))
        atexit.register(shutil.rmtree, _FAKE_ROOT, True)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), str(_FAKE_ROOT),
                                                      env.get("PYTHONPATH", "")]))
    env.pop("GRANPETSC_DEBUG", None)
    env["OMP_NUM_THREADS"] = "1"
    return env


def granpetsc(exe, *args, cwd=None, env=None):
    return subprocess.run(
        [str(exe), *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd, env=env or _env()
    )




MALFORMED = [
    ("unknown-key", _set("grains.colour", "red"), "grains.colour"),
    ("typo-section", _set("numerics.gird", [8, 8]), "numerics.gird"),
    ("missing-key", _delete("grains.diameter"), "grains.diameter"),
    ("bool-not-number", _set("grains.mass", True), "grains.mass"),
    ("negative-size", _set("cell.radius", -4.5e-3), "cell.radius"),
    ("zero-count", _set("grains.count", 0), "grains.count"),
    ("restitution", _set("grains.restitution", 1.3), "grains.restitution"),
    ("wall-restitution", _set("walls.side.restitution", 0.0), "walls.side.restitution"),
    ("grid", _set("numerics.grid", [16, 1]), "numerics.grid"),
    ("bad-unit", _set("cell.height", "8 parsecs"), "cell.height"),
    ("does-not-fit", _set("cell.height", "4d"), "cell.height"),
    ("diameter-vs-radius", _set("cell.radius", "0.5d"), "cell.radius"),
    ("unknown-plugin", _set("walls.base.model", "richmann"), "walls.base.model"),
    ("unaccepted-param", _set("walls.lid.restitution", 0.9), "walls.lid.restitution"),
    ("plugin-rejects", _set("forcing.frequency", -1.0), "forcing.frequency"),
    ("unknown-model", _set("model", "kinetic_3d"), "model"),
]


def _check_failure(proc, key):
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("granpetsc: error: ")
    if key:
        assert f"{key}:" in proc.stderr
    assert proc.stdout == ""


# ----------------------------------------------------------------------------- malformed scenes


@pytest.mark.parametrize("mutate, key", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_check_malformed(granpetsc_exe, tmp_path, scene_dict, mutate, key):
    mutate(scene_dict)
    proc = granpetsc(granpetsc_exe, "check", write_scene(tmp_path, scene_dict))
    _check_failure(proc, key)


@pytest.mark.parametrize("mutate, key", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_run_malformed_creates_nothing(granpetsc_exe, tmp_path, scene_dict, mutate, key):
    mutate(scene_dict)
    scene = write_scene(tmp_path, scene_dict)
    outdir = tmp_path / "out" / "run1"
    proc = granpetsc(granpetsc_exe, "run", scene, "-o", outdir, "-ts_type", "bdf", cwd=tmp_path)
    _check_failure(proc, key)
    assert not outdir.exists()
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "text, needle",
    [
        ("model: kinetic_rz\ngrains: {count: 110, diameter: 2e-3\ncell: {}\n", "line 3"),
        ("- just\n- a list\n", "top level"),
        ("", "top level"),
        ("grains: {count: 1}\ngrains: {count: 2}\n", "duplicate key 'grains'"),
    ],
    ids=["syntax", "list", "empty", "duplicate"],
)
def test_run_unreadable_yaml(granpetsc_exe, tmp_path, text, needle):
    scene = tmp_path / "bad.yaml"
    scene.write_text(text)
    outdir = tmp_path / "outdir"
    for cmd in (["check", scene], ["run", scene, "-o", outdir]):
        proc = granpetsc(granpetsc_exe, *cmd, cwd=tmp_path)
        _check_failure(proc, None)
        assert needle in proc.stderr
    assert not outdir.exists()


def test_run_missing_scene_file(granpetsc_exe, tmp_path):
    proc = granpetsc(granpetsc_exe, "run", tmp_path / "nope.yaml", cwd=tmp_path)
    _check_failure(proc, None)
    assert "not found" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_run_bad_set_path(granpetsc_exe, tmp_path, scene_file):
    outdir = tmp_path / "o"
    proc = granpetsc(granpetsc_exe, "run", scene_file, "-o", outdir, "--set", "grains.count.x=3")
    _check_failure(proc, "grains.count.x")
    proc = granpetsc(granpetsc_exe, "run", scene_file, "-o", outdir, "--set", "walls.base.restitutio=0.7")
    _check_failure(proc, "walls.base.restitutio")
    assert not outdir.exists()


def test_usage_errors(granpetsc_exe, tmp_path):
    for args in ([], ["frobnicate"], ["check"], ["run"], ["check", "x.yaml", "--sett", "a=1"]):
        proc = granpetsc(granpetsc_exe, *args, cwd=tmp_path)
        _check_failure(proc, None)
        assert "usage" in proc.stderr.lower()
    assert not (tmp_path / "out").exists()


def test_check_valid_scene(granpetsc_exe, scene_file):
    proc = granpetsc(granpetsc_exe, "check", scene_file, "--set", "numerics.grid=[8,32]")
    assert proc.returncode == 0, proc.stderr
    assert "scene OK" in proc.stdout and "8 x 32" in proc.stdout
    assert proc.stderr == ""


def test_check_dump_round_trips(granpetsc_exe, tmp_path, scene_file):
    proc = granpetsc(granpetsc_exe, "check", scene_file, "--dump")
    assert proc.returncode == 0, proc.stderr
    resolved = yaml.safe_load(proc.stdout.split("---\n", 1)[1])
    again = granpetsc(granpetsc_exe, "check", write_scene(tmp_path, resolved, "resolved.yaml"), "--dump")
    assert again.returncode == 0, again.stderr
    assert yaml.safe_load(again.stdout.split("---\n", 1)[1]) == resolved


def test_debug_env_shows_traceback(granpetsc_exe, tmp_path, scene_dict):
    scene_dict["grains"]["count"] = -1
    env = _env()
    env["GRANPETSC_DEBUG"] = "1"
    proc = granpetsc(granpetsc_exe, "check", write_scene(tmp_path, scene_dict), env=env)
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr and "grains.count:" in proc.stderr


# ----------------------------------------------------------------------------- run with fake models


def _fake_scene(tmp_path, scene_dict, model):
    d = copy.deepcopy(scene_dict)
    d["model"] = {v: k for k, v in FAKE_MODELS.items()}[model]
    d["numerics"]["petsc"] = {"ts_type": "rk", "snes_rtol": 1e-6}
    return write_scene(tmp_path, d, "fake.yaml")


def test_run_success_outputs(granpetsc_exe, tmp_path, scene_dict):
    scene = _fake_scene(tmp_path, scene_dict, "OkModel")
    proc = granpetsc(granpetsc_exe, "run", scene, "-ts_type", "bdf", "--set", "numerics.cycles=3", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    outdir = tmp_path / "out" / "fake"  # default out/<scene stem>
    summary = json.loads((outdir / "summary.json").read_text())
    assert summary["status"] == "end_time"
    assert summary["ts_type"] == "bdf"  # command line beats numerics.petsc
    assert float(summary["snes_rtol"]) == pytest.approx(1e-6)  # scene option applied
    assert summary["ranks"] == 1 and summary["wall_time_s"] >= 0
    assert summary["model"] == "test_ok"
    resolved = yaml.safe_load((outdir / "scene.yaml").read_text())
    assert resolved["numerics"]["cycles"] == 3
    assert resolved["cell"]["height"] == pytest.approx(8 * 2.04e-3)
    assert (outdir / "run.log").read_text().strip()
    assert not [p.name for p in outdir.iterdir() if p.name.startswith(".")]  # no temp files left


def test_run_solver_failure_exit_3(granpetsc_exe, tmp_path, scene_dict):
    scene = _fake_scene(tmp_path, scene_dict, "FailingModel")
    outdir = tmp_path / "o"
    proc = granpetsc(granpetsc_exe, "run", scene, "-o", outdir)
    assert proc.returncode == 3, proc.stderr
    assert "time step collapsed" in proc.stderr and "Traceback" not in proc.stderr
    assert "solver failed" in (outdir / "run.log").read_text()
    assert not (outdir / "summary.json").exists()


def test_run_internal_error_exit_1(granpetsc_exe, tmp_path, scene_dict):
    scene = _fake_scene(tmp_path, scene_dict, "BuggyModel")
    proc = granpetsc(granpetsc_exe, "run", scene, "-o", tmp_path / "o")
    assert proc.returncode == 1
    assert "internal error" in proc.stderr and "ZeroDivisionError" in proc.stderr
    assert "Traceback" not in proc.stderr
