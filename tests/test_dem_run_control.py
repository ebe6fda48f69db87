"""Run control of the ``dem`` model: ``numerics.wall_time_limit_s`` stops it resumably (status
truncated, the outputs of what was sampled), ``granpetsc run --resume`` continues its
checkpoint.h5 to the uninterrupted run's numbers, another scene's checkpoint is refused."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError
from granpetsc_dem.model import CHECKPOINT, DEMModel

from conftest import ROOT, LimitAfter, mpi_env, scene_with, shared_dir

SMOKE = ROOT / "configs" / "dem_smoke.yaml"
EXE = str(Path(sys.executable).with_name("granpetsc"))


def smoke_dict(**dem):
    return scene_with(SMOKE, "dem", **dem)


def same_run(a, b):
    """Summaries of the same run: profiles, base flux and steps (the particles are restored bit
    for bit; the bin sums to round-off)."""
    assert a["steps"] == b["steps"]
    for key in ("T_star", "phi", "v"):
        np.testing.assert_allclose(np.array(a["profiles"][key], dtype=float),
                                   np.array(b["profiles"][key], dtype=float), rtol=1e-12)
    assert a["base"]["heat_flux"] == pytest.approx(b["base"]["heat_flux"], rel=1e-12)


def test_wall_limit_in_the_sampled_part_truncates_and_resumes(tmp_path):
    """Stopped after 3 of the 10 sampled tenths (9 looks in the warm-up, 3 in the sampling):
    status truncated, the time series and bins of the 600 sampled steps; continued with
    ``run(..., resume=OUTDIR/checkpoint.h5)`` it equals the uninterrupted run."""
    comm = MPI.COMM_WORLD
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    full = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(a_dir))
    model = DEMModel(scene_from_dict(smoke_dict()), comm)
    model.wall_limit = LimitAfter(12)
    cut = model.run(str(b_dir))
    assert cut["status"] == "truncated" and cut["truncated_by"] == "wall_time_limit"
    assert cut["truncated_at_s"] == pytest.approx(1.6e-3) and cut["goal_s"] == pytest.approx(3e-3)
    assert cut["steps"] == 1600 and len(cut["profiles"]["phi"]) == 10
    comm.barrier()
    with h5py.File(b_dir / "result.h5") as f:
        ke = f["timeseries/kinetic_energy"][()]
        assert ke.size == f["cycle_average"].attrs["samples"] == 60 and np.all(ke > 0)
    resumed = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(b_dir),
                                                               resume=b_dir / CHECKPOINT)
    assert resumed["status"] == "end_time"
    same_run(resumed, full)


def test_a_stop_between_tenths_resumes_and_its_flux_spans_the_steps_run(tmp_path):
    """Checks every 33 steps (tenths of 100 and 200 steps: 39 looks in the warm-up): a stop at
    the third sampling look, 1099 steps, falls between tenths (its checkpoint written at the
    stop) and between two samples; the truncated run's base heat flux is the work over the 99
    sampled steps run, and the continued run equals the uninterrupted one."""
    comm = MPI.COMM_WORLD
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    full = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(a_dir))
    model = DEMModel(scene_from_dict(smoke_dict()), comm)
    model.check_steps = 33
    model.wall_limit = LimitAfter(42)
    cut = model.run(str(b_dir))
    steps = cut["steps"]
    assert cut["status"] == "truncated" and steps == 1099
    comm.barrier()
    with h5py.File(b_dir / CHECKPOINT) as f:
        assert f.attrs["step"] == steps
        work = f["work"][()]
    area = np.pi * 7.0e-3**2
    assert cut["base"]["heat_flux"] == pytest.approx(work[2] / ((steps - 1000) * 1e-6) / area,
                                                     rel=1e-12)
    resumed = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(b_dir),
                                                               resume=b_dir / CHECKPOINT)
    assert resumed["resumed_from_step"] == steps
    same_run(resumed, full)


def test_decomposed_run_stopped_by_its_clock_resumes(tmp_path, monkeypatch):
    """On 2 ranks with the grains split between them (the domain decomposition forced on the
    20-grain bed), a 1 ns limit on rank 0's clock stops both ranks at the same step; the run
    continued without the limit equals the uninterrupted decomposed run."""
    from granpetsc_dem.system import DEMSystem

    monkeypatch.setattr(DEMSystem, "MIN_GRAINS_PER_RANK", 1)
    comm = MPI.COMM_WORLD
    a_dir, b_dir = shared_dir(tmp_path, "a"), shared_dir(tmp_path, "b")
    full = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(a_dir))
    limited = smoke_dict()
    limited["numerics"]["wall_time_limit_s"] = 1e-9
    model = DEMModel(scene_from_dict(limited), comm)
    assert model.system.decomposed == (comm.size > 1)
    cut = model.run(str(b_dir))
    assert cut["status"] == "truncated" and cut["steps"] == 100
    resumed = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(b_dir),
                                                               resume=b_dir / CHECKPOINT)
    same_run(resumed, full)


def test_checkpoint_interval_writes_between_tenths_without_changing_the_run(tmp_path,
                                                                          monkeypatch):
    """output.checkpoint_interval_s (1 ns: due at every check) writes the checkpoint after every
    check chunk between the tenths' ones; the run is the same."""
    comm = MPI.COMM_WORLD
    plain = DEMModel(scene_from_dict(smoke_dict()), comm).run(str(shared_dir(tmp_path, "a")))
    d = smoke_dict()
    d["output"] = {"checkpoint_interval_s": 1e-9}
    model = DEMModel(scene_from_dict(d), comm)
    model.check_steps = 33
    steps = []
    real = model.write_checkpoint
    monkeypatch.setattr(model, "write_checkpoint",
                        lambda *a, **k: (steps.append(model.system.k), real(*a, **k)))
    often = model.run(str(shared_dir(tmp_path, "b")))
    same_run(often, plain)
    assert 1033 in steps and 1066 in steps and 1200 in steps


def test_a_model_without_the_interval_refuses_it():
    from granpetsc.config import load_scene
    from granpetsc.config.preflight import check_run_control, model_class

    scene = load_scene(ROOT / "configs" / "ch7_column_N1_Fr4.yaml",
                       ["output.checkpoint_interval_s=60"])
    with pytest.raises(InputError) as info:
        check_run_control(scene, model_class(scene))
    assert info.value.key == "output.checkpoint_interval_s" and "remove" in str(info.value)


def test_resume_refuses_another_scene_or_no_checkpoint(tmp_path):
    out = shared_dir(tmp_path)
    DEMModel(scene_from_dict(smoke_dict()), MPI.COMM_WORLD).run(str(out))
    DEMModel.check_resume(scene_from_dict(smoke_dict()), out / CHECKPOINT)
    with pytest.raises(InputError, match="another scene"):
        DEMModel.check_resume(scene_from_dict(smoke_dict(duration=4e-3)), out / CHECKPOINT)
    with pytest.raises(InputError, match="no checkpoint"):
        DEMModel.check_resume(scene_from_dict(smoke_dict()), out / "nothing" / CHECKPOINT)
    MPI.COMM_WORLD.barrier()
    if MPI.COMM_WORLD.rank == 0:                 # a checkpoint of a granpetsc without the hash
        with h5py.File(out / CHECKPOINT, "a") as f:
            del f.attrs["scene_sha256"]
    MPI.COMM_WORLD.barrier()
    with pytest.raises(InputError, match="no scene hash.*dem.restart"):
        DEMModel.check_resume(scene_from_dict(smoke_dict()), out / CHECKPOINT)


@pytest.mark.serial_only
def test_cli_wall_limit_in_the_warm_up_exits_4_and_resumes(tmp_path):
    """A 1 ns limit stops the run after its first warm-up tenth: exit 4 naming --resume, a
    truncated summary without profiles, no result.h5 and no plots; ``--resume`` (without the
    limit) finishes it as the uninterrupted run."""
    def run(*args, check):
        proc = subprocess.run([EXE, "run", str(SMOKE), *map(str, args)], capture_output=True,
                              text=True, env=mpi_env(), timeout=600, cwd=ROOT)
        assert proc.returncode == check, proc.stdout[-2000:] + proc.stderr[-2000:]
        return proc

    out, ref = tmp_path / "o", tmp_path / "ref"
    proc = run("-o", out, "--set", "numerics.wall_time_limit_s=1e-9", check=4)
    assert "before its goal t = 0.003 s" in proc.stdout + proc.stderr and "--resume" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "truncated" and s["truncated_at_s"] == pytest.approx(1e-4)
    assert s["profiles"]["phi"] == [] and s["base"]["heat_flux"] is None
    assert {p.name for p in out.iterdir()} == {CHECKPOINT, "run.log", "scene.yaml",
                                                "summary.json"}
    from granpetsc.plot import figures

    with pytest.raises(InputError, match="--resume"):
        figures.profiles(out)
    run("-o", out, "--resume", check=0)
    run("-o", ref, check=0)
    same_run(*(json.loads((p / "summary.json").read_text()) for p in (out, ref)))
