"""Model vs Simulation (issue 10 §1): the run record's one builder, the stop criteria, and the
wall-clock limit that ends a continuum run resumably.

The record and criteria tests are pure Python; the wall-clock tests spawn the real CLI
(``serial_only``).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, mpi_env

SMOKE = ROOT / "configs" / "smoke.yaml"
STEADY = ROOT / "tools" / "scenes" / "pept_column_2x120.yaml"
EXIT_TRUNCATED = 4


def _record(**changes):
    from granpetsc.simulation.record import RunRecord

    fields = dict(model="toy", ranks=1, status="end_time", grains={"initial": 10.0, "final": 10.5},
                  profiles={"z_star": [0.5, 1.5], "T_star": [1.0, 0.9], "phi": [0.2, 0.1]},
                  base={"T_star": 1.0, "phi": 0.2, "heat_flux": 3.0})
    fields.update(changes)
    return RunRecord(**fields)


# ------------------------------------------------------------------------------- the record
def test_summary_has_the_contract_keys_then_the_models_own():
    from granpetsc.simulation.record import summary

    out = summary(_record(extra={"kinetic_energy": {"mean_J": 1.0}}))
    keys = list(out)
    for key in ("status", "model", "closure", "ranks", "steps", "grains", "cycles_run",
                "periodic_state", "cycle_change", "profiles", "base", "sound_speed_star_mean",
                "energy_budget"):
        assert key in keys
    assert keys.index("kinetic_energy") > keys.index("energy_budget")
    assert out["grains"]["relative_drift"] == pytest.approx(0.05, rel=1e-15)


@pytest.mark.parametrize("change, words", [
    ({"status": "done"}, "status 'done'"),
    ({"grains": {"initial": 1.0}}, "grains lacks 'final'"),
    ({"profiles": {"z_star": [0.5], "T_star": [1.0]}}, "profiles lacks phi"),
    ({"profiles": {"z_star": [0.5], "T_star": [1.0, 2.0], "phi": [0.1]}}, "unequal lengths"),
    ({"base": {"T_star": 1.0, "phi": 0.2}}, "base lacks heat_flux"),
    ({"extra": {"grains": 3}}, "extra repeats the contract keys grains"),
])
def test_a_record_that_breaks_the_contract_is_refused(change, words):
    from granpetsc.simulation.record import RecordError, summary

    with pytest.raises(RecordError, match="toy model's run record") as info:
        summary(_record(**change))
    assert words in str(info.value)


def test_the_builder_closes_the_energy_budget_and_warns_when_it_does_not():
    from granpetsc.simulation.record import summary

    closed = {"base_input": 2.0, "wall_loss": 0.5, "dissipation": 1.5, "energy_change": 0.0}
    out = summary(_record(energy_budget=closed))
    assert out["energy_budget"]["imbalance_rel"] == 0.0 and out["warnings"] == []
    open_ = dict(closed, dissipation=1.0)          # 0.5 of 2.0 unaccounted for
    out = summary(_record(energy_budget=open_))
    assert out["energy_budget"]["imbalance_rel"] == pytest.approx(0.25, rel=1e-15)
    assert "energy budget does not close: imbalance 25 %" in out["warnings"][0]
    partial = {"base_input": 2.0, "dissipation": 1.0}   # a particle model's: no imbalance made up
    assert "imbalance_rel" not in summary(_record(energy_budget=partial))["energy_budget"]


def test_every_model_fills_the_record(tmp_path):
    """The built-in models end their runs through the builder: each module uses it."""
    import ast

    for path in ("granpetsc/simulation/continuum.py", "plugins/granpetsc_dem/model.py",
                 "plugins/granpetsc_edmd/model.py", "plugins/granpetsc_column/model.py"):
        tree = ast.parse((ROOT / path).read_text())
        calls = {n.func.id for n in ast.walk(tree)
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        assert {"RunRecord", "finish"} <= calls, path


# ---------------------------------------------------------------------------- stop criteria
def test_periodic_state_needs_min_cycles_and_a_small_change():
    from types import SimpleNamespace

    from granpetsc.simulation.stop import PeriodicState

    crit = PeriodicState(tol=1e-3, min_cycles=3)
    assert not crit.reached(SimpleNamespace(cycle_change=None, cycles_run=5))
    assert not crit.reached(SimpleNamespace(cycle_change=1e-4, cycles_run=2))
    assert not crit.reached(SimpleNamespace(cycle_change=1e-3, cycles_run=3))
    assert crit.reached(SimpleNamespace(cycle_change=9.99e-4, cycles_run=3))


def test_step_collapse_counts_consecutive_tiny_steps():
    from granpetsc.simulation.stop import COLLAPSE_STEPS, DT_COLLAPSE, StepCollapse

    guard = StepCollapse(dt_ref=2.0)
    tiny = 0.5 * DT_COLLAPSE * 2.0
    for _ in range(COLLAPSE_STEPS - 1):
        assert not guard.after_step(tiny)
    assert not guard.after_step(1e-3)               # one normal step resets the count
    assert guard.tiny_steps == 0
    for _ in range(COLLAPSE_STEPS - 1):
        guard.after_step(tiny)
    assert guard.after_step(tiny) and guard.collapsed


def test_end_time_is_reached_to_round_off():
    from granpetsc.simulation.stop import EndTime

    end = EndTime(3.0)
    assert not end.reached(2.99) and end.reached(3.0 * (1.0 - 1e-13)) and end.reached(4.0)


# ------------------------------------------------------------------------ wall-clock limit
def _run(exe, scene, outdir, *extra):
    import subprocess

    cmd = [str(exe), "run", str(scene), "-o", str(outdir), *map(str, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, env=mpi_env(), timeout=600,
                          cwd=ROOT)


def _summary(outdir):
    return json.loads((Path(outdir) / "summary.json").read_text())


@pytest.mark.serial_only
@pytest.mark.parametrize("scene, fields", [(SMOKE, ("T_star", "phi")), (STEADY, ("T_star", "phi"))])
def test_wall_time_limit_truncates_resumably(tmp_path, granpetsc_exe, scene, fields):
    """A 1 ns wall-time limit stops the run after its first step (pseudo-step), with a
    checkpoint, status truncated and exit 4; ``--resume`` (without the limit, which does not
    enter the scene hash) finishes it, to the uninterrupted run's profiles within the time
    integration's tolerance (the BDF history restarts mid-cycle) and a steady state to 1e-8."""
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    assert _run(granpetsc_exe, scene, ref).returncode == 0
    proc = _run(granpetsc_exe, scene, cut, "--set", "numerics.wall_time_limit_s=1e-9")
    assert proc.returncode == EXIT_TRUNCATED, proc.stderr
    assert "numerics.wall_time_limit_s = 1e-09 s ended it" in proc.stdout + proc.stderr and "--resume" in proc.stdout + proc.stderr
    first = _summary(cut)
    assert first["status"] == "truncated" and first["truncated_by"] == "wall_time_limit"
    if scene == STEADY:
        assert first["truncated_at_pseudo_step"] == 1 and "after pseudo-step 1" in proc.stdout
    else:
        assert 0.0 < first["truncated_at_s"] < first["goal_s"]
    assert first["steps"] <= 1 and (cut / "checkpoint.h5").is_file()
    proc = _run(granpetsc_exe, scene, cut, "--resume")
    assert proc.returncode == 0, proc.stderr
    a, b = _summary(ref), _summary(cut)
    assert b["status"] == a["status"] and b["resumed_from_step"] == first["steps"]
    rtol = 1e-8 if a["status"] == "steady" else 2e-3
    for key in fields:
        x, y = np.asarray(a["profiles"][key]), np.asarray(b["profiles"][key])
        assert np.max(np.abs(y - x)) <= rtol * np.max(np.abs(x)), key
    assert math.isclose(b["grains"]["final"], a["grains"]["final"], rel_tol=1e-10)


def test_wall_time_limit_is_validated(tmp_path):
    from conftest import SCENE_38HZ

    from granpetsc.config import scene_from_dict
    from granpetsc.errors import InputError

    d = json.loads(json.dumps(SCENE_38HZ))
    d["numerics"]["wall_time_limit_s"] = -1
    with pytest.raises(InputError) as info:
        scene_from_dict(d)
    assert info.value.key == "numerics.wall_time_limit_s"


@pytest.mark.parametrize("scene", ["ch7_column_N1_Fr4.yaml"])
def test_a_model_without_the_limit_refuses_it(scene):
    """The ch. 7 column has no wall-clock stop: the key is refused before anything runs instead
    of being ignored (the particle models have one: tests/test_dem_run_control.py,
    tests/test_edmd_run_control.py)."""
    from granpetsc.config import load_scene
    from granpetsc.config.preflight import check_run_control, model_class
    from granpetsc.errors import InputError

    loaded = load_scene(ROOT / "configs" / scene, ["numerics.wall_time_limit_s=60"])
    with pytest.raises(InputError) as info:
        check_run_control(loaded, model_class(loaded))
    assert info.value.key == "numerics.wall_time_limit_s" and "remove" in str(info.value)


# ------------------------------------------------------------------------------- callbacks
def test_callbacks_run_on_their_schedules(tmp_path):
    """User callbacks see every accepted step, every phase instant and every cycle end of a run,
    in order, serially and on 2 ranks; adding them changes nothing in the results."""
    import yaml
    from conftest import shared_dir

    from granpetsc.config import scene_from_dict
    from granpetsc.hydro.model import KineticRZModel
    from granpetsc.simulation.continuum import ContinuumSimulation
    from granpetsc.simulation.schedule import AtCycleEnds, AtEnd, AtPhaseInstants, EveryStep

    d = yaml.safe_load(SMOKE.read_text())
    seen = []
    sim = ContinuumSimulation(KineticRZModel(scene_from_dict(d)), str(shared_dir(tmp_path, "cb")))
    sim.add_callback(EveryStep(), lambda s, i: seen.append(("step", i.step)))
    sim.add_callback(AtPhaseInstants(), lambda s, i: seen.append(("phase", i.phase)))
    sim.add_callback(AtCycleEnds() | AtEnd(), lambda s, i: seen.append((i.event, i.reason)))
    summary = sim.run()
    plain = KineticRZModel(scene_from_dict(d)).run(str(shared_dir(tmp_path, "plain")))
    assert summary["profiles"]["T_star"] == plain["profiles"]["T_star"]
    steps = [k for kind, k in seen if kind == "step"]
    assert steps == list(range(1, summary["steps"] + 1))
    phases = [k for kind, k in seen if kind == "phase"]
    n = d["numerics"]["output_phases"]
    assert phases == [k % n for k in range(1, n * summary["cycles_run"] + 1)]
    ends = [x for x in seen if x[0] in ("segment_end", "end")]
    assert ends == [("segment_end", "cycle_end")] * summary["cycles_run"] + [("end", None)]


def test_all_of_asks_in_order_until_one_is_not_due():
    """``a & b`` is due when both are; ``b`` (a wall-clock schedule, collective) is asked only
    at the instants ``a`` is due, so its interval starts from the last of those."""
    from mpi4py import MPI

    from granpetsc.simulation.schedule import EveryPseudoSteps, EveryWallSeconds, Instant

    wall = EveryWallSeconds(0.0, MPI.COMM_SELF)
    asked = []
    due_real = wall.due
    wall.due = lambda instant: asked.append(instant.step) or due_real(instant)
    both = EveryPseudoSteps(10) & wall
    due = [k for k in range(1, 31) if both.due(Instant("pseudo_step", 0.0, None, k))]
    assert due == [10, 20, 30] and asked == [10, 20, 30]
    wall.seconds = 3600.0
    assert not any(both.due(Instant("pseudo_step", 0.0, None, k)) for k in (40, 50))


def test_a_short_steady_solve_writes_one_checkpoint_with_its_result_files(tmp_path):
    """The 1-D PEPT column's 12-pseudo-step steady solve, shorter than STEADY_CHECKPOINT_MIN_S,
    writes no pseudo-step checkpoint, only its final one, renamed into place with result.h5 and
    result.xdmf at the run's end (serially and on 2 ranks)."""
    import h5py
    import yaml
    from conftest import shared_dir
    from mpi4py import MPI

    from granpetsc.config import scene_from_dict
    from granpetsc.hydro.column import KineticZModel
    from granpetsc.simulation.continuum import ContinuumSimulation

    reasons = []

    class Counting(ContinuumSimulation):
        def write_checkpoint(self, X, t, step, dt, reason, newton_iterations=None):
            reasons.append(reason)
            path = super().write_checkpoint(X, t, step, dt, reason, newton_iterations)
            if self.comm.rank == 0:   # deferred: still under its temporary name
                assert not Path(path).exists()
            return path

    d = yaml.safe_load((ROOT / "configs" / "column_1d_steady.yaml").read_text())
    out = shared_dir(tmp_path, "steady")
    summary = Counting(KineticZModel(scene_from_dict(d)), str(out)).run()
    assert summary["status"] == "steady" and reasons == ["steady"]
    MPI.COMM_WORLD.barrier()
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.h5", "result.h5", "result.xdmf"]
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert f.attrs["reason"] == "steady" and f.attrs["step"] == summary["steps"]
