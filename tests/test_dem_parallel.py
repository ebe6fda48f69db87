"""DEM domain decomposition (issue 4 acceptance): identical trajectories on 1, 2 (and 4) ranks,
grain count and ids conserved across migration, restart bit for bit.

Runs serially and under ``mpiexec -n 2``: the decomposed run uses MPI.COMM_WORLD and is compared
with a serial run on MPI.COMM_SELF made on every rank.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from granpetsc_dem.model import initial_state
from granpetsc_dem.scene import DEM_CONTACTS as TABLE_5_2   # thesis Table 5-2
from granpetsc_dem.system import DEMSystem, disc_slab_bounds, make_params
from granpetsc_forcing.sine import SineForcing

D, M, R, H = 2.3e-3, 6.47e-6, 7e-3, 30e-3
NGRAINS, NSTEPS = 40, 10_000


def make_system(comm, nphase=4):
    P = make_params(diameter=D, mass=M, contacts=TABLE_5_2, cell_radius=R, lid_height=H,
                    skin=0.1 * D)
    return DEMSystem(P, SineForcing(frequency=11110.0, velocity=0.37), comm, bins=(10, 4),
                     nphase=nphase, decompose=True)


def start_state():
    gid, pos, vel = initial_state(NGRAINS, D, R, H, seed=7, sigma=1.0)
    return gid, pos, vel


def run(comm, nsteps=NSTEPS):
    system = make_system(comm)
    system.set_state(*start_state())
    system.start_sampling(nsteps, 100)
    system.advance(nsteps, sampling=True)
    return system


@pytest.fixture(scope="module")
def serial():
    return run(MPI.COMM_SELF)


def test_decomposed_trajectories_identical_to_serial(serial):
    par = run(MPI.COMM_WORLD)
    for a, b in zip(serial.gather(), par.gather()):
        np.testing.assert_array_equal(a, b)
    bins_s, ke_s, work_s = serial.reduced()
    bins_p, ke_p, work_p = par.reduced()
    np.testing.assert_allclose(bins_p, bins_s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ke_p, ke_s, rtol=1e-12)
    np.testing.assert_allclose(work_p, work_s, rtol=1e-12, atol=1e-20)


def test_grain_count_and_ids_conserved_across_migration(serial):
    par = run(MPI.COMM_WORLD)
    gid, pos, _, _ = par.gather()
    np.testing.assert_array_equal(gid, np.arange(NGRAINS))
    assert MPI.COMM_WORLD.allreduce(par.nown) == NGRAINS
    assert par.rebuilds > 0
    if MPI.COMM_WORLD.size > 1:
        # grains did cross the slab faces (so migration was exercised)
        bounds = disc_slab_bounds(R, MPI.COMM_WORLD.size)[1:-1]
        before = np.searchsorted(bounds, start_state()[1][:, 0])
        after = np.searchsorted(bounds, pos[:, 0])
        assert np.any(before != after)


def test_restart_bit_for_bit(serial):
    comm = MPI.COMM_WORLD
    first = make_system(comm)
    first.set_state(*start_state())
    first.advance(NSTEPS // 2)
    gid, pos, vel, acc = first.gather()
    again = make_system(comm)
    again.set_state(gid, pos, vel, acc=acc, k=first.k)
    again.advance(NSTEPS - first.k)
    straight = make_system(comm)
    straight.set_state(*start_state())
    straight.advance(NSTEPS)
    for a, b in zip(straight.gather(), again.gather()):
        np.testing.assert_array_equal(a, b)


def test_small_systems_run_replicated():
    P = make_params(diameter=D, mass=M, contacts=TABLE_5_2, cell_radius=R, lid_height=H)
    forcing = SineForcing(frequency=11110.0, velocity=0.37)
    small = DEMSystem(P, forcing, MPI.COMM_WORLD, ngrains=NGRAINS)
    assert not small.decomposed and small.comm.size == 1
    big = DEMSystem(P, forcing, MPI.COMM_WORLD, ngrains=10**6)
    assert big.decomposed == (MPI.COMM_WORLD.size > 1)


def test_model_checkpoint_restart(tmp_path_factory, scene_dict):
    """DEMModel: a run of 2 ms equals a run of 1 ms restarted from its checkpoint for 1 ms more."""
    from granpetsc.config import scene_from_dict
    from granpetsc_dem.model import DEMModel

    comm = MPI.COMM_WORLD
    root = comm.bcast(str(tmp_path_factory.mktemp("demrestart")) if comm.rank == 0 else None)
    d = dict(scene_dict)
    d.update(model="dem", grains={"count": 20, "diameter": D, "mass": M, "restitution": 0.66},
             cell={"radius": R, "height": "20d"},
             forcing={"model": "sine", "frequency": 11110.0, "velocity": 0.37},
             numerics={"grid": [4, 10], "output_phases": 4})
    out = {}
    for name, dem in (("long", {"warmup": 2e-4, "duration": 2e-3}),
                      ("short", {"warmup": 2e-4, "duration": 1e-3})):
        d["dem"] = {"dt": 1e-6, "sample_interval": 1e-5, **dem}
        path = Path(root) / name
        if comm.rank == 0:
            path.mkdir()
        comm.Barrier()
        out[name] = DEMModel(scene_from_dict(d), comm).run(str(path))
    d["dem"] = {"dt": 1e-6, "sample_interval": 1e-5, "warmup": 2e-4, "duration": 2e-3,
                "restart": str(Path(root) / "short" / "checkpoint.h5")}
    path = Path(root) / "restarted"
    if comm.rank == 0:
        path.mkdir()
    comm.Barrier()
    out["restarted"] = DEMModel(scene_from_dict(d), comm).run(str(path))
    comm.Barrier()
    import h5py

    with h5py.File(Path(root) / "long" / "checkpoint.h5", "r") as a, \
            h5py.File(Path(root) / "restarted" / "checkpoint.h5", "r") as b:
        for key in ("gid", "pos", "vel", "acc"):
            np.testing.assert_array_equal(a[key][()], b[key][()])
        np.testing.assert_allclose(b["bins"][()], a["bins"][()], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b["ke"][()], a["ke"][()], rtol=1e-12)
        assert a.attrs["step"] == b.attrs["step"] == 2200
    assert out["restarted"]["base"]["heat_flux"] == pytest.approx(out["long"]["base"]["heat_flux"],
                                                                 rel=1e-10)
    assert out["restarted"]["steps_this_run"] == 1000


_SCRIPT = """
import sys, numpy as np
sys.path.insert(0, {tests!r})
from mpi4py import MPI
import test_dem_parallel as t
s = t.run(MPI.COMM_WORLD)
gid, pos, vel, acc = s.gather()
if MPI.COMM_WORLD.rank == 0:
    np.savez({out!r}, gid=gid, pos=pos, vel=vel, acc=acc)
"""


@pytest.mark.serial_only
def test_four_ranks_identical_to_serial(serial, tmp_path):
    out = tmp_path / "four.npz"
    script = tmp_path / "four.py"
    script.write_text(_SCRIPT.format(tests=str(Path(__file__).parent), out=str(out)))
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    proc = subprocess.run(["mpiexec", "-n", "4", sys.executable, str(script)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = np.load(out)
    for name, ref in zip(("gid", "pos", "vel", "acc"), serial.gather()):
        np.testing.assert_array_equal(got[name], ref)


def test_resume_from_a_checkpoint_written_mid_run(tmp_path_factory, scene_dict, monkeypatch):
    """The checkpoint rewritten during sampling resumes a killed run to the same final state."""
    import shutil

    import h5py

    from granpetsc.config import scene_from_dict
    from granpetsc_dem.model import DEMModel

    comm = MPI.COMM_WORLD
    root = Path(comm.bcast(str(tmp_path_factory.mktemp("demresume")) if comm.rank == 0 else None))
    d = dict(scene_dict)
    d.update(model="dem", grains={"count": 20, "diameter": D, "mass": M, "restitution": 0.66},
             cell={"radius": R, "height": "20d"},
             forcing={"model": "sine", "frequency": 11110.0, "velocity": 0.37},
             numerics={"grid": [4, 10], "output_phases": 4})
    dem = {"dt": 1e-6, "sample_interval": 1e-5, "warmup": 2e-4, "duration": 2e-3}
    original = DEMModel.write_checkpoint
    calls = []

    def keep_the_15th(self, path):  # 10 warm-up tenths, then the 5th sampling tenth
        original(self, path)
        calls.append(path)
        if len(calls) == 15 and comm.rank == 0:
            shutil.copy(path, root / "mid.h5")

    monkeypatch.setattr(DEMModel, "write_checkpoint", keep_the_15th)
    for name in ("full", "resumed"):
        if comm.rank == 0:
            (root / name).mkdir()
        comm.Barrier()
        extra = {"restart": str(root / "mid.h5")} if name == "resumed" else {}
        d["dem"] = {**dem, **extra}
        DEMModel(scene_from_dict(d), comm).run(str(root / name))
        comm.Barrier()
    with h5py.File(root / "mid.h5", "r") as mid:
        assert 200 < mid.attrs["step"] < 2200
    with h5py.File(root / "full" / "checkpoint.h5", "r") as a, \
            h5py.File(root / "resumed" / "checkpoint.h5", "r") as b:
        for key in ("gid", "pos", "vel", "acc"):
            np.testing.assert_array_equal(a[key][()], b[key][()])
        np.testing.assert_allclose(b["ke"][()], a["ke"][()], rtol=1e-12)
        assert a.attrs["step"] == b.attrs["step"] == 2200
