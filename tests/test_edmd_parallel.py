"""EDMD ensembles on MPI ranks (issue 13): realisations k = 0 … K−1 with seeds seed + k, dealt to
the ranks and combined on rank 0 in order of k, give the same ensemble average on 1 and 2 ranks.

Runs serially and under ``mpiexec -n 2``: the ensemble on MPI.COMM_WORLD is compared with the
same ensemble run on MPI.COMM_SELF by every rank.
"""

import numpy as np
import pytest
from mpi4py import MPI

from granpetsc.config import scene_from_dict
from granpetsc_edmd.model import EDMDModel

from conftest import ROOT, run_granpetsc, scene_with, write_scene

SMOKE = ROOT / "configs" / "edmd_smoke.yaml"
KEYS = ("T_star", "Tz_star", "phi", "v", "T_star_spread", "phi_spread")


def ensemble_dict():
    return scene_with(SMOKE, "edmd", warmup_collisions=5_000, collisions=20_000, realisations=2)


def assert_same(a, b):
    for key in KEYS:
        np.testing.assert_array_equal(np.array(a["profiles"][key], dtype=float),
                                      np.array(b["profiles"][key], dtype=float))
    for key in ("heat_flux", "heat_flux_spread", "T_star", "phi"):
        assert a["base"][key] == b["base"][key]
    assert a["energy"] == b["energy"]
    assert a["edmd"]["counts"] == b["edmd"]["counts"]
    assert a["collisions"] == b["collisions"] == 40_000
    assert a["edmd"]["seeds"] == b["edmd"]["seeds"] == [1, 2]


def test_ensemble_equal_on_world_and_self(tmp_path):
    scene = scene_from_dict(ensemble_dict())
    (tmp_path / "world").mkdir()
    (tmp_path / "self").mkdir()
    world = EDMDModel(scene, MPI.COMM_WORLD).run(str(tmp_path / "world"))
    alone = EDMDModel(scene, MPI.COMM_SELF).run(str(tmp_path / "self"))
    assert world["ranks"] == MPI.COMM_WORLD.size and alone["ranks"] == 1
    assert_same(world, alone)
    assert np.nanmax(np.array(alone["profiles"]["T_star_spread"], dtype=float)) > 0.0


def test_default_is_one_realisation_per_rank():
    d = ensemble_dict()
    d["edmd"]["realisations"] = None
    assert EDMDModel(scene_from_dict(d), MPI.COMM_WORLD).nreal == MPI.COMM_WORLD.size


@pytest.mark.serial_only
def test_cli_ensemble_on_1_and_2_ranks(tmp_path):
    path = write_scene(tmp_path, ensemble_dict())
    one = run_granpetsc(path, tmp_path / "n1")
    two = run_granpetsc(path, tmp_path / "n2", ranks=2)
    assert two["ranks"] == 2
    assert_same(one, two)
