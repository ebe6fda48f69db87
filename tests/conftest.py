"""Shared test helpers: the ``serial_only`` marker, the ``granpetsc`` executable and a valid scene.

Tests run serially and under ``mpiexec -n 2 python -m pytest``; tests that spawn subprocesses are
marked ``serial_only`` and skipped when MPI.COMM_WORLD has more than one rank.
"""

import copy
import os
import sys
from pathlib import Path

import pytest
import yaml

#: A valid scene: the 38.2 Hz NMR cell (thesis ch. 4) on a small grid.
SCENE_38HZ = {
    "model": "kinetic_rz",
    "grains": {"count": 110, "diameter": 2.04e-3, "mass": 5.66e-6, "restitution": 0.68},
    "cell": {"radius": 4.5e-3, "height": "8d"},
    "walls": {
        "base": {"model": "jenkins_louge", "restitution": 0.58},
        "side": {"model": "jenkins_louge", "restitution": 0.60},
        "lid": {"model": "adiabatic"},
    },
    "forcing": {"model": "sine", "frequency": 38.2, "amplitude": 1.5e-3},
    "closure": {"model": "jenkins_richman", "g0": "carnahan_starling_torquato"},
    "numerics": {"grid": [4, 16], "cycles": 2, "min_cycles": 1, "output_phases": 4},
    "output": {"path": "result.h5", "every_phase": True},
}


def mpi_size() -> int:
    """Number of MPI ranks of this test process (1 without mpiexec); imports mpi4py only if launched."""
    for var in ("OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"):
        value = os.environ.get(var)
        if value and value.isdigit():
            try:
                from mpi4py import MPI

                return MPI.COMM_WORLD.size
            except ImportError:
                return int(value)
    return 1


def write_scene(tmp_path, d, name="scene.yaml") -> Path:
    """Write the scene mapping ``d`` as YAML to ``tmp_path/name``; returns the path."""
    path = Path(tmp_path) / name
    path.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    return path


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "serial_only: spawns subprocesses or is otherwise serial; skipped under mpiexec -n >1"
    )


def pytest_collection_modifyitems(config, items):
    if mpi_size() <= 1:
        return
    skip = pytest.mark.skip(reason="serial_only: skipped when MPI.COMM_WORLD.size > 1")
    for item in items:
        if "serial_only" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def scene_dict():
    """A fresh, valid scene mapping (the 38.2 Hz cell); mutate freely."""
    return copy.deepcopy(SCENE_38HZ)


@pytest.fixture
def scene_file(tmp_path, scene_dict):
    """:data:`SCENE_38HZ` written to ``tmp_path/scene.yaml``."""
    return write_scene(tmp_path, scene_dict)


@pytest.fixture(scope="session")
def granpetsc_exe():
    """Path of the ``granpetsc`` console script beside the running interpreter."""
    exe = Path(sys.executable).parent / "granpetsc"
    if not exe.exists():
        pytest.skip(f"console script {exe} not installed (pip install -e .)")
    return exe


def _parent(d, path):
    *parents, last = path.split(".")
    for key in parents:
        d = d[key]
    return d, last


def set_key(path, value):
    """A scene-dict mutation setting the dotted ``path`` to ``value`` (for malformed-scene tables)."""
    def mutate(d):
        node, last = _parent(d, path)
        node[last] = value

    return mutate


def delete_key(path):
    """A scene-dict mutation deleting the dotted ``path``."""
    def mutate(d):
        node, last = _parent(d, path)
        del node[last]

    return mutate


ROOT = Path(__file__).resolve().parents[1]


def mpi_env() -> dict:
    """Environment for mpiexec subprocesses (Open MPI as root, oversubscription allowed)."""
    env = dict(os.environ)
    env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    return env


def run_granpetsc(scene, outdir, ranks=1, extra=()):
    """``[mpiexec -n ranks] granpetsc run scene -o outdir *extra`` from the repository root; asserts
    exit 0 and returns summary.json."""
    import json
    import shutil
    import subprocess

    exe = str(Path(sys.executable).with_name("granpetsc"))
    cmd = [exe, "run", str(scene), "-o", str(outdir), *extra]
    if ranks > 1:
        cmd = [shutil.which("mpiexec") or "mpiexec", "-n", str(ranks), *cmd]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env(), timeout=1500,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((Path(outdir) / "summary.json").read_text())


def shared_dir(tmp_path, name=None) -> Path:
    """Rank 0's ``tmp_path`` (or its subdirectory ``name``, created) on every rank: the models
    write their outputs from rank 0, so every rank must look in the same place."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = Path(comm.bcast(str(tmp_path if name is None else tmp_path / name), root=0))
    if comm.rank == 0:
        path.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    return path


def scene_with(path, section, **values) -> dict:
    """The YAML scene at ``path`` as a mapping, its ``section`` updated with ``values``."""
    d = yaml.safe_load(Path(path).read_text())
    d[section].update(values)
    return d


class LimitAfter:
    """A stand-in for a model's wall-time limit (``numerics.wall_time_limit_s``) reached at its
    ``calls``-th look, so a test stops a run at a chosen point of its loop."""

    seconds = 1.0

    def __init__(self, calls):
        self.calls = calls

    def reached(self):
        self.calls -= 1
        return self.calls <= 0
