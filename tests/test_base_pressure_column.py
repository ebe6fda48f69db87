"""Issue 11 §1 acceptance: the steady PEPT column (thesis §3.6 grains and drive, a slip adiabatic
side wall, the lid at 16 d) with the base pressure of Eq. 3.35 (``base_pressure: weight``, the
default of a steady scene's Richman base) matches the 1-D shooting solution of the same equations
(tests/column_shooting.py) to 2nd order in the grid; with this lid, which carries load, the local
base pressure gives T0* 7.8 % higher.
"""

import copy

import numpy as np
import pytest

from column_shooting import solve_column
from conftest import run_granpetsc, write_scene
from granpetsc.constants import GRAVITY
from granpetsc_closures.jenkins_richman import JenkinsRichman
from granpetsc_walls.richman import RichmanWall
from test_fast_core import STEADY_COLUMN

D = 5.0e-3
#: The laterally uniform PEPT column of test_fast_core (configs/pept_steady.yaml's grains, drive
#: and base, a slip adiabatic side wall) with the lid at 16 d.
COLUMN = copy.deepcopy(STEADY_COLUMN)
COLUMN["cell"]["height"] = "16d"


def shooting(pressure, guess=(0.37, 0.067)):
    closure = JenkinsRichman(restitution=0.91, diameter=D, particle_density=2500.0)
    wall = RichmanWall(None, restitution=0.91, rms_velocity=0.341)
    return solve_column(closure, wall, count=700, diameter=D, radius=70.0e-3, height=16 * D,
                        pressure=pressure, guess=guess)


def test_weight_and_local_base_pressure_differ_with_a_loaded_lid():
    """The 1-D column: with the weight (Eq. 3.35) T0* = 7.523, with the local base pressure (the
    weight plus the load on the 16 d lid) 8.107, 7.8 % higher; the lid pressure is what differs."""
    weight, local = shooting("weight"), shooting("local", guess=(0.40, 0.064))
    t_weight, t_local = (s.y[1, 0] / (GRAVITY * D) for s in (weight, local))
    assert t_weight == pytest.approx(7.523, abs=2e-3) and t_local == pytest.approx(8.107, abs=2e-3)
    assert t_local / t_weight - 1.0 == pytest.approx(0.078, abs=1e-3)


@pytest.mark.serial_only
def test_weight_base_column_converges_to_the_shooting_solution(tmp_path):
    """T*(z*) and φ(z*) of `granpetsc run` on [2, 16], [2, 32], [2, 64] against the shooting
    solution at the cell centres: the error falls by 4 per halving of Δz (2nd order)."""
    reference = shooting("weight")
    errors = []
    for nz in (16, 32, 64):
        d = copy.deepcopy(COLUMN)
        d["numerics"]["grid"] = [2, nz]
        summary = run_granpetsc(write_scene(tmp_path, d, f"column_{nz}.yaml"), tmp_path / f"n{nz}")
        assert summary["status"] == "steady"
        z = np.array(summary["profiles"]["z_star"]) * D
        phi, theta = reference.sol(z)[:2]
        t_ref = theta / (GRAVITY * D)
        errors.append((np.max(np.abs(np.array(summary["profiles"]["T_star"]) - t_ref)) / t_ref.max(),
                       np.max(np.abs(np.array(summary["profiles"]["phi"]) - phi)) / phi.max()))
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 3.6) & (ratios < 4.4)), (errors, ratios)
    assert errors[-1, 0] < 3e-4 and errors[-1, 1] < 2e-4, errors
