"""Run control of the ``edmd`` model: SIGTERM and ``numerics.wall_time_limit_s`` leave resumable
checkpoints, ``granpetsc run --resume`` continues them bit for bit, a sweep continues them."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from mpi4py import MPI

from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError
from granpetsc_edmd.model import EDMDModel, checkpoint_name

from conftest import ROOT, LimitAfter, mpi_env, scene_with, shared_dir

SMOKE = ROOT / "configs" / "edmd_smoke.yaml"
EXE = str(Path(sys.executable).with_name("granpetsc"))


def smoke_dict(**edmd):
    return scene_with(SMOKE, "edmd", **edmd)


def same_run(a, b):
    """Two summaries of the same trajectory: profiles, counts, energies, base flux exactly (NaN
    of an empty bin, or null in summary.json, equal to itself)."""
    assert a["profiles"].keys() == b["profiles"].keys()
    for key, value in a["profiles"].items():
        if isinstance(value, list):
            np.testing.assert_array_equal(np.array(value, dtype=float),
                                          np.array(b["profiles"][key], dtype=float))
    assert a["edmd"]["counts"] == b["edmd"]["counts"]
    assert a["energy"] == b["energy"] and a["base"] == b["base"]
    assert a["collisions"] == b["collisions"]


def test_wall_limit_in_the_sampled_part_truncates_and_resumes_bit_for_bit(tmp_path):
    """Stopped after 3 of the 10 sampled tenths (2 realisations, on every rank count): status
    truncated with the outputs of what was sampled, checkpoints written; continued from them
    (``run(..., resume=OUTDIR/checkpoint.h5)``) it equals the uninterrupted run."""
    comm = MPI.COMM_WORLD
    d = smoke_dict(realisations=2)
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    full = EDMDModel(scene_from_dict(d), comm).run(str(a_dir))
    model = EDMDModel(scene_from_dict(d), comm)
    model.wall_limit = LimitAfter(13)            # 10 warm-up tenths, then 3 sampled ones
    cut = model.run(str(b_dir))
    assert cut["status"] == "truncated" and cut["truncated_by"] == "wall_time_limit"
    ran = 2 if comm.size > 1 else 1              # one rank stops before its second realisation
    assert cut["truncated_at_collisions"] == ran * 20_000 + 15_000 * ran
    assert cut["goal_collisions"] == 2 * 70_000 and cut["realisations_complete"] == 0
    assert cut["collisions"] == ran * 15_000 and len(cut["profiles"]["phi"]) == 16
    comm.barrier()
    assert {checkpoint_name(k) for k in range(ran)} <= {p.name for p in b_dir.iterdir()}
    resumed = EDMDModel(scene_from_dict(d), comm).run(str(b_dir), resume=b_dir / "checkpoint.h5")
    assert resumed["status"] == "end_time"
    same_run(resumed, full)


def test_a_limit_after_the_last_piece_leaves_the_run_complete(tmp_path):
    """The smoke run's 20 tenths are 20 pieces and 19 looks: a limit first reached at the 20th
    look (after the run's last piece) does not truncate it."""
    model = EDMDModel(scene_from_dict(smoke_dict()), MPI.COMM_WORLD)
    model.wall_limit = LimitAfter(20)
    s = model.run(str(shared_dir(tmp_path)))
    assert s["status"] == "end_time" and "truncated_by" not in s
    assert model.wall_limit.calls == 1


def test_checkpoint_interval_writes_between_tenths_without_changing_the_run(tmp_path,
                                                                          monkeypatch):
    """output.checkpoint_interval_s (1 ns: due at every look) writes the running realisation's
    checkpoint before every piece, on top of the tenths' ones; the run is the same."""
    comm = MPI.COMM_WORLD
    import granpetsc_edmd.model as M

    plain = EDMDModel(scene_from_dict(smoke_dict()), comm).run(str(shared_dir(tmp_path, "a")))
    monkeypatch.setattr(M, "FIRST_PIECE", 1_000)   # pieces of 1 000 collisions, the fewest
    monkeypatch.setattr(M, "CHECK_SECONDS", 1e-9)
    writes = []
    real = EDMDModel.write_checkpoint
    monkeypatch.setattr(EDMDModel, "write_checkpoint",
                        staticmethod(lambda *a: (writes.append(a[1].collisions), real(*a))))
    d = smoke_dict()
    d["output"] = {"checkpoint_interval_s": 1e-9}
    often = EDMDModel(scene_from_dict(d), comm).run(str(shared_dir(tmp_path, "b")))
    same_run(often, plain)
    between = [c for c in writes if c % 2_000 and (c - 20_000) % 5_000]
    assert len(between) > 10 and len(writes) > 20 + len(between) - 1


def tall_dict(**edmd):
    """The smoke bed under a lid at 40 d: its cells are fitted to the bed after warm-up tenths
    (the first ones, sized by the box average, are too wide), which re-predicts every event."""
    d = smoke_dict(**edmd)
    d["cell"]["height"] = "40d"
    return d


@pytest.mark.parametrize("looks", [1, 10])
def test_a_stop_after_a_cell_fit_resumes_bit_for_bit(tmp_path, looks):
    """The loop looks before each piece, never after a tenth's last: a stop at the end of the
    first warm-up tenth (the first look; its cell fit re-grids) or of the warm-up (the tenth
    look, before the sampling starts) comes after that tenth's cell fit and checkpoint, and the
    continued run equals the uninterrupted one."""
    comm = MPI.COMM_WORLD
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    full = EDMDModel(scene_from_dict(tall_dict(collisions=20_000)), comm).run(str(a_dir))
    model = EDMDModel(scene_from_dict(tall_dict(collisions=20_000)), comm)
    model.wall_limit = LimitAfter(looks)
    cut = model.run(str(b_dir))
    assert cut["status"] == "truncated"
    assert cut["truncated_at_collisions"] == 2_000 * looks * comm.size
    resumed = EDMDModel(scene_from_dict(tall_dict(collisions=20_000)), comm).run(
        str(b_dir), resume=b_dir / "checkpoint.h5")
    same_run(resumed, full)


def test_resume_keeps_the_ensemble_of_the_run_it_continues(tmp_path):
    """With edmd.realisations unset a run has one realisation per rank; continued on fewer
    ranks it still runs (and averages) the realisations its checkpoints record."""
    comm = MPI.COMM_SELF
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    if MPI.COMM_WORLD.rank:
        return
    full = EDMDModel(scene_from_dict(smoke_dict(realisations=3)), comm).run(str(a_dir))
    model = EDMDModel(scene_from_dict(smoke_dict()), comm)
    model.nreal = 3                              # as a run started on 3 ranks has
    model.wall_limit = LimitAfter(12)            # in realisation 0's sampled part
    assert model.run(str(b_dir))["status"] == "truncated"
    resumed = EDMDModel(scene_from_dict(smoke_dict()), comm).run(
        str(b_dir), resume=b_dir / "checkpoint.h5")
    assert resumed["edmd"]["seeds"] == [1, 2, 3]
    same_run(resumed, full)


def test_resume_of_a_restarted_run_continues_its_restart(tmp_path):
    """A run continued from another directory (edmd.restart) and stopped before its second
    realisation: --resume continues that realisation from the edmd.restart directory, as the
    uninterrupted run did, not afresh."""
    comm = MPI.COMM_SELF
    dirs = {name: shared_dir(tmp_path, name) for name in "abc"}
    if MPI.COMM_WORLD.rank:
        return
    EDMDModel(scene_from_dict(smoke_dict(realisations=2, collisions=20_000)), comm).run(
        str(dirs["a"]))
    # a shorter warm-up: continuing a's realisations differs from starting them afresh
    longer = smoke_dict(realisations=2, warmup_collisions=10_000, collisions=40_000,
                        restart=str(dirs["a"]))
    full = EDMDModel(scene_from_dict(longer), comm).run(str(dirs["b"]))
    model = EDMDModel(scene_from_dict(longer), comm)
    model.wall_limit = LimitAfter(2)
    cut = model.run(str(dirs["c"]))
    assert cut["status"] == "truncated" and cut["realisations_complete"] == 0
    assert not (dirs["c"] / checkpoint_name(1)).exists()
    resumed = EDMDModel(scene_from_dict(longer), comm).run(str(dirs["c"]),
                                                          resume=dirs["c"] / "checkpoint.h5")
    same_run(resumed, full)


def test_restart_from_a_directory_without_checkpoints_is_an_input_error(tmp_path):
    d = smoke_dict(restart=str(tmp_path / "nothing"))
    with pytest.raises(InputError, match="holds no checkpoint") as info:
        EDMDModel(scene_from_dict(d), MPI.COMM_SELF).run(str(tmp_path))
    assert info.value.key == "edmd.restart"


def test_resume_refuses_another_scene_or_no_checkpoint(tmp_path):
    out = shared_dir(tmp_path)
    EDMDModel(scene_from_dict(smoke_dict(collisions=5_000)), MPI.COMM_WORLD).run(str(out))
    EDMDModel.check_resume(scene_from_dict(smoke_dict(collisions=5_000)), out / "checkpoint.h5")
    with pytest.raises(InputError, match="another scene"):
        EDMDModel.check_resume(scene_from_dict(smoke_dict(collisions=6_000)),
                               out / "checkpoint.h5")
    with pytest.raises(InputError, match="holds no checkpoint of an edmd run"):
        EDMDModel.check_resume(scene_from_dict(smoke_dict()), out / "nothing" / "checkpoint.h5")
    MPI.COMM_WORLD.barrier()
    if MPI.COMM_WORLD.rank == 0:                 # a checkpoint of a granpetsc without the hash
        with h5py.File(out / checkpoint_name(0), "a") as f:
            del f.attrs["scene_sha256"]
    MPI.COMM_WORLD.barrier()
    with pytest.raises(InputError, match="no scene hash.*edmd.restart"):
        EDMDModel.check_resume(scene_from_dict(smoke_dict(collisions=5_000)), out / "checkpoint.h5")


def test_a_sweep_continues_edmd_checkpoints(tmp_path):
    """The sweep's rule: a point whose checkpoints are all exact is continued (every edmd
    checkpoint is); a continuum one taken within a cycle is not."""
    from granpetsc.sweep.runner import continues

    out = shared_dir(tmp_path, "edmd")
    assert not continues(out)
    EDMDModel(scene_from_dict(smoke_dict(collisions=5_000)), MPI.COMM_WORLD).run(str(out))
    assert continues(out)
    if MPI.COMM_WORLD.rank == 0:
        other = tmp_path / "continuum"
        other.mkdir()
        with h5py.File(other / "checkpoint.h5", "w") as f:
            f.attrs["exact_resume"] = False
        assert not continues(other)


# ------------------------------------------------------------------ the command line


def _granpetsc(*args, check=None):
    proc = subprocess.run([EXE, "run", *map(str, args)], capture_output=True, text=True,
                          env=mpi_env(), timeout=600, cwd=ROOT)
    if check is not None:
        assert proc.returncode == check, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc


@pytest.mark.serial_only
def test_cli_wall_limit_in_the_warm_up_exits_4_and_resumes(tmp_path):
    """A 1 ns limit stops the run after the first piece of its warm-up: exit 4 with the
    --resume hint, a truncated summary without profiles, no result.h5; ``--resume`` (without
    the limit, which is not part of the scene hash) finishes it as the uninterrupted run."""
    out = tmp_path / "o"
    proc = _granpetsc(SMOKE, "-o", out, "--set", "numerics.wall_time_limit_s=1e-9", check=4)
    assert "before its goal of 70000" in proc.stdout + proc.stderr and "--resume" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "truncated" and s["truncated_at_collisions"] == 2_000
    assert s["profiles"]["phi"] == [] and s["base"]["heat_flux"] is None
    assert not (out / "result.h5").exists() and (out / checkpoint_name(0)).exists()
    _granpetsc(SMOKE, "-o", out, "--resume", check=0)
    full = EDMDModel(scene_from_dict(smoke_dict()), MPI.COMM_SELF).run(str(shared_dir(tmp_path, "f")))
    same_run(json.loads((out / "summary.json").read_text()), full)


@pytest.mark.serial_only
def test_cli_sigterm_writes_the_state_and_resume_continues_bit_for_bit(tmp_path):
    """SIGTERM in the sampled part: exit 143, one line naming the realisation's checkpoint, no
    summary; ``--resume`` then gives the uninterrupted run's numbers exactly."""
    out = tmp_path / "o"
    longer = ("--set", "edmd.collisions=4000000")
    proc = subprocess.Popen([EXE, "run", str(SMOKE), "-o", str(out), *longer],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=mpi_env(), cwd=ROOT, start_new_session=True)
    log = out / "run.log"
    end = time.time() + 120
    while not (log.exists() and "sampling:" in log.read_text()):
        assert proc.poll() is None and time.time() < end, proc.communicate()
        time.sleep(0.1)
    os.kill(proc.pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert stderr.strip() == (f"granpetsc: interrupted by SIGTERM at t = "
                              f"{stderr.split('t = ')[1].split(' s;')[0]} s; the state is in "
                              f"{out / checkpoint_name(0)}")
    assert "interrupted after" in log.read_text() and not (out / "summary.json").exists()
    with h5py.File(out / checkpoint_name(0)) as f:
        assert f.attrs["stage"] == "sampling"
        stopped = int(f["ist"][:5][1:].sum())
    assert 20_000 < stopped < 4_020_000
    _granpetsc(SMOKE, "-o", out, *longer, "--resume", check=0)
    ref = tmp_path / "ref"
    _granpetsc(SMOKE, "-o", ref, *longer, check=0)
    a, b = (json.loads((p / "summary.json").read_text()) for p in (out, ref))
    same_run(a, b)
    with h5py.File(out / "result.h5") as fa, h5py.File(ref / "result.h5") as fb:
        np.testing.assert_array_equal(fa["timeseries/kinetic_energy"][()],
                                      fb["timeseries/kinetic_energy"][()])


@pytest.mark.serial_only
@pytest.mark.parametrize("scene, seed", [(SMOKE, "edmd.seed"),
                                         (ROOT / "configs" / "dem_smoke.yaml", "dem.seed")])
def test_sweep_of_particle_points_continues_after_the_wall_time_limit(tmp_path, scene, seed):
    """Two EDMD (DEM) points, two seeds, stopped by a 1 ns numerics.wall_time_limit_s: the sweep
    exits 4 with both to do; rerun without the limit it resumes both, and its table's physics
    equals an uninterrupted sweep's (the DEM's bin sums to round-off)."""
    import csv

    def sweep(spec_set, out, check):
        path = tmp_path / f"sweep_{out}.yaml"
        path.write_text(yaml.safe_dump({"scene": str(scene), "parameters": {seed: [1, 2]},
                                        "set": {"output.plots": False, **spec_set}}))
        cmd = [str(Path(sys.executable).with_name("granpetsc")), "sweep", str(path), "-o",
               str(tmp_path / out)]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env(), cwd=ROOT,
                              timeout=600)
        assert proc.returncode == check, proc.stdout[-2000:] + proc.stderr[-2000:]
        return proc

    def physics(out):
        with open(tmp_path / out / "table.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        return [{k: v for k, v in r.items() if k.startswith(("base.", "energy.", "edmd.counts."))
                 or k in ("hash", "collisions", "steps", "status")} for r in rows]

    def close(a, b):
        """Table cells equal, numbers to 1e-12 relative."""
        try:
            return math.isclose(float(a), float(b), rel_tol=1e-12)
        except ValueError:
            return a == b

    first = sweep({"numerics.wall_time_limit_s": 1e-9}, "cut", 4)
    assert "2 point(s) stopped at numerics.wall_time_limit_s" in first.stdout
    sweep({}, "cut", 0)
    points = list((tmp_path / "cut").glob("*/sweep_point.json"))
    assert len(points) == 2
    assert all(json.loads(p.read_text())["resumed"] is True for p in points)
    sweep({}, "ref", 0)
    table = physics("ref")
    assert len(table) == 2 and all(float(r["base.heat_flux"]) > 0 for r in table)
    cut = physics("cut")
    assert [r.keys() for r in cut] == [r.keys() for r in table]
    assert all(close(r[k], q[k]) for r, q in zip(cut, table) for k in r)
