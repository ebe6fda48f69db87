"""Issue 11 §2 acceptance: the two calibrated ch. 4 scenes (configs/nmr_38hz.yaml, the thesis's
model cell R = 9.0 mm, and configs/nmr_38hz_experimental_cell.yaml, R = 4.5 mm) reach the thesis's
ATD-Jenkins mean sound speed c* = 1.17 ± 2 % (thesis §4.2b, line 671 of thesis.txt): √(5T*/3) of
the radially and cycle-averaged T*, averaged over the column below the lid, at the periodic state.

Full runs of the unchanged scenes (each reaches its periodic state in 7 or 10 cycles, ~6–10 s of
solve), so no cycles are cut. Serially and under mpiexec -n 2, run as ``mpiexec -n 2 granpetsc
run`` does (granpetsc.ranks.run_model: both grids are solved on one rank of the two,
numerics.min_cells_per_rank). Decomposed over both ranks (--set numerics.min_cells_per_rank=1)
the scenes give c* = 1.1698 and 1.1706 against 1.1703 and 1.1706, but take ~100 s each."""

from pathlib import Path

import pytest

from conftest import mpi_size, shared_dir
from granpetsc.config import load_scene
from granpetsc.hydro.model import KineticRZModel
from granpetsc.ranks import run_model

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
#: Thesis ATD-Jenkins mean sound speed and the acceptance tolerance (issue 11 §2).
C_STAR, TOLERANCE = 1.17, 0.02


@pytest.mark.parametrize("scene", ["nmr_38hz.yaml", "nmr_38hz_experimental_cell.yaml"])
def test_calibrated_scene_reaches_the_thesis_sound_speed(tmp_path, scene):
    from mpi4py import MPI

    scene = load_scene(CONFIGS / scene, ["output.plots=false"])
    summary = run_model(KineticRZModel, scene, MPI.COMM_WORLD, str(shared_dir(tmp_path)))
    assert summary["status"] == "periodic" and summary["periodic_state"]
    assert summary["ranks"] == mpi_size()
    assert summary["closure"] == "jenkins_richman"
    assert summary["sound_speed_star_mean_column"] == pytest.approx(C_STAR, rel=TOLERANCE)
    # the continuum-region mean is reported beside it, never above the column's here (the dilute
    # top above the continuum is the hottest part of these beds)
    assert 0 < summary["sound_speed_star_mean"] <= summary["sound_speed_star_mean_column"] + 1e-12
