#!/usr/bin/env python3
"""Wall time of the 1-D column ``kinetic_z`` against the 2-D model on the same column.

Two columns, each run in-process as the 1-D model and as the 2-D model of the laterally uniform
cell (side wall adiabatic and slip) on the same nz, with nr = 2 (the narrowest 2-D column) and
with the radial resolution of the thesis scene:

- ``steady``: the PEPT bed (configs/column_1d_steady.yaml, lid at 60 d, 120 cells; 2-D nr = 14 as
  in configs/pept_steady.yaml), the Newton/pseudo-transient steady solve;
- ``steady_16d``: the same bed under a lid at 16 d, 32 cells (the same Δz), and
  ``steady_16d_fine`` on 120 cells;
- ``vibrating``: the 38.2 Hz cell (configs/column_1d_38hz.yaml, 32 cells, 8d; 2-D nr = 8 as in
  configs/nmr_38hz.yaml), BDF2 over ``--cycles`` drive cycles.

Every run is timed whole (model set-up and ``model.run``: initial state, solve, outputs), and
inside it the initial state (``hydrostatic_state()``, the same 1-D computation in both models) and
the output files (``checkpoint.write`` and the run record's result.h5/xdmf,
``record.write_result_files``: a fixed cost, nearly the same in both models); the models run one
right after the other, ``--repeat`` times after an untimed warm-up, and the table gives the
medians and the 2-D/1-D ratios of the whole run, of the run without its initial state, and of
the run without its initial state and output files, and the process CPU time of the run
(``time.process_time``: less sensitive to the load of other jobs than the wall time, blind to
fsync waits) with its ratio, with the load (``uptime``) before and after. The scenes are read
from this checkout, the code is the running interpreter's: another tree's ``.venv/bin/python``
running this file times that tree's code on the same scenes.

With ``--calls N`` it also gives the cost of one residual (``ifunction``) and one Jacobian
(``ijacobian``) of each model at its initial state: the fastest of N calls.

With ``--breakdown`` it times only the 1-D steady run and the parts of it (:data:`PARTS`: the
steady solve and its callbacks, the output files, the fsyncs, the run record, the scene hash).

    .venv/bin/python tools/kinetic_z_speed.py [--cases steady vibrating] [--repeat 3] [--calls 0]
    .venv/bin/python tools/kinetic_z_speed.py --breakdown --repeat 10
"""

import argparse
import contextlib
import copy
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
#: case: (column scene, the 2-D scene's radial cells, (cell height, grid) replacing the scene's,
#: or None)
CASES = {
    "steady": ("configs/column_1d_steady.yaml", 14, None),
    "steady_16d": ("configs/column_1d_steady.yaml", 14, ("16d", [32])),
    "steady_16d_fine": ("configs/column_1d_steady.yaml", 14, ("16d", [120])),
    "vibrating": ("configs/column_1d_38hz.yaml", 8, None),
}


def load(path):
    return yaml.safe_load((ROOT / path).read_text(encoding="utf-8"))


def as_2d(d, nr):
    """The 2-D scene of column scene ``d``: ``nr`` radial cells, an adiabatic slip side wall."""
    d = copy.deepcopy(d)
    d["model"] = "kinetic_rz"
    d["walls"]["side"] = {"model": "adiabatic", "slip": True}
    d["numerics"]["grid"] = [nr, d["numerics"]["grid"][0]]
    return d


@contextlib.contextmanager
def timed(owner, name, spent):
    """Within the block, ``owner.name`` adds the seconds of each call to ``spent`` (a list)."""
    real = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            spent.append(time.perf_counter() - t)

    setattr(owner, name, wrapper)
    try:
        yield
    finally:
        setattr(owner, name, real)


def timed_run(d, outdir):
    """(total s, initial state s, output files s, summary, CPU s of the process over the run)
    of one in-process run of scene mapping ``d``."""
    from granpetsc import plugins
    from granpetsc.config import scene_from_dict
    from granpetsc.hydro import checkpoint
    from granpetsc.petsc_options import apply_scene_options
    from granpetsc.simulation import record

    scene = scene_from_dict(d)
    cls = plugins.load("granpetsc.models", scene.model)
    applied = apply_scene_options(scene.numerics.petsc)
    init, outputs = [], []
    try:
        with timed(checkpoint, "write", outputs), timed(record, "write_result_files", outputs):
            t0, c0 = time.perf_counter(), time.process_time()
            model = cls(scene)
            with timed(model, "hydrostatic_state", init):   # the run's own initial state
                summary = model.run(outdir)
            total, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        from petsc4py import PETSc

        for key in applied:
            PETSc.Options().delValue(key)
    return total, sum(init), sum(outputs), summary, cpu


def per_call(d, calls):
    """(residual s, Jacobian s): the fastest of ``calls`` evaluations at the initial state of
    scene mapping ``d``."""
    from granpetsc import plugins
    from granpetsc.config import scene_from_dict

    scene = scene_from_dict(d)
    model = plugins.load("granpetsc.models", scene.model)(scene)
    X = model.hydrostatic_state()
    Xdot, F = X.duplicate(), X.duplicate()
    Xdot.set(0.0)
    J = model.grid.jacobian_matrix()
    disc = model.disc
    best = []
    for call in (lambda: disc.ifunction(None, 0.0, X, Xdot, F),
                 lambda: disc.ijacobian(None, 0.0, X, Xdot, 1.0, J, J)):
        call()
        fastest = math.inf
        for _ in range(calls):
            t = time.perf_counter()
            call()
            fastest = min(fastest, time.perf_counter() - t)
        best.append(fastest)
    for obj in (X, Xdot, F, J):
        obj.destroy()
    return tuple(best)


#: (module, class or None, function, what) of the parts of a steady run ``--breakdown`` times
PARTS = (
    ("granpetsc.hydro.steady", "SteadySolver", "solve", "steady solve (all below but outputs)"),
    ("granpetsc.hydro.steady", "SteadySolver", "jacobian", "  Jacobians"),
    ("granpetsc.hydro.steady", "SteadySolver", "function", "  residuals of the Newton iterations"),
    ("granpetsc.hydro.steady", "SteadySolver", "steady_residual", "  steady residuals F(X, 0)"),
    ("granpetsc.diagnostics.cycles", "CycleTracker", "record_pseudo_step",
     "  tracker at each pseudo-step"),
    ("granpetsc.hydro.checkpoint", None, "write", "checkpoint.h5 (without a deferred fsync)"),
    ("granpetsc.simulation.record", None, "write_result_files",
     "result.h5, result.xdmf (without a deferred fsync)"),
    ("granpetsc.io.atomic", None, "_fsync_all", "deferred fsync of the files written together"),
    ("granpetsc.io.atomic", None, "_fsync_dir", "directory fsyncs"),
    ("granpetsc.simulation.continuum", "ContinuumSimulation", "record", "run record"),
    ("granpetsc.hydro.checkpoint", None, "scene_hash", "scene hash"),
)


def breakdown(d, outdir, repeat):
    """{what: (median ms, calls)} of the :data:`PARTS` over ``repeat`` runs of scene mapping
    ``d`` after a warm-up, with the whole run and its CPU time; a part this checkout's code
    does not have is left out."""
    import importlib

    parts = []
    for module, cls, name, what in PARTS:
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        if hasattr(owner, name):
            parts.append((owner, name, what))
    rows = {what: [] for *_, what in parts}
    rows["whole run"], rows["its CPU time"] = [], []
    for rep in range(repeat + 1):
        spent = {what: [] for *_, what in parts}
        with contextlib.ExitStack() as stack:
            for owner, name, what in parts:
                stack.enter_context(timed(owner, name, spent[what]))
            out = Path(outdir) / f"breakdown_{rep}"
            out.mkdir()
            total, _, _, _, cpu = timed_run(d, str(out))
        if rep:
            for what, times in spent.items():
                rows[what].append((sum(times), len(times)))
            rows["whole run"].append((total, 1))
            rows["its CPU time"].append((cpu, 1))
    return {what: (1e3 * statistics.median(t for t, _ in v), v[-1][1]) for what, v in rows.items()}


def load_average():
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--repeat", type=int, default=3, help="timed repeats (median)")
    parser.add_argument("--cycles", type=int, default=4, help="drive cycles of the vibrating case")
    parser.add_argument("--calls", type=int, default=0,
                        help="also time N residuals and Jacobians at the initial state (fastest)")
    parser.add_argument("--breakdown", action="store_true",
                        help="only the parts of the 1-D steady run (medians of --repeat runs)")
    args = parser.parse_args(argv)
    import petsc4py

    petsc4py.init(sys.argv[:1])
    rows, cost = [], {}
    print(f"load average before: {load_average()}  (2 cores shared; ratios of back-to-back runs)")
    if args.breakdown:
        with tempfile.TemporaryDirectory() as tmp:
            parts = breakdown(load(CASES["steady"][0]), tmp, args.repeat)
        print(f"load average after:  {load_average()}")
        print(f"\nThe 1-D steady run, medians of {args.repeat}:")
        print("| part | ms | calls |\n|---|---|---|")
        for what, (ms, calls) in parts.items():
            print(f"| {what} | {ms:.2f} | {calls} |")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            path, nr_scene, height_and_grid = CASES[case]
            column = load(path)
            if height_and_grid is not None:
                column["cell"]["height"], column["numerics"]["grid"] = height_and_grid
            if case == "vibrating":
                column["numerics"].update(cycles=args.cycles, min_cycles=args.cycles)
            nz = column["numerics"]["grid"][0]
            variants = [(f"1-D [{nz}]", column), (f"2-D [2, {nz}]", as_2d(column, 2)),
                        (f"2-D [{nr_scene}, {nz}]", as_2d(column, nr_scene))]
            times = {name: [] for name, _ in variants}
            steps = {}
            for rep in range(args.repeat + 1):          # the first round warms up (numba, caches)
                for k, (name, d) in enumerate(variants):
                    out = Path(tmp) / f"{case}_{k}_{rep}"
                    out.mkdir()
                    total, init, outputs, summary, cpu = timed_run(d, str(out))
                    steps[name] = (summary["steps"], summary["function_evaluations"],
                                   summary["jacobian_evaluations"], summary["status"])
                    if rep:
                        times[name].append((total, init, outputs, total - init,
                                            total - init - outputs, cpu))
            med = {name: [statistics.median(column) for column in zip(*series)]
                   for name, series in times.items()}
            ref = med[variants[0][0]]
            if args.calls:
                for name, d in variants:
                    cost[(case, name)] = per_call(d, args.calls)
            for name, _ in variants:
                total, init, outputs, *parts, cpu = med[name]
                rows.append((case, name, *steps[name], total, init, outputs, cpu,
                             *(a / b for a, b in zip([total, *parts, cpu],
                                                     [ref[0], *ref[3:]]))))
    print(f"load average after:  {load_average()}")
    header = ("case", "model [grid]", "steps", "F evals", "J evals", "status", "run s", "init s",
              "outputs s", "run CPU s", "run ×1-D", "run − init ×1-D",
              "run − init − outputs ×1-D", "run CPU ×1-D")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for case, name, st, nf, nj, status, total, init, outputs, cpu, *ratios in rows:
        print(f"| {case} | {name} | {st} | {nf} | {nj} | {status} | {total:.3f} | {init:.3f} | "
              f"{outputs:.3f} | {cpu:.3f} | " + " | ".join(f"{r:.2f}" for r in ratios) + " |")
    if cost:
        print(f"\nOne call at the initial state, the fastest of {args.calls}:")
        print("| case | model [grid] | residual ms | Jacobian ms |")
        print("|---|---|---|---|")
        for (case, name), (residual, jacobian) in cost.items():
            print(f"| {case} | {name} | {residual * 1e3:.3f} | {jacobian * 1e3:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
