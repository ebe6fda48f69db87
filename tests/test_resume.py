"""Checkpoint and resume of kinetic_rz runs (issue 10 §2, issue 9's continuum signal state).

A run resumed from the checkpoint written at the end of a drive cycle repeats the uninterrupted
run: summary.json and result.h5 agree to 1e-10 relative (wall times aside), serially and on two
ranks; SIGTERM writes a checkpoint from which ``--resume`` finishes; ``--resume`` refuses a
missing, corrupt or foreign checkpoint (exit 2, nothing written).

The in-process test runs serially and under ``mpiexec -n 2``; the command-line tests spawn their
own processes (``serial_only``).
"""

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import ROOT, SCENE_38HZ, mpi_env

SMOKE = ROOT / "configs" / "smoke.yaml"
#: four cycles of the smoke scene (configs/smoke.yaml runs two)
FOUR_CYCLES = ["--set", "numerics.cycles=4", "--set", "numerics.min_cycles=4"]
#: the same on a 16 × 64 grid (still solved on one rank), ~1 s a cycle: long enough for a signal
#: to arrive mid-run (the 4 × 16 smoke grid runs its four cycles in under a second)
FOUR_SLOW_CYCLES = [*FOUR_CYCLES, "--set", "numerics.grid=[16,64]"]
RTOL = 1e-10
#: summary keys that may differ between an uninterrupted and a resumed run
UNCOMPARED = ("wall_time_s", "resumed_from_step")
#: summary keys that are round-off residuals (|N1 − N0|/N0 ~ 1e-14): compared absolutely, since
#: the last bits of a parallel LU (MUMPS schedules dynamically) may differ from run to run
ROUNDOFF = {"relative_drift": 1e-12}


# ----------------------------------------------------------------------------- comparison helpers

def _close(a, b, where):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) - set(UNCOMPARED) == set(b) - set(UNCOMPARED), where
        for k in a:
            if k not in UNCOMPARED:
                _close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(a, (bool, str)) or a is None:
        assert a == b, (where, a, b)
    elif where.rsplit(".", 1)[-1] in ROUNDOFF:
        assert abs(a - b) <= ROUNDOFF[where.rsplit(".", 1)[-1]], (where, a, b)
    else:
        assert abs(a - b) <= RTOL * max(abs(a), abs(b)), (where, a, b)


def assert_summaries_equal(a, b):
    _close(a, b, "summary")


def assert_results_equal(path_a, path_b):
    """Every dataset and attribute of two result.h5 files within RTOL (relative to the dataset's
    largest magnitude)."""
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        assert sorted(names_a) == sorted(names_b)
        for name in ["/", *names_a]:
            oa, ob = fa[name], fb[name]
            assert sorted(oa.attrs) == sorted(ob.attrs), name
            for k in oa.attrs:
                va, vb = oa.attrs[k], ob.attrs[k]
                if np.asarray(va).dtype.kind in "fi":
                    np.testing.assert_allclose(vb, va, rtol=RTOL, atol=0, err_msg=f"{name}@{k}")
                else:
                    assert np.array_equal(np.asarray(va), np.asarray(vb)), (name, k)
            if isinstance(oa, h5py.Dataset):
                a, b = oa[()], ob[()]
                assert a.shape == b.shape, name
                scale = float(np.max(np.abs(a))) if a.size else 0.0
                assert float(np.max(np.abs(a - b), initial=0.0)) <= RTOL * scale, name


# ----------------------------------------------------------------------------- in-process


def _as_version_3(path, scene):
    """Rewrite checkpoint ``path`` in place in the layout of version 3: one attribute per value
    (None as NaN), a table's columns as datasets ``<table>/<column>``, the YAML scene hash."""
    from granpetsc.hydro import checkpoint

    with h5py.File(path, "a") as f:
        groups = [f] + [obj for obj in _h5_objects(f) if isinstance(obj, h5py.Group)]
        for g in groups:
            if checkpoint.GROUP_ATTRS not in g.attrs:
                continue
            values = json.loads(g.attrs[checkpoint.GROUP_ATTRS])
            del g.attrs[checkpoint.GROUP_ATTRS]
            for key, value in values.items():
                if key.endswith("_columns"):
                    table = g[key[:-len("_columns")]]
                    rows, name = table[()], table.name
                    del f[name]
                    for column, row in zip(value, rows):
                        f[f"{name}/{column}"] = row
                    continue
                g.attrs[key] = np.nan if value is None else value
        f.attrs["version"] = 3
        f.attrs["scene_sha256"] = checkpoint.yaml_scene_hash(scene)


def _h5_objects(f):
    found = []
    f.visititems(lambda name, obj: found.append(obj))
    return found


@pytest.mark.parametrize("layout", ["current", "version_3"])
def test_resume_from_cycle_end_repeats_the_run(tmp_path, layout):
    """A checkpoint written at the end of cycle 2 of a 4-cycle run, resumed by a fresh model,
    gives the uninterrupted run's summary and result.h5 (serially and on every rank count),
    also from the same checkpoint in the layout of version 3 (what earlier releases wrote)."""
    from mpi4py import MPI

    from granpetsc.config import scene_from_dict
    from granpetsc.hydro import checkpoint
    from granpetsc.hydro.model import KineticRZModel
    from granpetsc.simulation.continuum import ContinuumSimulation

    comm = MPI.COMM_WORLD
    base = Path(comm.bcast(str(tmp_path), root=0))
    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"].update({"cycles": 4, "min_cycles": 4})
    ref_dir, resumed_dir = base / "ref", base / "resumed"
    if comm.rank == 0:
        ref_dir.mkdir()
        resumed_dir.mkdir()
    comm.barrier()
    kept = []

    class Keeping(ContinuumSimulation):
        """Keeps a copy of the checkpoint written at the end of cycle 2."""

        def write_checkpoint(self, X, t, step, dt, reason, newton_iterations=None):
            path = super().write_checkpoint(X, t, step, dt, reason, newton_iterations)
            if reason == "cycle_end" and self.tracker.cycles_run == 2 and not kept:
                if comm.rank == 0:
                    shutil.copy(path, resumed_dir / checkpoint.CHECKPOINT)
                    if layout == "version_3":
                        _as_version_3(resumed_dir / checkpoint.CHECKPOINT, self.scene)
                kept.append(step)
                comm.barrier()
            return path

    ref = Keeping(KineticRZModel(scene_from_dict(copy.deepcopy(d))), str(ref_dir)).run()
    assert kept and ref["cycles_run"] == 4
    resumed = KineticRZModel(scene_from_dict(copy.deepcopy(d))).run(
        str(resumed_dir), resume=str(resumed_dir / checkpoint.CHECKPOINT))
    assert resumed["resumed_from_step"] == kept[0] and resumed["steps"] == ref["steps"]
    assert_summaries_equal(ref, resumed)
    comm.barrier()
    if comm.rank == 0:
        assert_results_equal(ref_dir / "result.h5", resumed_dir / "result.h5")


def test_checkpoint_refuses_another_scene(tmp_path):
    """The scene hash ties a checkpoint to its resolved scene (any key but
    output.checkpoint_interval_s)."""
    from granpetsc.config import scene_from_dict
    from granpetsc.errors import InputError
    from granpetsc.hydro import checkpoint

    d = copy.deepcopy(SCENE_38HZ)
    a = scene_from_dict(copy.deepcopy(d))
    d["output"]["checkpoint_interval_s"] = 60.0
    assert checkpoint.scene_hash(scene_from_dict(copy.deepcopy(d))) == checkpoint.scene_hash(a)
    d["grains"]["restitution"] = 0.7
    assert checkpoint.scene_hash(scene_from_dict(d)) != checkpoint.scene_hash(a)
    with pytest.raises(InputError, match="no checkpoint"):
        checkpoint.check(str(tmp_path / "none.h5"), a)


def test_scene_hash_of_what_yaml_allows():
    """The scene hash takes what a YAML scene may hold (sets, integer and string keys side by
    side, tuples, numpy numbers) and does not depend on the order of keys or of a set's items."""
    from types import SimpleNamespace

    from granpetsc.hydro import checkpoint

    def scene(d):
        return SimpleNamespace(to_dict=lambda: d)

    a = {"walls": {"base": {"tags": {"b", "a", "c"}, 1: "x", "k": (1, 2)}},
         "grains": {"count": np.int64(3), "e": np.float64(0.5)}}
    b = {"grains": {"e": 0.5, "count": 3},
         "walls": {"base": {"k": [1, 2], 1: "x", "tags": {"c", "a", "b"}}}}
    assert checkpoint.scene_hash(scene(a)) == checkpoint.scene_hash(scene(b))
    b["grains"]["e"] = 0.6
    assert checkpoint.scene_hash(scene(a)) != checkpoint.scene_hash(scene(b))


def test_checkpoint_before_version_4_is_checked_by_its_yaml_hash(tmp_path):
    """A version-3 checkpoint carries the hash of the scene's YAML text: --resume still accepts
    it for its own scene and refuses it for another; a version-4 one needs the JSON hash."""
    from granpetsc.config import scene_from_dict
    from granpetsc.errors import InputError
    from granpetsc.hydro import checkpoint

    scene = scene_from_dict(copy.deepcopy(SCENE_38HZ))
    d = copy.deepcopy(SCENE_38HZ)
    d["grains"]["restitution"] = 0.7
    other = scene_from_dict(d)
    assert checkpoint.yaml_scene_hash(scene) != checkpoint.scene_hash(scene)
    path = tmp_path / "checkpoint.h5"
    for version, digest in ((3, checkpoint.yaml_scene_hash(scene)),
                            (4, checkpoint.scene_hash(scene))):
        with h5py.File(path, "w") as f:
            f.create_dataset("state", data=np.zeros((2, 2, 4)))
            for key in checkpoint.ATTRS:
                f.attrs[key] = 0
            f.attrs.update({"format": checkpoint.FORMAT, "version": version,
                            "scene_sha256": digest, "status": "ok"})
        assert checkpoint.check(str(path), scene)["version"] == version
        with pytest.raises(InputError, match="another scene"):
            checkpoint.check(str(path), other)
    with h5py.File(path, "a") as f:
        f.attrs["version"] = 3              # a JSON hash under the old version: refused
    with pytest.raises(InputError, match="another scene"):
        checkpoint.check(str(path), scene)


# ----------------------------------------------------------------------------- command line


def _exe():
    return str(Path(sys.executable).with_name("granpetsc"))


def _cmd(args, ranks):
    cmd = [_exe(), *map(str, args)]
    if ranks > 1:
        cmd = [shutil.which("mpiexec") or "mpiexec", "-n", str(ranks), *cmd]
    return cmd


def _run(args, ranks=1):
    return subprocess.run(_cmd(args, ranks), capture_output=True, text=True, env=mpi_env(),
                          cwd=ROOT, timeout=900)


def _start(args, ranks=1):
    return subprocess.Popen(_cmd(args, ranks), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=mpi_env(), cwd=ROOT, start_new_session=True)


def _checkpoint_cycles(path):
    """cycles_run of the checkpoint at ``path`` (-1 if there is none yet)."""
    from granpetsc.hydro import checkpoint

    try:
        with h5py.File(path, "r") as f:
            return int(checkpoint.group_attrs(f["tracker"])["cycles_run"])
    except (OSError, KeyError):
        return -1


def _wait_for_cycles(path, proc, cycles, timeout=600):
    end = time.time() + timeout
    while time.time() < end:
        assert proc.poll() is None, proc.communicate()
        if _checkpoint_cycles(path) >= cycles:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not reach cycle {cycles}")


def _summary(outdir):
    return json.loads((Path(outdir) / "summary.json").read_text())


@pytest.mark.serial_only
@pytest.mark.parametrize("ranks", [1, 2])
def test_kill9_in_third_cycle_then_resume(tmp_path, ranks):
    """kill -9 while the run is in its 3rd cycle (the checkpoint shows 2 closed cycles); --resume
    finishes it with the uninterrupted run's summary and result.h5 (≤ 1e-10 relative)."""
    extra = [*FOUR_CYCLES]
    if ranks > 1:  # the smoke grid is small: let both ranks work
        extra += ["--set", "numerics.min_cells_per_rank=16"]
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    proc = _start(["run", SMOKE, "-o", cut, *extra], ranks)
    try:
        _wait_for_cycles(cut / "checkpoint.h5", proc, 2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=60)
    assert not (cut / "summary.json").exists()
    assert _checkpoint_cycles(cut / "checkpoint.h5") == 2
    done = _run(["run", SMOKE, "-o", ref, *extra], ranks)
    assert done.returncode == 0, done.stderr[-3000:]
    again = _run(["run", SMOKE, "-o", cut, "--resume", *extra], ranks)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "resumed from" in again.stdout
    a, b = _summary(ref), _summary(cut)
    assert b["resumed_from_step"] > 0 and a["ranks"] == b["ranks"] == ranks
    assert a.get("solved_on_ranks", ranks) == ranks
    assert_summaries_equal(a, b)
    assert_results_equal(ref / "result.h5", cut / "result.h5")


def _reason(path):
    try:
        with h5py.File(path, "r") as f:
            return str(f.attrs["reason"])
    except (OSError, KeyError):
        return None


@pytest.mark.serial_only
def test_sigterm_writes_checkpoint_that_resumes(tmp_path):
    """Wall-clock checkpoints within a cycle (output.checkpoint_interval_s); SIGTERM: exit 143,
    one line naming checkpoint.h5, recorded in run.log; --resume from it (without the interval:
    that key is not part of the scene hash) finishes the run (exit 0, summary.json written)."""
    out = tmp_path / "o"
    proc = _start(["run", SMOKE, "-o", out, *FOUR_SLOW_CYCLES, "--set",
                   "output.checkpoint_interval_s=0.2"])
    _wait_for_cycles(out / "checkpoint.h5", proc, 1)
    end = time.time() + 120
    while _reason(out / "checkpoint.h5") != "interval" and time.time() < end:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    assert _reason(out / "checkpoint.h5") == "interval"
    os.kill(proc.pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert stderr.strip().splitlines() == [stderr.strip()], stderr
    assert f"the state is in {out / 'checkpoint.h5'}" in stderr and "Traceback" not in stderr
    assert "interrupted by SIGTERM" in (out / "run.log").read_text()
    assert _reason(out / "checkpoint.h5") == "signal"
    assert not (out / "summary.json").exists() and not (out / ".granpetsc.lock").exists()
    again = _run(["run", SMOKE, "-o", out, "--resume", *FOUR_SLOW_CYCLES])
    assert again.returncode == 0, again.stderr[-3000:]
    s = _summary(out)
    assert s["cycles_run"] == 4 and s["status"] == "end_time" and s["resumed_from_step"] > 0
    log = (out / "run.log").read_text()
    assert "interrupted by SIGTERM" in log and "resumed from" in log


@pytest.mark.serial_only
def test_sigint_two_ranks_one_working(tmp_path):
    """The smoke grid is solved on one of two ranks; mpiexec turns SIGINT into SIGTERM of both:
    the working rank saves the state, the waiting one (deferred) raises the same interruption,
    said once; --resume then finishes on two ranks."""
    out = tmp_path / "o"
    proc = _start(["run", SMOKE, "-o", out, *FOUR_SLOW_CYCLES], ranks=2)
    _wait_for_cycles(out / "checkpoint.h5", proc, 1)
    os.kill(proc.pid, signal.SIGINT)  # mpiexec forwards SIGTERM to the ranks
    _, stderr = proc.communicate(timeout=120)
    assert stderr.count("interrupted by SIGTERM at t = ") == 1, stderr
    assert f"the state is in {out / 'checkpoint.h5'}" in stderr and "Traceback" not in stderr
    assert "interrupted by SIGTERM" in (out / "run.log").read_text()
    again = _run(["run", SMOKE, "-o", out, "--resume", *FOUR_SLOW_CYCLES], ranks=2)
    assert again.returncode == 0, again.stderr[-3000:]
    s = _summary(out)
    assert s["cycles_run"] == 4 and s["solved_on_ranks"] == 1 and s["ranks"] == 2


def _refused(proc, *needles):
    text = proc.stdout + proc.stderr
    assert proc.returncode == 2, text
    assert proc.stderr.startswith("granpetsc: error: ") and proc.stderr.count("\n") == 1, text
    assert "Traceback" not in text
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)


def _listing(directory):
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in Path(directory).iterdir()}


@pytest.mark.serial_only
def test_resume_refusals_write_nothing(tmp_path):
    """--resume refuses: a missing OUTDIR/checkpoint, a corrupt one, one of another scene, and
    --overwrite with it; each exit 2 with the fix named and OUTDIR left as it was."""
    missing = tmp_path / "nothing"
    _refused(_run(["run", SMOKE, "-o", missing, "--resume"]), "no checkpoint", "without --resume")
    assert not missing.exists()
    _refused(_run(["run", ROOT / "configs" / "dem_smoke.yaml", "-o", missing, "--resume"]),
             "there is no checkpoint", "without --resume")
    assert not missing.exists()
    _refused(_run(["run", ROOT / "configs" / "edmd_smoke.yaml", "-o", missing, "--resume"]),
             "holds no checkpoint of an edmd run", "without --resume")
    assert not missing.exists()
    out = tmp_path / "o"
    done = _run(["run", SMOKE, "-o", out, "--set", "numerics.cycles=1", "--set",
                 "numerics.min_cycles=1"])
    assert done.returncode == 0, done.stderr[-3000:]
    before = _listing(out)
    _refused(_run(["run", SMOKE, "-o", out, "--resume", "--set", "numerics.cycles=1", "--set",
                   "numerics.min_cycles=1", "--set", "grains.restitution=0.7"]),
             "another scene", "scene.yaml")
    assert _listing(out) == before
    _refused(_run(["run", SMOKE, "-o", out, "--resume", "--overwrite"]), "--overwrite")
    assert _listing(out) == before
    (out / "checkpoint.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"garbage" * 100)
    before = _listing(out)
    _refused(_run(["run", SMOKE, "-o", out, "--resume", "--set", "numerics.cycles=1", "--set",
                   "numerics.min_cycles=1"]), "unreadable", "without --resume")
    assert _listing(out) == before


@pytest.mark.parametrize("value", [0, -5.0, "often", True, float("inf")])
def test_checkpoint_interval_validated(value):
    """output.checkpoint_interval_s: a positive number of wall seconds, or null."""
    from granpetsc.config import scene_from_dict
    from granpetsc.errors import InputError

    d = copy.deepcopy(SCENE_38HZ)
    d["output"]["checkpoint_interval_s"] = value
    with pytest.raises(InputError, match="output.checkpoint_interval_s"):
        scene_from_dict(d)
    d["output"]["checkpoint_interval_s"] = None
    assert scene_from_dict(copy.deepcopy(d)).output.checkpoint_interval_s is None
    d["output"]["checkpoint_interval_s"] = 30
    assert scene_from_dict(d).output.checkpoint_interval_s == 30.0
