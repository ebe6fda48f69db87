"""The fast core's solvers against the plain ones: Anderson-accelerated periodic state = plain march,
steady Newton solve = long time march, a stalled steady solve is a clear solver error, and PETSc
options cannot change the grid. Runs serially and under mpiexec -n 2 (in-process, collective).
"""

import copy

import numpy as np
import pytest

from conftest import SCENE_38HZ, shared_dir
from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError, SolverError
from granpetsc.hydro.model import KineticRZModel

#: A laterally uniform steady column: the PEPT bed (thesis §3.6) with an adiabatic slip side wall,
#: a Richman base and a lid at 30 d, on a 2 × 30 grid.
STEADY_COLUMN = {
    "model": "kinetic_rz",
    "grains": {"count": 700, "diameter": 5.0e-3, "density": 2500.0, "restitution": 0.91},
    "cell": {"radius": 70.0e-3, "height": "30d"},
    "walls": {
        "base": {"model": "richman", "restitution": 0.91, "rms_velocity": 0.341},
        "side": {"model": "adiabatic", "slip": True},
        "lid": {"model": "adiabatic"},
    },
    "forcing": {"model": "none"},
    "closure": {"model": "jenkins_richman"},
    "numerics": {"grid": [2, 30], "cycles": 400, "min_cycles": 4, "periodic_tol": 1e-10,
                 "initial_temperature": 0.05},
}


def run(d, tmp_path, name, options=()):
    """Run scene mapping ``d`` in-process with PETSc ``options`` (removed afterwards)."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    for key, value in options:
        opts.setValue(key, value)
    try:
        model = KineticRZModel(scene_from_dict(d))
        summary = model.run(str(shared_dir(tmp_path, name)))
    finally:
        for key, _ in options:
            opts.delValue(key)
    return model, summary


def cycle_average(model):
    """Global cycle-averaged (φ, θ) of the last cycle, natural order, on every rank."""
    from granpetsc.hydro.output import gather_owned

    fields = gather_owned(model, model.simulation.tracker.last_cycle["average"])
    return model.grid.comm.tompi4py().bcast(None if fields is None else fields[..., :2], root=0)


@pytest.fixture
def smoke_long():
    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"] = {"grid": [4, 16], "cycles": 60, "min_cycles": 3, "output_phases": 4}
    return d


def test_anderson_periodic_state_equals_plain_march(tmp_path, smoke_long):
    """Anderson's periodic state equals the plain march's within periodic_tol, in fewer cycles."""
    tol = 1e-4
    plain_d = copy.deepcopy(smoke_long)
    plain_d["numerics"].update(periodic_tol=tol / 10, periodic_acceleration="none")
    plain, s_plain = run(plain_d, tmp_path, "plain")
    fast_d = copy.deepcopy(smoke_long)
    fast_d["numerics"].update(periodic_tol=tol, periodic_acceleration="anderson")
    fast, s_fast = run(fast_d, tmp_path, "anderson")
    assert s_plain["status"] == s_fast["status"] == "periodic"
    a, b = cycle_average(plain), cycle_average(fast)
    diff = np.linalg.norm(a - b) / np.linalg.norm(a)
    assert diff < tol, diff
    # cycles the plain march needs to reach the same tolerance (its change list starts at cycle 2)
    plain_cycles = 2 + next(k for k, c in enumerate(s_plain["cycle_changes"])
                            if c < tol and k + 2 >= 3)
    assert s_fast["cycles_run"] < plain_cycles, (s_fast["cycles_run"], plain_cycles)
    assert s_fast["periodic_acceleration"]["updates"] >= 1
    assert s_fast["grains"]["relative_drift"] < 1e-10


def test_steady_newton_solve_equals_long_march(tmp_path):
    """The pseudo-transient Newton solve reaches the state a long time march ends at, with the
    grain count exact and the steady residual reported."""
    newton_d = copy.deepcopy(STEADY_COLUMN)
    newton, s_newton = run(newton_d, tmp_path, "newton")
    march_d = copy.deepcopy(STEADY_COLUMN)
    march_d["numerics"]["steady_solver"] = "march"
    march, s_march = run(march_d, tmp_path, "march", options=[("ts_adapt_dt_max", "20")])
    assert s_newton["status"] == s_march["status"] == "steady"
    assert s_newton["steady_residual"] <= 1e-8 * s_newton["steady_residual_initial"] + 1e-10
    assert s_newton["base"]["T_star"] == pytest.approx(s_march["base"]["T_star"], rel=1e-6)
    np.testing.assert_allclose(s_newton["profiles"]["T_star"], s_march["profiles"]["T_star"],
                               rtol=1e-5)
    np.testing.assert_allclose(s_newton["profiles"]["phi"], s_march["profiles"]["phi"],
                               rtol=1e-5, atol=1e-9)
    assert s_newton["grains"]["relative_drift"] < 1e-10
    assert s_newton["energy_budget"]["imbalance_rel"] < 1e-6


def test_stalled_steady_solve_is_a_solver_error(tmp_path):
    """A Newton that cannot converge (one iteration allowed) ends as SolverError naming the stall."""
    with pytest.raises(SolverError) as info:
        run(copy.deepcopy(STEADY_COLUMN), tmp_path, "stall", options=[("snes_max_it", "1")])
    text = str(info.value)
    assert "steady solve stalled" in text and "largest residual" in text and "z* =" in text


@pytest.mark.parametrize("option", [("da_grid_x", "7"), ("da_grid_y", "9"), ("da_refine", "1")])
def test_petsc_options_cannot_change_the_grid(tmp_path, option):
    from petsc4py import PETSc

    opts = PETSc.Options()
    opts.setValue(*option)
    try:
        with pytest.raises(InputError) as info:
            KineticRZModel(scene_from_dict(copy.deepcopy(SCENE_38HZ)))
    finally:
        opts.delValue(option[0])
    assert info.value.key == "numerics.grid" and "-da_grid_x" in str(info.value)


@pytest.mark.serial_only
@pytest.mark.parametrize("option", [["-ts_max_steps", "1"], ["-ts_max_time", "0.01"]])
def test_run_cut_short_by_petsc_is_truncated(tmp_path, option):
    """A PETSc option that ends the run before its goal: status "truncated", exit code 4,
    outputs written."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from conftest import ROOT, mpi_env

    exe = str(Path(sys.executable).with_name("granpetsc"))
    proc = subprocess.run([exe, "run", str(ROOT / "configs" / "smoke.yaml"), "-o",
                           str(tmp_path / "out"), *option], capture_output=True, text=True,
                          env=mpi_env(), cwd=ROOT, timeout=600)
    assert proc.returncode == 4, proc.stderr[-2000:]
    assert "before its goal" in proc.stderr + proc.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "truncated" and summary["truncated_at_s"] < summary["goal_s"]


def test_under_resolved_bed_warns_and_wall_values_stay_positive(tmp_path):
    """Issue 9: a 200 d lid on the 4 × 16 smoke grid (Δz* = 12.5, the bed in one cell) once gave
    base T* = −9.9 with exit 0. The limited wall extrapolation keeps the wall values positive and
    the summary (and console) warn about the under-resolved bed and the open energy budget."""
    d = copy.deepcopy(SCENE_38HZ)
    d["cell"]["height"] = "200d"
    d["numerics"].update(cycles=1, min_cycles=1)
    _, summary = run(d, tmp_path, "tall")
    assert summary["base"]["T_star"] > 0 and summary["base"]["phi"] > 0
    text = " ".join(summary["warnings"])
    assert "under-resolved" in text and "energy budget" in text


def test_resolved_scene_has_no_warnings(tmp_path):
    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"].update(grid=[4, 16], cycles=3, min_cycles=3)
    _, summary = run(d, tmp_path, "plain")
    assert summary["warnings"] == []


def test_small_problem_solves_on_one_rank_and_shares_the_outcome(tmp_path):
    """granpetsc.ranks.run_model: an 4 × 16 grid launched on N ranks solves on one (the others
    sleep) and every rank gets the same summary; an error on the working rank is raised on all."""
    from mpi4py import MPI

    from granpetsc.ranks import run_model

    comm = MPI.COMM_WORLD
    scene = scene_from_dict(copy.deepcopy(SCENE_38HZ))
    summary = run_model(KineticRZModel, scene, comm, str(shared_dir(tmp_path, "small")))
    assert summary["ranks"] == comm.size
    assert summary.get("solved_on_ranks", 1) == 1
    assert comm.allgather(summary["base"]["T_star"]) == [summary["base"]["T_star"]] * comm.size
    from petsc4py import PETSc

    PETSc.Options().setValue("snes_max_it", "1")
    try:
        with pytest.raises(SolverError):
            run_model(KineticRZModel, scene_from_dict(copy.deepcopy(STEADY_COLUMN)), comm,
                      str(shared_dir(tmp_path, "failing")))
    finally:
        PETSc.Options().delValue("snes_max_it")


def test_one_and_all_ranks_agree_with_a_fixed_step(tmp_path):
    """The decomposed run (every rank of COMM_WORLD) equals the one-rank run to 1e-10 relative
    with a fixed time step (no step-size feedback from round-off)."""
    from mpi4py import MPI
    from petsc4py import PETSc

    from granpetsc.hydro.output import gather_owned

    d = copy.deepcopy(SCENE_38HZ)
    d["numerics"].update(cycles=1, min_cycles=1)
    fixed = (("ts_adapt_type", "none"), ("ts_dt", "0.01"))
    opts = PETSc.Options()
    for key, value in fixed:
        opts.setValue(key, value)
    comm = MPI.COMM_WORLD
    try:
        model = KineticRZModel(scene_from_dict(d), comm=PETSc.COMM_WORLD)
        model.run(str(shared_dir(tmp_path, "all")))
        everyone = gather_owned(model, model.simulation.tracker.last_cycle["average"])
        alone = None
        if comm.rank == 0:
            single = KineticRZModel(scene_from_dict(d), comm=PETSc.COMM_SELF)
            (tmp_path / "one").mkdir()
            single.run(str(tmp_path / "one"))
            alone = gather_owned(single, single.simulation.tracker.last_cycle["average"])
        comm.barrier()
    finally:
        for key, _ in fixed:
            opts.delValue(key)
    if comm.rank == 0:
        assert np.max(np.abs(everyone - alone)) <= 1e-10 * np.max(np.abs(alone))
