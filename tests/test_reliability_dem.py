"""Issue 9, DEM items: the time step against the Hertz contact time, restart validation, blow-up
detection during a run, and compiled kernels that never index outside their arrays.

Runs serially and under ``mpiexec -n 2`` (the CLI tests are ``serial_only``)."""

import json
import math
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI
from test_dem_scene import DEM_SCENE as BASE_SCENE

from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError, SolverError
from granpetsc_dem import checks
from granpetsc_dem import kernels as K
from granpetsc_dem.collision import collide
from granpetsc_dem.model import DEMModel, initial_state
from granpetsc_dem.scene import DEM_CONTACTS as TABLE_5_2   # thesis Table 5-2
from granpetsc_forcing.sine import SineForcing

#: test_dem_scene's scene, 0.4 ms long.
DEM_SCENE = json.loads(json.dumps(BASE_SCENE))
DEM_SCENE["dem"].update(warmup=2e-4, duration=2e-4)


def dem_scene(**dem):
    d = json.loads(json.dumps(DEM_SCENE))
    d["dem"].update(dem)
    return scene_from_dict(d)


def shared_dir(factory, name):
    comm = MPI.COMM_WORLD
    return Path(comm.bcast(str(factory.mktemp(name)) if comm.rank == 0 else None))


# ----------------------------------------------------------------------------- time step


def test_dt_fraction_keeps_restitution_within_one_percent():
    """At dt = DT_FRACTION × the Hertz time the restitution errs by < 1 % (the documented choice)."""
    m = 6.47e-6
    for contact, key, m_eff in (("grain-base", "grain_base", m), ("grain-grain", "grain_grain", m / 2)):
        for v in (0.5, 3.0):
            dt = checks.DT_FRACTION * checks.hertz_time(TABLE_5_2[key][0], m_eff, v)
            ref = collide(contact, v, diameter=2.3e-3, mass=m, contacts=TABLE_5_2, dt=1e-8)["e"]
            got = collide(contact, v, diameter=2.3e-3, mass=m, contacts=TABLE_5_2, dt=dt)["e"]
            assert abs(got - ref) < 0.01 * ref


def test_dt_limit_names_the_largest_safe_step():
    scene = dem_scene(dt=2e-5, sample_interval=2e-5)
    with pytest.raises(InputError) as info:
        DEMModel.validate(scene)
    assert info.value.key == "dem.dt"
    safe = float(str(info.value).split("Set dem.dt <= ")[1].split(" s")[0])
    DEMModel.validate(dem_scene(dt=safe))  # the printed limit passes
    with pytest.raises(InputError):
        DEMModel.validate(dem_scene(dt=safe * 1.2))


def test_soft_contact_refused():
    d = json.loads(json.dumps(DEM_SCENE))
    d["dem"]["grain_base"] = {"k": 10.0, "gamma": 0.0}
    d["dem"]["dt"] = 1e-7
    with pytest.raises(InputError) as info:
        DEMModel.validate(scene_from_dict(d))
    assert info.value.key in ("dem.grain_base.k", "dem.dt")


# ----------------------------------------------------------------------------- restarts


def write_restart(path, scene, mutate=None, step=0):
    """A checkpoint of ``scene``'s initial lattice (the layout DEMModel writes), mutated."""
    g, c = scene.grains, scene.cell
    gid, pos, vel = initial_state(g.count, g.diameter, c.radius, c.height, 1, 0.3)
    data = {"gid": gid, "pos": pos, "vel": vel, "acc": np.zeros_like(pos),
            "bins": np.zeros(DEMModel._bins_shape(scene, SineForcing(11110.0, velocity=0.37))),
            "ke": np.zeros(3), "work": np.zeros(3)}
    attrs = {"step": step, "dt": scene.section("dem").dt, "ke_k0": 0, "sample_every": 10, "status": "ok"}
    if mutate is not None:
        mutate(data, attrs)
    with h5py.File(path, "w") as f:
        for k, a in data.items():
            f.create_dataset(k, data=a)
        f.attrs.update(attrs)
    return path


def _overlap(data, attrs):
    data["pos"][1] = data["pos"][0] + [0.5 * 2.3e-3, 0.0, 0.0]


def _outside(data, attrs):
    data["pos"][3, 0] = 0.02


def _nan(data, attrs):
    data["pos"][5, 2] = np.nan


def _fewer(data, attrs):
    for k in ("gid", "pos", "vel", "acc"):
        data[k] = data[k][:19]


def _fast(data, attrs):
    data["vel"][2] = [2e13, 0.0, 0.0]


def _failed(data, attrs):
    attrs["status"] = "failed"


def _other_dt(data, attrs):
    attrs["dt"] = 2e-7


RESTARTS = [("overlap", _overlap, "overlap by"), ("outside", _outside, "overlaps the side wall"),
            ("nan", _nan, "non-finite positions"), ("count", _fewer, "holds 19 grains"),
            ("speed", _fast, "moving at 2e+13 m/s"), ("failed", _failed, "failed"),
            ("dt", _other_dt, "dt = 2e-07")]


@pytest.mark.parametrize("mutate, needle", [r[1:] for r in RESTARTS], ids=[r[0] for r in RESTARTS])
def test_impossible_restart_refused(tmp_path, mutate, needle):
    scene = dem_scene()
    path = write_restart(tmp_path / "ckpt.h5", scene, mutate)
    with pytest.raises(InputError) as info:
        DEMModel.validate(dem_scene(restart=str(path)))
    assert info.value.key == "dem.restart" and needle in str(info.value)


def test_valid_restart_accepted(tmp_path):
    path = write_restart(tmp_path / "ckpt.h5", dem_scene())
    DEMModel.validate(dem_scene(restart=str(path)))


@pytest.mark.serial_only
@pytest.mark.parametrize("mutate", [_overlap, _nan, _fewer, _outside], ids=["overlap", "nan", "count", "outside"])
def test_cli_run_refuses_impossible_restart(granpetsc_exe, tmp_path, mutate):
    from conftest import write_scene

    scene_path = write_scene(tmp_path, json.loads(json.dumps(DEM_SCENE)))
    restart = write_restart(tmp_path / "ckpt.h5", dem_scene(), mutate)
    out = tmp_path / "o"
    proc = subprocess.run([str(granpetsc_exe), "run", str(scene_path), "-o", str(out), "--set",
                           f"dem.restart={restart}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("granpetsc: error: dem.restart:") and "Traceback" not in proc.stderr
    assert not out.exists()


# ----------------------------------------------------------------------------- during the run


def test_blow_up_stops_with_solver_error_and_marked_state(tmp_path_factory):
    """A time step far beyond the contact time (forced past validation) blows the state up; the run
    stops with SolverError, the broken state in failed_checkpoint.h5 (marked failed, refused as a
    restart) and no result."""
    out = shared_dir(tmp_path_factory, "blowup")
    scene = dem_scene(warmup=0.05, duration=0.05)
    model = DEMModel(scene, MPI.COMM_WORLD)
    model.system.P[K.IDX["dt"]] = 5e-5  # what dem.dt = 5e-5 would do
    with pytest.raises(SolverError) as info:
        model.run(str(out))
    msg = str(info.value)
    assert "broke down" in msg and "failed_checkpoint.h5" in msg
    MPI.COMM_WORLD.Barrier()
    with h5py.File(out / "failed_checkpoint.h5", "r") as f:
        assert f.attrs["status"] == "failed"
    assert not (out / "result.h5").exists()
    with pytest.raises(InputError, match="failed"):
        checks.read_restart(str(out / "failed_checkpoint.h5"))


def test_state_problem_detects_escape_and_speed():
    scene = dem_scene()
    forcing = SineForcing(11110.0, velocity=0.37)
    g, c = scene.grains, scene.cell
    gid, pos, vel = initial_state(g.count, g.diameter, c.radius, c.height, 1, 0.3)
    assert checks.state_problem(pos, vel, gid, scene, forcing, 0.0) is None
    far = pos.copy()
    far[4] = [5e3, 0.0, 0.0]
    assert "left the cell" in checks.state_problem(far, vel, gid, scene, forcing, 0.0)
    fast = vel.copy()
    fast[4] = [2e13, 0.0, 0.0]
    assert "blew up" in checks.state_problem(pos, fast, gid, scene, forcing, 0.0)


# ----------------------------------------------------------------------------- kernels


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 5e3, 1e300])
def test_kernels_stay_inside_their_arrays(bad):
    """A broken position never makes a bin or cell index: bins untouched, neighbour indices valid."""
    n = 12
    rng = np.random.default_rng(3)
    pos = rng.uniform(0.0, 5e-3, size=(n, 3))
    pos[4] = [bad, 0.001, bad]
    pos[7, 2] = bad
    vel = rng.normal(size=(n, 3))
    bins = np.zeros((3, 5, 4, K.NSAMP))
    guard = np.zeros((3, 5, 4, K.NSAMP))
    K.sample(pos[4:5], vel[4:5], 1, 1e-6, 0.0, 0.0, 7e-3, 0.046, bins, 1)
    np.testing.assert_array_equal(bins, guard)
    start, idx = K.build_neighbours(pos, np.arange(n, dtype=np.int64), n, n, 3e-3)
    assert start.shape == (n + 1,) and np.all(np.diff(start) >= 0)
    assert idx.size == start[-1] and (idx.size == 0 or (idx.min() >= 0 and idx.max() < n))


def test_lattice_without_lid_is_not_bounded_by_cell_height():
    with pytest.raises(InputError) as info:
        initial_state(300, 2.3e-3, 7e-3, 0.046, 1, 0.3)
    assert info.value.key == "cell.height"
    _, pos, _ = initial_state(300, 2.3e-3, 7e-3, 0.046, 1, 0.3, lid=False)
    assert pos[:, 2].max() > 0.046 and math.isfinite(pos.sum())


@pytest.mark.serial_only
def test_cli_restart_from_inside_outdir_refused(granpetsc_exe, tmp_path):
    """The run would overwrite its own restart file (output.path or checkpoint.h5 in OUTDIR)."""
    from conftest import write_scene

    scene_path = write_scene(tmp_path, json.loads(json.dumps(DEM_SCENE)))
    out = tmp_path / "o"
    out.mkdir()
    restart = write_restart(out / "checkpoint.h5", dem_scene())
    proc = subprocess.run([str(granpetsc_exe), "run", str(scene_path), "-o", str(out), "--set",
                           f"dem.restart={restart}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("granpetsc: error: dem.restart:") and "overwritten" in proc.stderr
    assert [p.name for p in out.iterdir()] == ["checkpoint.h5"]
    resumed = tmp_path / "o2"
    proc = subprocess.run([str(granpetsc_exe), "run", str(scene_path), "-o", str(resumed), "--set",
                           f"dem.restart={restart}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((resumed / "summary.json").read_text())["grains"]["ids_conserved"] is True


def test_memory_estimate_names_the_part_to_reduce():
    from granpetsc.config.preflight import check_resources

    check_resources(dem_scene(), DEMModel)
    with pytest.raises(InputError) as info:  # 10^13 kinetic-energy samples
        check_resources(dem_scene(duration=1e6, dt=1e-7, sample_interval=1e-7), DEMModel)
    assert info.value.key == "dem.sample_interval" and "out of memory" in str(info.value)
