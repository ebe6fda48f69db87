"""``granpetsc sweep``: sweep files, validation, local and MPI runs, resumption, --point, SLURM,
collect and status (issue 10 §3).

The runs are the smoke scene for one cycle without default plots (a few seconds each).  One
uninterrupted 2×2 sweep on 2 jobs (module fixture) is the reference the other ways of running the
same sweep are compared with.
"""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, mpi_env

from granpetsc.errors import InputError
from granpetsc.sweep import runner
from granpetsc.sweep.collect import flatten
from granpetsc.sweep.spec import load_sweep, set_string, validate_points

SMOKE = ROOT / "configs" / "smoke.yaml"
FAST = {"numerics.cycles": 1, "numerics.min_cycles": 1, "output.plots": False}
#: Columns that measure the machine, not the physics.
#: columns of the run, not of its result: how long it took, from which step it was resumed
BOOKKEEPING = ("wall_time_s", "resumed_from_step")


def write_sweep(path, parameters, **extra):
    spec = {"scene": str(SMOKE), "parameters": parameters, "set": dict(FAST), **extra}
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def sweep_cmd(*args, ranks=1):
    cmd = [str(Path(sys.executable).with_name("granpetsc")), "sweep", *map(str, args)]
    if ranks > 1:
        cmd = [shutil.which("mpiexec") or "mpiexec", "-n", str(ranks), *cmd]
    return cmd


def run_sweep(*args, ranks=1, check=True):
    proc = subprocess.run(sweep_cmd(*args, ranks=ranks), capture_output=True, text=True,
                          env=mpi_env(), cwd=ROOT, timeout=900)
    if check:
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return proc


def table(directory):
    """{hash: row} of DIR/table.csv without the bookkeeping columns."""
    with open(Path(directory) / "table.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {r["hash"]: {k: v for k, v in r.items() if k not in BOOKKEEPING} for r in rows}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 2×2 smoke sweep run uninterrupted on 2 jobs: (sweep file, directory, stderr)."""
    base = tmp_path_factory.mktemp("sweep_ref")
    sweep = write_sweep(base / "smoke_2x2.yaml", {"grains.restitution": [0.6, 0.8],
                                                  "forcing.amplitude": [1.0e-3, 2.0e-3]})
    proc = run_sweep(sweep, "-o", base / "out", "--jobs", 2)
    return sweep, base / "out", proc.stderr


@pytest.fixture(scope="module")
def slow_reference(tmp_path_factory):
    """A 2×2 sweep of four-cycle smoke runs (~1 s each on this machine, four times the
    reference's), run uninterrupted on 2 jobs: slow enough that a kill after the first finished
    point finds the last ones not done."""
    base = tmp_path_factory.mktemp("sweep_slow")
    sweep = write_sweep(base / "slow_2x2.yaml", {"grains.restitution": [0.6, 0.8],
                                                 "forcing.amplitude": [1.0e-3, 2.0e-3]},
                        set={**FAST, "numerics.cycles": 4, "numerics.min_cycles": 4})
    run_sweep(sweep, "-o", base / "out", "--jobs", 2)
    return sweep, base / "out"


# ----------------------------------------------------------------------------- sweep files


def test_product_zip_and_spaced_values(tmp_path):
    s = load_sweep(write_sweep(tmp_path / "a.yaml", {"grains.restitution": [0.6, 0.8],
                                                     "forcing.amplitude": {"linspace": [1e-3, 2e-3, 3]}}))
    assert s.mode == "product" and len(s.points) == 6 and s.shape == (2, 3)
    assert s.points[1].values == {"grains.restitution": 0.6, "forcing.amplitude": 1.5e-3}
    assert s.points[1].overrides[-2:] == ["grains.restitution=0.6", "forcing.amplitude=0.0015"]
    z = load_sweep(write_sweep(tmp_path / "b.yaml", {"grains.restitution": [0.6, 0.8],
                                                     "forcing.frequency": {"logspace": [10.0, 1000.0, 2]}},
                               mode="zip"))
    assert [p.values for p in z.points] == [{"grains.restitution": 0.6, "forcing.frequency": 10.0},
                                            {"grains.restitution": 0.8, "forcing.frequency": 1000.0}]
    assert load_sweep(write_sweep(tmp_path / "c.yaml", {"forcing.frequency": {"logspace": [10, 1000, 3]}})
                      ).parameters["forcing.frequency"] == [10.0, 100.0, 1000.0]
    assert set_string("cell.height", "8d") == "cell.height=8d"
    assert set_string("numerics.grid", [4, 16]) == "numerics.grid=[4, 16]"


def test_every_point_is_validated_and_hashed(tmp_path):
    s = load_sweep(write_sweep(tmp_path / "a.yaml", {"grains.restitution": [0.6, 0.8]}))
    validate_points(s)
    assert len({p.hash for p in s.points}) == 2 and all(len(p.hash) == 10 for p in s.points)
    bad = load_sweep(write_sweep(tmp_path / "bad.yaml", {"grains.restitution": [0.6, 1.4]}))
    with pytest.raises(InputError) as err:
        validate_points(bad)
    assert err.value.key == "grains.restitution"
    assert "sweep point 1 (grains.restitution=1.4)" in str(err.value)


@pytest.mark.parametrize("spec, key", [
    ({"parameters": {"grains.restitution": [0.6]}}, "scene"),
    ({"scene": str(SMOKE), "parameters": {"grains.restitution": []}}, "parameters.grains.restitution"),
    ({"scene": str(SMOKE), "parameters": {"grains.restitution": [0.6]}, "mode": "cross"}, "mode"),
    ({"scene": str(SMOKE), "parameters": {"a.b": [1, 2], "c.d": [1]}, "mode": "zip"}, "parameters"),
    ({"scene": str(SMOKE), "parameters": {"a.b": {"linspace": [0, 1]}}}, "parameters.a.b"),
    ({"scene": str(SMOKE), "parameters": {"a.b": [1]}, "ranks_per_run": 0}, "ranks_per_run"),
    ({"scene": str(SMOKE), "parameters": {"a.b": [1]}, "jobs": 2}, "jobs"),
    ({"scene": "no/such/scene.yaml", "parameters": {"a.b": [1]}}, "scene"),
])
def test_malformed_sweep_files_name_the_key(tmp_path, spec, key):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(InputError) as err:
        load_sweep(path)
    assert err.value.key == key


def test_sbatch_array_range_and_command(tmp_path):
    s = load_sweep(write_sweep(tmp_path / "a.yaml", {"grains.restitution": [0.6, 0.7, 0.8]},
                               ranks_per_run=2))
    validate_points(s)
    text = runner.write_sbatch(s, tmp_path / "out", tmp_path / "a.yaml").read_text()
    assert "#SBATCH --array=0-2\n" in text and "#SBATCH --ntasks=2\n" in text
    last = text.strip().splitlines()[-1]
    assert last.startswith("srun -n 2 ")
    assert f" sweep {tmp_path / 'a.yaml'} -o {(tmp_path / 'out').resolve()} " in last
    assert last.endswith('--point "$SLURM_ARRAY_TASK_ID"')


def test_flatten_keeps_scalars_with_dotted_names():
    assert flatten({"a": 1, "b": {"c": 2.5, "d": [1, 2], "e": {"f": "x"}}, "g": None}) == \
        {"a": 1, "b.c": 2.5, "b.e.f": "x", "g": None}


def test_list_valued_parameters_become_string_coordinates():
    """numerics.grid: [[8, 32], [16, 32]] (configs/sweeps/nmr_38hz_calibration.yaml): sweep.nc
    cannot hold a list per point, so the coordinate is the table.csv string."""
    xr = pytest.importorskip("xarray")
    from granpetsc.sweep.collect import _coordinate

    grid = _coordinate([[8, 32], [16, 32]])
    assert grid.shape == (2,) and list(grid) == ["[8, 32]", "[16, 32]"]
    ds = xr.Dataset(coords={"point": [0, 1], "numerics.grid": ("point", grid),
                            "cell.radius": ("point", _coordinate([4.5e-3, 9.0e-3]))})
    assert ds["cell.radius"].dtype == float


# ----------------------------------------------------------------------------- runs


@pytest.mark.serial_only
def test_bad_point_exits_2_before_anything_runs(tmp_path):
    sweep = write_sweep(tmp_path / "bad.yaml", {"grains.restitution": [0.6, 1.4]})
    proc = run_sweep(sweep, "-o", tmp_path / "out", check=False)
    assert proc.returncode == 2, proc.stderr
    assert "grains.restitution" in proc.stderr and "sweep point 1" in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.serial_only
def test_smoke_sweep_2x2_on_2_jobs(reference):
    sweep, out, stderr = reference
    rows = table(out)
    assert len(rows) == 4 and {r["status"] for r in rows.values()} == {"done"}
    assert {(r["grains.restitution"], r["forcing.amplitude"]) for r in rows.values()} == \
        {("0.6", "0.001"), ("0.6", "0.002"), ("0.8", "0.001"), ("0.8", "0.002")}
    assert all(float(r["grains.relative_drift"]) < 1e-10 for r in rows.values())
    assert "4/4" in stderr and "ETA" in stderr
    for h in rows:
        assert (out / h / "summary.json").is_file() and not (out / h / "plot_profiles.png").exists()
    xr = pytest.importorskip("xarray")
    ds = xr.open_dataset(out / "sweep.nc")
    assert dict(ds.sizes) == {"grains.restitution": 2, "forcing.amplitude": 2}
    assert ds["base.T_star"].shape == (2, 2) and bool(ds["base.T_star"].notnull().all())
    ds.close()
    status = run_sweep("status", out).stdout
    assert "4 done, 0 running, 0 failed, 0 to do" in status
    again = run_sweep(sweep, "-o", out, "--jobs", 2)   # everything done: nothing reruns
    assert "4 point(s) already done" in again.stderr and "run(s)" not in again.stdout


@pytest.mark.serial_only
def test_killed_sweep_rerun_gives_the_same_table(slow_reference, tmp_path):
    sweep, ref_out = slow_reference
    out = tmp_path / "out"
    proc = subprocess.Popen(sweep_cmd(sweep, "-o", out, "--jobs", 2), env=mpi_env(), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not list(out.glob("*/summary.json")):
        time.sleep(0.1)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(out.glob("*/summary.json")))
    assert 1 <= done_before < 4
    time.sleep(1.0)   # the runs in flight got SIGTERM from the kernel (PR_SET_PDEATHSIG)
    status = run_sweep("status", out).stdout
    assert "0 running" in status
    run_sweep(sweep, "-o", out, "--jobs", 2)
    assert table(out) == table(ref_out)
    record = json.loads(next(out.glob("*/sweep_point.json")).read_text())
    assert record["status"] == "done"


@pytest.mark.serial_only
def test_point_reproduces_point_of_the_full_sweep(reference, tmp_path):
    sweep, ref_out, _ = reference
    out = tmp_path / "out"
    proc = run_sweep(sweep, "-o", out, "--point", 2)
    assert "point 2 " in proc.stdout
    ref = table(ref_out)
    h = next(h for h, r in ref.items() if r["point"] == "2")
    mine = json.loads((out / h / "summary.json").read_text())
    theirs = json.loads((ref_out / h / "summary.json").read_text())
    for s in (mine, theirs):
        s.pop("wall_time_s")
    assert mine == theirs
    again = run_sweep(sweep, "-o", out, "--point", 2)
    assert "is done: nothing to do" in again.stdout
    status = run_sweep("status", out).stdout
    assert "1 done, 0 running, 0 failed, 3 to do" in status


@pytest.mark.serial_only
def test_mpi_sweep_on_2_ranks_gives_the_local_table(reference, tmp_path):
    sweep, ref_out, _ = reference
    out = tmp_path / "out"
    run_sweep(sweep, "-o", out, ranks=2)
    assert table(out) == table(ref_out)
    run_sweep("collect", out)
    assert table(out) == table(ref_out)


@pytest.mark.serial_only
def test_failed_points_are_retried_only_when_asked(tmp_path):
    # a 1-iteration Newton allowed one failure makes the first step fail (granpetsc run: exit 3)
    sweep = write_sweep(tmp_path / "f.yaml", {"grains.restitution": [0.7]},
                        set={**FAST, "numerics.petsc": {"snes_max_it": 1, "ts_max_snes_failures": 1}})
    proc = run_sweep(sweep, "-o", tmp_path / "out", "--jobs", 1, check=False)
    assert proc.returncode == 3 and "1 failed" in proc.stderr
    assert "1 failed, 0 to do" in run_sweep("status", tmp_path / "out").stdout
    again = run_sweep(sweep, "-o", tmp_path / "out", check=False)
    assert again.returncode == 3 and "run(s)" not in again.stdout   # not retried
    retry = run_sweep(sweep, "-o", tmp_path / "out", "--retry-failed", check=False)
    assert "run(s)" in retry.stdout


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "sweeps").glob("*.yaml")), ids=lambda p: p.stem)
def test_bundled_sweep_files_validate(path):
    s = load_sweep(path)
    validate_points(s)
    assert s.points and all(p.hash for p in s.points)


def test_interrupted_points_resume_when_run_has_resume(tmp_path, monkeypatch):
    from granpetsc import petsc_options

    s = load_sweep(write_sweep(tmp_path / "a.yaml", {"grains.restitution": [0.6]}))
    assert runner.run_command(s, s.points[0], tmp_path / "p")[-1] == "--overwrite"
    monkeypatch.setitem(petsc_options.RUN_OPTIONS, "--resume", 0)
    assert runner.resume_supported()
    cmd = runner.run_command(s, s.points[0], tmp_path / "p", resume=True)
    assert cmd[-1] == "--resume" and cmd[cmd.index("-o") + 1] == str(tmp_path / "p")


def test_child_environment_drops_the_launchers_rank_variables(monkeypatch):
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    monkeypatch.setenv("PMIX_RANK", "0")
    monkeypatch.setenv("OMPI_ALLOW_RUN_AS_ROOT", "1")
    monkeypatch.setenv("OMPI_MCA_rmaps_base_oversubscribe", "1")
    env = runner._child_env()
    assert "OMPI_COMM_WORLD_SIZE" not in env and "PMIX_RANK" not in env
    assert env["OMPI_ALLOW_RUN_AS_ROOT"] == "1" and env["OMPI_MCA_rmaps_base_oversubscribe"] == "1"


@pytest.mark.serial_only
def test_mpi_sweep_resumes_points_from_their_exact_checkpoints(reference, tmp_path):
    """An MPI sweep rerun continues a point whose run left a cycle-end checkpoint but no summary
    (as a kill between the checkpoint and the summary leaves it) instead of running it afresh,
    and the table equals the uninterrupted one."""
    sweep, ref_out, _ = reference
    out = tmp_path / "out"
    run_sweep(sweep, "-o", out, ranks=2)
    point = next(out.glob("*/checkpoint.h5")).parent
    for name in ("summary.json", "sweep_point.json"):
        (point / name).unlink()
    assert "1 to do" in run_sweep("status", out).stdout
    run_sweep(sweep, "-o", out, ranks=2)
    assert json.loads((point / "sweep_point.json").read_text())["resumed"] is True
    assert "resumed_from_step" in json.loads((point / "summary.json").read_text())
    run_sweep("collect", out)
    assert table(out) == table(ref_out)


@pytest.mark.serial_only
@pytest.mark.parametrize("ranks", [1, 2])
def test_points_stopped_at_their_wall_time_limit_continue_on_rerun(reference, tmp_path, ranks):
    """A sweep whose points all stop at a 1 ns numerics.wall_time_limit_s (after one step) ends
    with exit 4 and its points to do; rerun without the limit (the limit is not part of a point's
    identity), it continues them from their checkpoints to the uninterrupted sweep's table,
    within the time integration's tolerance (the BDF history restarts after the first step)."""
    sweep, ref_out, _ = reference
    spec = yaml.safe_load(sweep.read_text())
    limited = tmp_path / "limited.yaml"
    limited.write_text(yaml.safe_dump({**spec, "set": {**spec["set"],
                                                       "numerics.wall_time_limit_s": 1e-9}}))
    out = tmp_path / "out"
    first = run_sweep(limited, "-o", out, *(("--jobs", 2) if ranks == 1 else ()), ranks=ranks,
                      check=False)
    assert first.returncode == 4, first.stdout[-2000:] + first.stderr[-2000:]
    assert "4 point(s) stopped at numerics.wall_time_limit_s" in first.stdout
    status = run_sweep("status", out).stdout
    assert "0 done, 0 running, 0 failed, 4 to do" in status
    assert status.count("(wall-time limit: resumable)") == 4
    run_sweep(sweep, "-o", out, ranks=ranks)
    got, want = table(out), table(ref_out)
    assert set(got) == set(want)
    for key, row in want.items():
        assert got[key]["status"] == row["status"]
        for column in ("base.T_star", "sound_speed_star_mean", "grains.final"):
            assert abs(float(got[key][column]) - float(row[column])) <= 2e-3 * abs(float(row[column]))
    records = [json.loads((out / k / "sweep_point.json").read_text()) for k in got]
    assert all(r["resumed"] for r in records)


@pytest.mark.serial_only
def test_validating_a_sweep_starts_neither_mpi_nor_petsc():
    """The parent of a local sweep validates every point (model, plugins, resources) without
    importing petsc4py.PETSc or mpi4py.MPI; a PETSc type option in a point still gets PETSc's check."""
    code = (
        "import sys\n"
        "from granpetsc.sweep.spec import load_sweep, validate_points\n"
        f"validate_points(load_sweep({str(ROOT / 'configs/sweeps/smoke_4x4.yaml')!r}))\n"
        "assert 'petsc4py.PETSc' not in sys.modules and 'mpi4py.MPI' not in sys.modules\n"
        "from granpetsc.petsc_options import validate_options\n"
        "validate_options({'ts_type': 'bdf'})\n"
        "assert 'petsc4py.PETSc' in sys.modules\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=ROOT, timeout=300)
